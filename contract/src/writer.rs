//! [`Ros2McapWriter`]: every MCAP file cdsp writes goes through here, so all of them are rosbag2-compatible
//! (profile `ros2`, `ros2msg` schemas, `cdr` messages) and deterministic (no wall-clock time anywhere).
//! The file layout is `mcap` 0.26's, written by [`McapOut`] (chunks compressed on a second thread).

use crate::cdr::CdrWriter;
use crate::mcap_out::McapOut;
use crate::msgs::RosMessage;
use mcap::records::{AttachmentHeader, Metadata};
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use thiserror::Error;

/// Why writing an MCAP file failed.
#[derive(Debug, Error)]
pub enum WriterError {
    /// The underlying writer failed (disk full, closed pipe, …).
    #[error("MCAP write failed: {0}")]
    Io(#[from] std::io::Error),
    /// Encoding a metadata record's values (every value is JSON text).
    #[error("JSON encoding failed: {0}")]
    Json(#[from] serde_json::Error),
    /// A topic was declared or written with a message type other than the one it was opened with.
    #[error("topic {topic} was opened with type {existing}, not {requested}")]
    TypeMismatch {
        /// The topic.
        topic: String,
        /// The type the topic was opened with.
        existing: String,
        /// The type of the rejected message.
        requested: String,
    },
}

struct ChannelInfo {
    id: u16,
    type_name: String,
    sequence: u32,
}

/// Writes one message on channel `c`, numbering it in the channel's sequence.
fn write_to<W: Write>(
    inner: &mut McapOut<W>,
    c: &mut ChannelInfo,
    log_time_ns: u64,
    data: &[u8],
) -> Result<(), WriterError> {
    inner.write_message(c.id, c.sequence, log_time_ns, data)?;
    c.sequence += 1;
    Ok(())
}

/// Writes ROS 2 messages (CDR) into one MCAP file.
pub struct Ros2McapWriter<W: Write> {
    inner: McapOut<W>,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, ChannelInfo>,
    /// The CDR encoding of the message being written, its memory reused from message to message.
    cdr: Vec<u8>,
}

impl<W: Write> Ros2McapWriter<W> {
    /// Starts a rosbag2 MCAP file (profile `ros2`) on `w`, writing its header.
    pub fn new(w: W) -> Result<Self, WriterError> {
        let library = format!("cdsp {}", crate::TOOL_VERSION);
        Ok(Self {
            inner: McapOut::new(w, "ros2", &library)?,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            cdr: Vec::new(),
        })
    }

    fn channel(&mut self, topic: &str, type_name: &str, schema: &[u8]) -> Result<u16, WriterError> {
        if let Some(c) = self.channels.get(topic) {
            if c.type_name != type_name {
                return Err(WriterError::TypeMismatch {
                    topic: topic.into(),
                    existing: c.type_name.clone(),
                    requested: type_name.into(),
                });
            }
            return Ok(c.id);
        }
        let schema_id = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let id = self.inner.add_schema(type_name, "ros2msg", schema);
                self.schemas.insert(type_name.into(), id);
                id
            }
        };
        let id = self.inner.add_channel(schema_id, topic, "cdr");
        self.channels.insert(
            topic.into(),
            ChannelInfo {
                id,
                type_name: type_name.into(),
                sequence: 0,
            },
        );
        Ok(id)
    }

    /// Declares a topic without writing to it, so channels appear in a fixed order.
    pub fn declare<M: RosMessage>(&mut self, topic: &str) -> Result<(), WriterError> {
        self.channel(topic, M::TYPE_NAME, M::DEFINITION.as_bytes())
            .map(|_| ())
    }

    fn write_raw(&mut self, topic: &str, log_time_ns: u64, data: &[u8]) -> Result<(), WriterError> {
        let c = self
            .channels
            .get_mut(topic)
            .expect("channel declared before write");
        write_to(&mut self.inner, c, log_time_ns, data)
    }

