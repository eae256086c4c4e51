//! [`Ros2McapWriter`]: every MCAP file cdsp writes goes through here, so all of them are rosbag2-compatible
//! (profile `ros2`, `ros2msg` schemas, `cdr` messages) and deterministic (no wall-clock time anywhere).

use crate::cdr::CdrWriter;
use crate::msgs::RosMessage;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use serde::Serialize;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum WriterError {
    #[error("MCAP write failed: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("JSON encoding failed: {0}")]
    Json(#[from] serde_json::Error),
    #[error("topic {topic} was opened with type {existing}, not {requested}")]
    TypeMismatch {
        topic: String,
        existing: String,
        requested: String,
    },
}

struct ChannelInfo {
    id: u16,
    type_name: String,
    sequence: u32,
}

/// Writes one message on channel `c`, numbering it in the channel's sequence.
fn write_to<W: Write + Seek>(
    inner: &mut Writer<W>,
    c: &mut ChannelInfo,
    log_time_ns: u64,
    data: &[u8],
) -> Result<(), WriterError> {
    let header = MessageHeader {
        channel_id: c.id,
        sequence: c.sequence,
        log_time: log_time_ns,
        publish_time: log_time_ns,
    };
    c.sequence += 1;
    inner.write_to_known_channel(&header, data)?;
    Ok(())
}

/// Writes ROS 2 messages (CDR) and cdsp's JSON records into one MCAP file.
pub struct Ros2McapWriter<W: Write + Seek> {
    inner: Writer<W>,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, ChannelInfo>,
    /// The CDR encoding of the message being written, its memory reused from message to message.
    cdr: Vec<u8>,
}

/// The options of every file cdsp writes.
fn options() -> WriteOptions {
    WriteOptions::new()
        .profile("ros2")
        .library(format!("cdsp {}", crate::TOOL_VERSION))
        .compression(Some(mcap::Compression::Zstd))
        // zstd in the calling thread. mcap's default, a multithreaded zstd stream, compresses a chunk of
        // up to 8 MiB (cdsp's are 1 MiB) as one job on one worker while the caller waits, to the same
        // bytes; but it takes locks on each of the handful of writes mcap makes per message.
        .compression_threads(0)
}

impl<W: Write + Seek> Ros2McapWriter<W> {
    pub fn new(w: W) -> Result<Self, WriterError> {
        Ok(Self {
            inner: options().create(w)?,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            cdr: Vec::new(),
        })
    }

    fn channel(
        &mut self,
        topic: &str,
        type_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<u16, WriterError> {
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
                let id = self.inner.add_schema(type_name, schema_encoding, schema)?;
                self.schemas.insert(type_name.into(), id);
                id
            }
        };
        let id = self
            .inner
            .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())?;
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
        self.channel(
            topic,
            M::TYPE_NAME,
            "ros2msg",
            M::DEFINITION.as_bytes(),
            "cdr",
        )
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

    /// Writes a cdsp record that has no ROS type, as JSON with a JSON schema.
    pub fn write_json<T: Serialize>(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
        log_time_ns: u64,
        value: &T,
    ) -> Result<(), WriterError> {
        self.channel(
            topic,
            schema_name,
            "jsonschema",
            json_schema.as_bytes(),
            "json",
        )?;
        let data = serde_json::to_vec(value)?;
        self.write_raw(topic, log_time_ns, &data)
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
        self.inner.attach(&Attachment {
            log_time: 0,
            create_time: 0,
            name: name.into(),
            media_type: media_type.into(),
            data: Cow::Borrowed(data),
        })?;
        Ok(())
    }

    /// Writes the summary and footer; the caller then commits the underlying file.
    pub fn finish(mut self) -> Result<W, WriterError> {
        self.inner.finish()?;
        Ok(self.inner.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, PointStamped, Vector3Stamped};
    use std::io::Cursor;

    /// Three megabytes of demonstration-like messages (several 1 MiB chunks), with a metadata record.
    fn fill<W: Write + Seek>(w: &mut Ros2McapWriter<W>) {
        for k in 0..40_000u64 {
            let t = 1_700_000_000_000_000_000 + k * 33_333_333;
            let x = (k as f64 * 1e-3).sin();
            let header = Header::new(t, "openni_depth_frame");
            w.write(
                "/cdsp/demos/0/position",
                t,
                &PointStamped {
                    header: header.clone(),
                    point: [x, 0.5, 1.0 + 1e-6 * k as f64],
                },
            )
            .unwrap();
            w.write(
                "/cdsp/demos/0/velocity",
                t,
                &Vector3Stamped {
                    header,
                    vector: [x.cos(), 0.0, 1e-6],
                },
            )
            .unwrap();
        }
        w.metadata("cdsp.test", BTreeMap::from([("k".into(), "v".into())]))
            .unwrap();
    }

    #[test]
    fn single_threaded_zstd_writes_the_bytes_of_mcaps_default() {
        let mut ours = Ros2McapWriter::new(Cursor::new(Vec::new())).unwrap();
        fill(&mut ours);
        let ours = ours.finish().unwrap().into_inner();
        // The same writer over mcap's default, a multithreaded zstd stream (one thread per physical
        // core; two here whatever the machine).
        let inner = options()
            .compression_threads(2)
            .create(Cursor::new(Vec::new()))
            .unwrap();
        let mut theirs = Ros2McapWriter {
            inner,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            cdr: Vec::new(),
        };
        fill(&mut theirs);
        let theirs = theirs.finish().unwrap().into_inner();
        assert!(ours.len() > 1_000_000, "{} bytes", ours.len());
        assert!(ours == theirs, "the files differ");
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
