//! ROS 1 bags (format 2.0): [`bag`] reads the container, [`wire`] the ROS 1 serialization, [`decode`]
//! decodes the chunks on every core in file order, and this module joins them to a [`TopicCollector`].
//!
//! The file is memory-mapped, so a bag of many gigabytes is read without loading it; uncompressed chunks
//! are decoded in place and compressed ones into a buffer per worker. Pages of the map that have been
//! read are handed back as the reading goes on, so the memory used stays that of a few windows of chunks
//! and the tracks, whatever the size of the bag.

pub mod bag;
pub mod decode;
pub mod wire;

use super::ros_topics::{
    effective_stamp, Batch, MessageKind, StampedPoint, TopicCollector, Transform, Wanted,
};
use super::{SourceError, SourceOptions};
use crate::recording::{Format, JointRecording, Recording, SampleStore, TrackSample};
use bag::{BagError, Connection};
use std::path::Path;

/// Reads the selected topic of a ROS 1 bag (see [`SourceOptions::topic`]; `/tf` by default).
pub fn open<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
) -> Result<Recording<S>, SourceError> {
    open_with(path, options, decode::WINDOW)
}

/// Reads the joint states `options` ask for ([`SourceOptions::joint_state`]) from a ROS 1 bag.
pub fn open_joint_states(
    path: &Path,
    options: &SourceOptions,
) -> Result<JointRecording, SourceError> {
    collect::<Vec<TrackSample>>(path, options, decode::WINDOW)?
        .finish_joint_states(path, Format::Ros1Bag)
}

/// [`open`], decoding `window` chunks at a time.
pub fn open_with<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
    window: usize,
) -> Result<Recording<S>, SourceError> {
    let collector = collect::<S>(path, options, window)?;
    let left_out = collector.left_out_samples();
    let recording = collector.finish(path, Format::Ros1Bag)?;
    let joints = recording.joints();
    match &options.only_joint {
        // The pipeline's default joint is the only one of a single-joint recording: here one whose
        // samples were left out.
        Some(joint) if left_out && joints.len() == 1 && joints[0] != joint => {
            let all = SourceOptions {
                only_joint: None,
                ..options.clone()
            };
            open_with(path, &all, window)
        }
        _ => Ok(recording),
    }
}

