//! ROS 1 bags (format 2.0): [`bag`] reads the container, [`wire`] the ROS 1 serialization, and this
//! module joins them to a [`TopicCollector`].
//!
//! The file is memory-mapped, so a bag of many gigabytes is read without loading it; uncompressed chunks
//! are decoded in place and compressed ones one at a time into a reused buffer.

pub mod bag;
pub mod wire;

use super::ros_topics::{MessageKind, TopicCollector};
use super::{SourceError, SourceOptions};
use crate::recording::Recording;
use bag::{BagError, Connection, Visitor};
use std::path::Path;

/// The `Recording::format` of ROS 1 bags.
pub const FORMAT: &str = "ros1-bag";

/// Reads the selected topic of a ROS 1 bag (see [`SourceOptions::topic`]; `/tf` by default).
pub fn open(path: &Path, options: &SourceOptions) -> Result<Recording, SourceError> {
    let io = |source| SourceError::Io {
        path: path.into(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    // SAFETY: the map is read-only and lives only during this call; cdsp never writes its inputs. If
    // another process truncates the file meanwhile, reads may fault — the price of not copying gigabytes.
    let data = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
    let mut reader = BagReader {
        path,
        collector: TopicCollector::new(options),
        connections: Vec::new(),
    };
    bag::read(&data, &mut reader).map_err(|e| match e {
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
    collector.finish(path, FORMAT)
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

/// Per connection id: its topic, how to decode it (if selected) and how many messages it had.
struct ConnectionState {
    topic: String,
    kind: Option<MessageKind>,
    messages: u64,
}

struct BagReader<'p> {
    path: &'p Path,
    collector: TopicCollector,
    connections: Vec<ConnectionState>,
}

impl Visitor for BagReader<'_> {
    type Error = ReadError;

    fn connection(&mut self, c: &Connection) -> Result<(), ReadError> {
        let kind = self
            .collector
            .select(self.path, &c.topic, &c.type_name)
            .map_err(ReadError::Source)?;
        let id = c.id as usize;
        // The bag reader bounds ids; they are dense in practice.
        while self.connections.len() <= id {
            self.connections.push(ConnectionState {
                topic: String::new(),
                kind: None,
                messages: 0,
            });
        }
        self.connections[id] = ConnectionState {
            topic: c.topic.clone(),
            kind,
            messages: 0,
        };
        Ok(())
    }

    fn message(&mut self, conn: u32, time_ns: u64, data: &[u8]) -> Result<(), ReadError> {
        let state = &mut self.connections[conn as usize];
        state.messages += 1;
        let Some(kind) = state.kind else {
            return Ok(());
        };
        let collector = &mut self.collector;
        let decoded = match kind {
            MessageKind::Tf => wire::for_each_transform(data, |t| collector.transform(time_ns, t)),
            MessageKind::Point => wire::point_stamped(data).map(|p| collector.point(time_ns, &p)),
            MessageKind::Pose => wire::pose_stamped(data).map(|p| collector.point(time_ns, &p)),
            MessageKind::Transform => wire::transform_stamped(data).map(|t| {
                collector.point(
                    time_ns,
                    &super::ros_topics::StampedPoint {
                        stamp_ns: t.stamp_ns,
                        frame: t.parent,
                        position: t.translation,
                    },
                )
            }),
        };
        decoded.map_err(|e| {
            ReadError::Source(SourceError::Corrupt {
                path: self.path.into(),
                detail: format!("message on {} at bag time {time_ns} ns: {e}", state.topic),
            })
        })
    }
}