    /// Writes a ROS 2 message; `log_time_ns` is the message's own time (its header stamp).
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        msg: &M,
    ) -> Result<(), WriterError> {
        let mut cdr = CdrWriter::reusing(std::mem::take(&mut self.cdr));
        msg.write_cdr(&mut cdr);
        self.cdr = cdr.finish();
        match self.channels.get_mut(topic) {
            // The hot path: one lookup of a channel already open with this type.
            Some(c) if c.type_name == M::TYPE_NAME => {
                write_to(&mut self.inner, c, log_time_ns, &self.cdr)
            }
            _ => {
                self.declare::<M>(topic)?;
                let data = std::mem::take(&mut self.cdr);
                let written = self.write_raw(topic, log_time_ns, &data);
                self.cdr = data;
                written
            }
        }
    }

    /// Writes a metadata record (a string map).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), WriterError> {
        self.inner.write_metadata(&Metadata {
            name: name.into(),
            metadata: entries,
        })?;
        Ok(())
    }

    /// Attaches a file; times are zero so that outputs stay byte-identical across runs.
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), WriterError> {
        let header = AttachmentHeader {
            log_time: 0,
            create_time: 0,
            name: name.into(),
            media_type: media_type.into(),
        };
        self.inner.attach(header, data)?;
        Ok(())
    }

    /// Writes the summary and footer; the caller then commits the underlying file.
    pub fn finish(self) -> Result<W, WriterError> {
        Ok(self.inner.finish()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::cdsp::TrainingProgress;
    use crate::msgs::{Header, PointStamped, Vector3Stamped};
    use mcap::records::MessageHeader;
    use std::io::Cursor;

    /// What a test file is made of, in order.
    enum Op {
        Position(String, u64, f64),
        Velocity(String, u64, f64),
        Progress(String, u64, usize),
        Declare(String),
        Metadata(&'static str),
        Attach(&'static str, usize),
    }

    /// The same records through `mcap`'s own writer, with the options cdsp always wrote with.
    fn with_mcap(ops: &[Op], threads: u32) -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("cdsp {}", crate::TOOL_VERSION))
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(threads)
            .create(Cursor::new(Vec::new()))
            .unwrap();
        let (mut schemas, mut channels) = (HashMap::new(), HashMap::<String, (u16, u32)>::new());
        let mut channel =
            |w: &mut mcap::Writer<_>, topic: &str, name: &str, enc: &str, def: &[u8]| {
                if let Some(&(id, _)) = channels.get(topic) {
                    return id;
                }
                let schema = match schemas.get(name) {
                    Some(&id) => id,
                    None => {
                        let id = w.add_schema(name, enc, def).unwrap();
                        schemas.insert(name.to_owned(), id);
                        id
                    }
                };
                let id = w
                    .add_channel(schema, topic, "cdr", &BTreeMap::new())
                    .unwrap();
                channels.insert(topic.to_owned(), (id, 0));
                id
            };
        let mut sequence = HashMap::<u16, u32>::new();
        let mut message = |w: &mut mcap::Writer<_>, id: u16, t: u64, data: &[u8]| {
            let s = sequence.entry(id).or_insert(0);
            let header = MessageHeader {
                channel_id: id,
                sequence: *s,
                log_time: t,
                publish_time: t,
            };
            *s += 1;
            w.write_to_known_channel(&header, data).unwrap();
        };
        for op in ops {
            match op {
                &Op::Position(ref topic, t, x) => {
                    let def = PointStamped::DEFINITION.as_bytes();
                    let id = channel(&mut w, topic, PointStamped::TYPE_NAME, "ros2msg", def);
                    message(&mut w, id, t, &position(t, x).to_cdr());
                }
                &Op::Velocity(ref topic, t, x) => {
                    let def = Vector3Stamped::DEFINITION.as_bytes();
                    let id = channel(&mut w, topic, Vector3Stamped::TYPE_NAME, "ros2msg", def);
                    message(&mut w, id, t, &velocity(t, x).to_cdr());
                }
                &Op::Progress(ref topic, t, n) => {
                    let def = TrainingProgress::DEFINITION.as_bytes();
                    let id = channel(&mut w, topic, TrainingProgress::TYPE_NAME, "ros2msg", def);
                    message(&mut w, id, t, &progress(n).to_cdr());
                }
                Op::Declare(topic) => {
                    let def = PointStamped::DEFINITION.as_bytes();
                    channel(&mut w, topic, PointStamped::TYPE_NAME, "ros2msg", def);
                }
                &Op::Metadata(name) => w
                    .write_metadata(&Metadata {
                        name: name.into(),
                        metadata: meta(),
                    })
                    .unwrap(),
                &Op::Attach(name, n) => w
                    .attach(&mcap::Attachment {
                        log_time: 0,
                        create_time: 0,
                        name: name.into(),
                        media_type: "application/json".into(),
                        data: std::borrow::Cow::Owned(blob(n)),
                    })
                    .unwrap(),
            }
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    fn with_ours(ops: &[Op]) -> Vec<u8> {
        let mut w = Ros2McapWriter::new(Cursor::new(Vec::new())).unwrap();
        for op in ops {
            match op {
                &Op::Position(ref topic, t, x) => w.write(topic, t, &position(t, x)).unwrap(),
                &Op::Velocity(ref topic, t, x) => w.write(topic, t, &velocity(t, x)).unwrap(),
                &Op::Progress(ref topic, t, n) => w.write(topic, t, &progress(n)).unwrap(),
                Op::Declare(topic) => w.declare::<PointStamped>(topic).unwrap(),
                &Op::Metadata(name) => w.metadata(name, meta()).unwrap(),
                &Op::Attach(name, n) => w.attach(name, "application/json", &blob(n)).unwrap(),
            }
        }
        w.finish().unwrap().into_inner()
    }

    fn position(t: u64, x: f64) -> PointStamped {
        PointStamped {
            header: Header::new(t, "openni_depth_frame"),
            point: [x, 0.5, 1.0 + 1e-6 * t as f64],
        }
    }
    fn velocity(t: u64, x: f64) -> Vector3Stamped {
        Vector3Stamped {
            header: Header::new(t, "openni_depth_frame"),
            vector: [x.cos(), 0.0, 1e-9 * t as f64],
        }
    }
    fn progress(n: usize) -> TrainingProgress {
        TrainingProgress {
            phase: "x".repeat(n % 300),
            iteration: n as u32,
            objective: 1.0 / (1 + n) as f64,
            ..TrainingProgress::default()
        }
    }
    fn meta() -> BTreeMap<String, String> {
        BTreeMap::from([("a".into(), "1".into()), ("b".into(), "[2, 3]".into())])
    }
    fn blob(n: usize) -> Vec<u8> {
        (0..n).map(|i| (i * 7 % 251) as u8).collect()
    }

    /// Several chunks of demonstration-like messages, channels opened late, metadata, progress records,
    /// attachments, messages out of time order, a file with nothing but a record, an empty file.
    fn cases() -> Vec<Vec<Op>> {
        let mut demos = Vec::new();
        for k in 0..40_000u64 {
            let t = 1_700_000_000_000_000_000 + k * 33_333_333;
            let x = (k as f64 * 1e-3).sin();
            demos.push(Op::Position("/cdsp/demos/0/position".into(), t, x));
            demos.push(Op::Velocity("/cdsp/demos/0/velocity".into(), t, x));
            if k == 20_000 {
                demos.push(Op::Declare("/cdsp/demos/1/position".into()));
            }
        }
        demos.push(Op::Metadata("cdsp.ingest"));
        let mut model = vec![Op::Declare("/a".into()), Op::Position("/a".into(), 5, 1.0)];
        for k in 0..3_000 {
            model.push(Op::Progress(
                "/cdsp/learn/progress".into(),
                3_000 - k,
                k as usize,
            ));
        }
        model.push(Op::Attach("model.json", 300_000));
        model.push(Op::Position("/a".into(), 2, 2.0));
        model.push(Op::Metadata("cdsp.learn"));
        model.push(Op::Attach("more", 0));
        model.push(Op::Metadata("cdsp.other"));
        // Rollouts: thousands of channels opened at once fill the first chunk with channel records,
        // which zstd's multithreaded mode (mcap's default) compresses differently from its
        // single-threaded mode.
        let topics: Vec<String> = (0..3_000)
            .map(|k| format!("/cdsp/rollouts/{k}/position"))
            .collect();
        let mut rollouts: Vec<Op> = topics.iter().map(|t| Op::Declare(t.clone())).collect();
        for step in 0..60u64 {
            for (k, t) in topics.iter().enumerate() {
                let x = (k as f64 * 0.1 + step as f64).sin();
                rollouts.push(Op::Position(t.clone(), step * 10_000_000, x));
            }
        }
        rollouts.push(Op::Metadata("cdsp.replay"));
        vec![
            demos,
            model,
            rollouts,
            vec![Op::Metadata("only")],
            vec![],
            vec![Op::Declare("/declared/only".into())],
        ]
    }

    #[test]
    fn files_are_byte_for_byte_those_of_mcaps_writer() {
        let cases = cases();
        for (k, ops) in cases.iter().enumerate() {
            let ours = with_ours(ops);
            // mcap's default: a multithreaded zstd stream, one worker per physical core; its output is the
            // same for any number of workers.
            for threads in [1, 2] {
                assert!(
                    ours == with_mcap(ops, threads),
                    "case {k}, {threads} threads: the files differ"
                );
            }
        }
        assert!(with_ours(&cases[0]).len() > 1_000_000, "several chunks");
        // The comparison sees the compression: single-threaded zstd gives other bytes for the rollouts.
        assert!(with_ours(&cases[2]) != with_mcap(&cases[2], 0));
    }

    #[test]
    fn a_topic_keeps_its_type() {
        let mut w = Ros2McapWriter::new(Cursor::new(Vec::new())).unwrap();
        w.write("/a", 1, &PointStamped::default()).unwrap();
        let err = w.write("/a", 2, &Vector3Stamped::default()).unwrap_err();
        assert!(matches!(err, WriterError::TypeMismatch { .. }), "{err}");
        w.write("/a", 3, &PointStamped::default()).unwrap();
    }
}
