//! [`Ros2McapWriter`]: every MCAP file cdsp writes goes through here, so all of them are rosbag2-compatible
//! (profile `ros2`, `ros2msg` schemas, `cdr` messages) and deterministic (no wall-clock time anywhere).

use crate::msgs::RosMessage;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum WriterError {
    #[error("MCAP write failed: {0}")]
    Mcap(#[from] mcap::McapError),
    /// Encoding a metadata record's values (every value is JSON text).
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

/// Writes ROS 2 messages (CDR) into one MCAP file.
pub struct Ros2McapWriter<W: Write + Seek> {
    inner: Writer<W>,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, ChannelInfo>,
}

impl<W: Write + Seek> Ros2McapWriter<W> {
    pub fn new(w: W) -> Result<Self, WriterError> {
        let inner = WriteOptions::new()
            .profile("ros2")
            .library(format!("cdsp {}", crate::TOOL_VERSION))
            .compression(Some(mcap::Compression::Zstd))
            .create(w)?;
        Ok(Self {
            inner,
            schemas: HashMap::new(),
            channels: HashMap::new(),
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
                let id = self.inner.add_schema(type_name, "ros2msg", schema)?;
                self.schemas.insert(type_name.into(), id);
                id
            }
        };
        let id = self
            .inner
            .add_channel(schema_id, topic, "cdr", &BTreeMap::new())?;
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
        let header = MessageHeader {
            channel_id: c.id,
            sequence: c.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        c.sequence += 1;
        self.inner.write_to_known_channel(&header, data)?;
        Ok(())
    }

    /// Writes a ROS 2 message; `log_time_ns` is the message's own time (its header stamp).
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        msg: &M,
    ) -> Result<(), WriterError> {
        self.declare::<M>(topic)?;
        self.write_raw(topic, log_time_ns, &msg.to_cdr())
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