/// Reads the topics `options` select into a collector, decoding `window` chunks at a time.
fn collect<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
    window: usize,
) -> Result<TopicCollector<S>, SourceError> {
    let io = |source| SourceError::Io {
        path: path.into(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    // SAFETY: the map is read-only and lives only during this call; cdsp never writes its inputs. If
    // another process truncates the file meanwhile, reads may fault — the price of not copying gigabytes.
    #[allow(unsafe_code)]
    let data = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
    let collector = TopicCollector::new(options);
    let decoder = TopicDecoder {
        path,
        wanted: collector.wanted().clone(),
        only_joint: options.only_joint.clone(),
    };
    let mut reader = BagReader {
        path,
        map: &data,
        collector,
        connections: Vec::new(),
        reserved: false,
    };
    decode::read(&data, &decoder, &mut reader, window).map_err(|e| match e {
        ReadError::Source(e) => e,
        ReadError::Bag(BagError::UnknownCompression {
            offset,
            compression,
        }) => SourceError::Unsupported {
            path: path.into(),
            detail: BagError::UnknownCompression {
                offset,
                compression,
            }
            .to_string(),
        },
        ReadError::Bag(e) => SourceError::Corrupt {
            path: path.into(),
            detail: format!("ROS 1 bag: {e}"),
        },
    })?;
    let mut collector = reader.collector;
    for c in &reader.connections {
        collector.count(&c.topic, c.messages);
    }
    Ok(collector)
}

enum ReadError {
    Bag(BagError),
    Source(SourceError),
}

impl From<BagError> for ReadError {
    fn from(e: BagError) -> Self {
        Self::Bag(e)
    }
}

impl From<SourceError> for ReadError {
    fn from(e: SourceError) -> Self {
        Self::Source(e)
    }
}

/// The wanted topic of a connection: how to decode it and its name (for errors).
#[derive(Debug, Clone)]
struct Selected {
    kind: MessageKind,
    topic: String,
}

/// Decodes the wanted topic's messages into [`Batch`]es (on worker threads).
struct TopicDecoder<'p> {
    path: &'p Path,
    wanted: Wanted,
    only_joint: Option<String>,
}

impl decode::Decoder for TopicDecoder<'_> {
    type Conn = Option<Selected>;
    type Batch = Batch;
    type Error = SourceError;

    fn conn(&self, c: &Connection) -> Option<Selected> {
        self.wanted
            .kind(&c.topic, &c.type_name)
            .map(|kind| Selected {
                kind,
                topic: c.topic.clone(),
            })
    }

    fn message(
        &self,
        batch: &mut Batch,
        conn: &Option<Selected>,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), SourceError> {
        let Some(selected) = conn else {
            return Ok(());
        };
        let decoded = match selected.kind {
            MessageKind::Tf => {
                let Batch { frames, tf, .. } = batch;
                let only_joint = self.only_joint.as_deref();
                wire::transforms(data, frames, |frames, t| {
                    let t = Transform {
                        stamp_ns: effective_stamp(t.stamp_ns, time_ns),
                        ..t
                    };
                    tf.push(frames, t, only_joint);
                })
            }
            MessageKind::Point => wire::point_stamped(data).map(|p| batch.point(time_ns, &p)),
            MessageKind::Pose => wire::pose_stamped(data).map(|p| batch.point(time_ns, &p)),
            MessageKind::JointState => wire::joint_state(data)
                .map(|m| batch.joint_state(&self.wanted, &selected.topic, time_ns, &m)),
            MessageKind::Transform => wire::transform_stamped(data).map(|t| {
                batch.point(
                    time_ns,
                    &StampedPoint {
                        stamp_ns: t.stamp_ns,
                        frame: t.parent,
                        position: t.translation,
                    },
                )
            }),
        };
        decoded.map_err(|e| SourceError::Corrupt {
            path: self.path.into(),
            detail: format!(
                "message on {} at bag time {time_ns} ns: {e}",
                selected.topic
            ),
        })
    }
}

/// Per connection id: its topic and how many messages it had.
struct ConnectionState {
    topic: String,
    messages: u64,
}

/// Registers connections and absorbs batches in file order.
struct BagReader<'p, S> {
    path: &'p Path,
    map: &'p memmap2::Mmap,
    collector: TopicCollector<S>,
    connections: Vec<ConnectionState>,
    /// Whether the tracks have been given room for the whole bag (after the first window).
    reserved: bool,
}

impl<'p, S: SampleStore> decode::Sink<TopicDecoder<'p>> for BagReader<'p, S> {
    type Error = ReadError;

    fn connection(&mut self, c: &Connection) -> Result<(), ReadError> {
        self.collector.select(self.path, &c.topic, &c.type_name)?;
        let id = c.id as usize;
        // The decoder bounds ids; they are dense in practice.
        while self.connections.len() <= id {
            self.connections.push(ConnectionState {
                topic: String::new(),
                messages: 0,
            });
        }
        self.connections[id] = ConnectionState {
            topic: c.topic.clone(),
            messages: 0,
        };
        Ok(())
    }

    fn count(&mut self, conn: u32, messages: u64) {
        self.connections[conn as usize].messages += messages;
    }

    fn batch(&mut self, batch: Batch) {
        self.collector.absorb(batch);
    }

    fn done_with(&mut self, span: std::ops::Range<u64>) {
        // After the first window (not the walk, which spans the bag), the tracks get room for the rest.
        let done = span.end as f64 / self.map.len() as f64;
        if !self.reserved && done < 1.0 {
            self.reserved = true;
            self.collector.reserve_for_the_rest(done);
        }
        // SAFETY: the map is private, read-only and never written, so its pages are clean copies of the
        // file: dropping them only means that a later access reads the file again.
        // Failing to drop them costs memory, not correctness.
        #[allow(unsafe_code)]
        let _ = unsafe {
            self.map.unchecked_advise_range(
                memmap2::UncheckedAdvice::DontNeed,
                span.start as usize,
                (span.end - span.start) as usize,
            )
        };
    }
}
