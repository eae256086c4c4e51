//! rosbag2 bags: MCAP storage (profile `ros2`, `cdr` messages) and sqlite3 storage (`.db3` with tables
//! `topics(id, name, type, serialization_format, ...)` and `messages(id, topic_id, timestamp, data)`).
//! Either the storage file or the bag directory (with `metadata.yaml`) is accepted.
//!
//! Messages are CDR and decode with the ROS 2 types of [`contract::msgs`]; only the selected topic is
//! decoded. Messages are taken in storage order (MCAP file order, sqlite3 row id order).
//!
//! MCAP topics are listed from the messages (a channel without messages is not listed): the summary
//! section is not read, so a damaged summary cannot mislead or crash the reader.

use super::joint_state::JointStateMessage;
use super::ros_topics::{MessageKind, StampedPoint, StampedTransform, TopicCollector};
use super::{find_rosbag2_storage, SourceError, SourceOptions};
use crate::recording::{Format, JointRecording, Recording, SampleStore, TrackSample};
use contract::msgs::{
    JointState, PointStamped, PoseStamped, RosMessage, TfMessage, Time, TransformStamped,
};
use contract::CdrError;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The storage file of a bag given as a file or as its directory.
fn storage(path: &Path) -> Result<PathBuf, SourceError> {
    if path.is_dir() {
        find_rosbag2_storage(path)
    } else {
        Ok(path.to_path_buf())
    }
}

/// Reads the selected topic of a rosbag2 MCAP bag.
pub fn open_mcap<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
) -> Result<Recording<S>, SourceError> {
    collect_mcap::<S>(path, options)?.finish(path, Format::Rosbag2Mcap)
}

/// Reads the joint states `options` ask for ([`SourceOptions::joint_state`]) from a rosbag2 MCAP bag.
pub fn open_mcap_joint_states(
    path: &Path,
    options: &SourceOptions,
) -> Result<JointRecording, SourceError> {
    collect_mcap::<Vec<TrackSample>>(path, options)?.finish_joint_states(path, Format::Rosbag2Mcap)
}

/// Reads the joint states `options` ask for ([`SourceOptions::joint_state`]) from a rosbag2 sqlite3 bag.
pub fn open_sqlite_joint_states(
    path: &Path,
    options: &SourceOptions,
) -> Result<JointRecording, SourceError> {
    collect_sqlite::<Vec<TrackSample>>(path, options)?
        .finish_joint_states(path, Format::Rosbag2Sqlite3)
}

/// Reads the topics `options` select from a rosbag2 MCAP bag into a collector.
fn collect_mcap<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
) -> Result<TopicCollector<S>, SourceError> {
    let file_path = storage(path)?;
    let io = |source| SourceError::Io {
        path: file_path.clone(),
        source,
    };
    let file = std::fs::File::open(&file_path).map_err(io)?;
    // SAFETY: read-only map of an input cdsp never writes; see `ros1::open`.
    #[allow(unsafe_code)]
    let data = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
    let corrupt = |detail: String| SourceError::Corrupt {
        path: file_path.clone(),
        detail,
    };
    contract::reader::check_chunks(&data).map_err(|source| SourceError::DamagedMcap {
        path: file_path.clone(),
        source,
    })?;
    let mut collector = TopicCollector::new(options);
    // Channel id → (topic, how to decode it, message count).
    let mut channels: HashMap<u16, (String, Option<MessageKind>, u64)> = HashMap::new();
    let register = |collector: &mut TopicCollector<S>,
                    channel: &mcap::Channel<'_>|
     -> Result<Option<MessageKind>, SourceError> {
        let type_name = channel
            .schema
            .as_ref()
            .map(|s| s.name.as_str())
            .unwrap_or_default();
        let kind = collector.select(&file_path, &channel.topic, type_name)?;
        if kind.is_some() && channel.message_encoding != "cdr" {
            return Err(SourceError::Unsupported {
                path: file_path.clone(),
                detail: format!(
                    "topic {} is encoded as {}; cdsp reads cdr",
                    channel.topic, channel.message_encoding
                ),
            });
        }
        Ok(kind)
    };
    let stream = mcap::MessageStream::new(&data).map_err(|e| corrupt(format!("MCAP: {e}")))?;
    for message in stream {
        let message = message.map_err(|e| corrupt(format!("MCAP: {e}")))?;
        let channel = &message.channel;
        let entry = match channels.get_mut(&channel.id) {
            Some(entry) => entry,
            None => {
                let kind = register(&mut collector, channel)?;
                channels
                    .entry(channel.id)
                    .or_insert((channel.topic.clone(), kind, 0))
            }
        };
        entry.2 += 1;
        if let Some(kind) = entry.1 {
            let topic = &channel.topic;
            decode(&mut collector, kind, topic, message.log_time, &message.data).map_err(|e| {
                corrupt(format!(
                    "message on {} at log time {} ns: {e}",
                    channel.topic, message.log_time
                ))
            })?;
        }
    }
    for (topic, _, count) in channels.values() {
        collector.count(topic, *count);
    }
    Ok(collector)
}

/// Reads the selected topic of a rosbag2 sqlite3 bag.
pub fn open_sqlite<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
) -> Result<Recording<S>, SourceError> {
    collect_sqlite::<S>(path, options)?.finish(path, Format::Rosbag2Sqlite3)
}

/// Reads the topics `options` select from a rosbag2 sqlite3 bag into a collector, topic after topic (each
/// topic's messages in row id order).
fn collect_sqlite<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
) -> Result<TopicCollector<S>, SourceError> {
    use rusqlite::{Connection, OpenFlags};
    let file_path = storage(path)?;
    let db_error = |e: rusqlite::Error| SourceError::Corrupt {
        path: file_path.clone(),
        detail: format!("rosbag2 sqlite3 storage: {e}"),
    };
    let db = Connection::open_with_flags(
        &file_path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(db_error)?;
    let mut collector = TopicCollector::new(options);

    let topics: Vec<(i64, String, String, String)> = db
        .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
        .and_then(|mut s| {
            s.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?
                .collect()
        })
        .map_err(db_error)?;
    let counts: HashMap<i64, u64> = db
        .prepare("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id")
        .and_then(|mut s| {
            s.query_map([], |r| Ok((r.get(0)?, r.get::<_, i64>(1)? as u64)))?
                .collect()
        })
        .map_err(db_error)?;
    let mut selected = Vec::new();
    for (id, name, type_name, serialization) in &topics {
        if let Some(kind) = collector.select(&file_path, name, type_name)? {
            if serialization != "cdr" {
                return Err(SourceError::Unsupported {
                    path: file_path.clone(),
                    detail: format!(
                        "topic {name} is serialized as {serialization}; cdsp reads cdr"
                    ),
                });
            }
            selected.push((*id, name.clone(), kind));
        }
        collector.count(name, counts.get(id).copied().unwrap_or(0));
    }
    for (id, topic, kind) in selected {
        let mut statement = db
            .prepare("SELECT timestamp, data FROM messages WHERE topic_id = ?1 ORDER BY id")
            .map_err(db_error)?;
        let mut rows = statement.query([id]).map_err(db_error)?;
        while let Some(row) = rows.next().map_err(db_error)? {
            let timestamp: i64 = row.get(0).map_err(db_error)?;
            let data = row
                .get_ref(1)
                .and_then(|v| v.as_blob().map_err(Into::into))
                .map_err(db_error)?;
            let bag_ns = u64::try_from(timestamp).map_err(|_| SourceError::Corrupt {
                path: file_path.clone(),
                detail: format!("message on {topic} has a negative timestamp {timestamp}"),
            })?;
            decode(&mut collector, kind, &topic, bag_ns, data).map_err(|e| {
                SourceError::Corrupt {
                    path: file_path.clone(),
                    detail: format!("message on {topic} at timestamp {timestamp} ns: {e}"),
                }
            })?;
        }
    }
    Ok(collector)
}

/// Why a CDR message could not be used.
#[derive(Debug, thiserror::Error)]
enum DecodeError {
    #[error(transparent)]
    Cdr(#[from] CdrError),
    #[error("negative header stamp ({0:?})")]
    NegativeStamp(Time),
}

fn stamp(t: Time) -> Result<u64, DecodeError> {
    t.nanos().ok_or(DecodeError::NegativeStamp(t))
}

fn decode<S: SampleStore>(
    collector: &mut TopicCollector<S>,
    kind: MessageKind,
    topic: &str,
    bag_ns: u64,
    data: &[u8],
) -> Result<(), DecodeError> {
    match kind {
        MessageKind::JointState => {
            let m = JointState::from_cdr(data)?;
            let message = JointStateMessage {
                stamp_ns: stamp(m.header.stamp)?,
                frame: &m.header.frame_id,
                names: m.name.iter().map(String::as_str).collect(),
                positions: m.position,
            };
            collector.joint_state(topic, bag_ns, &message);
        }
        MessageKind::Tf => {
            for t in TfMessage::from_cdr(data)?.transforms {
                let st = StampedTransform {
                    stamp_ns: stamp(t.header.stamp)?,
                    parent: &t.header.frame_id,
                    child: &t.child_frame_id,
                    translation: t.translation,
                    rotation: t.rotation,
                };
                collector.transform(bag_ns, &st);
            }
        }
        MessageKind::Point => {
            let m = PointStamped::from_cdr(data)?;
            collector.point(
                bag_ns,
                &StampedPoint {
                    stamp_ns: stamp(m.header.stamp)?,
                    frame: &m.header.frame_id,
                    position: m.point,
                },
            );
        }
        MessageKind::Pose => {
            let m = PoseStamped::from_cdr(data)?;
            collector.point(
                bag_ns,
                &StampedPoint {
                    stamp_ns: stamp(m.header.stamp)?,
                    frame: &m.header.frame_id,
                    position: m.pose.position,
                },
            );
        }
        MessageKind::Transform => {
            let m = TransformStamped::from_cdr(data)?;
            collector.point(
                bag_ns,
                &StampedPoint {
                    stamp_ns: stamp(m.header.stamp)?,
                    frame: &m.header.frame_id,
                    position: m.translation,
                },
            );
        }
    }
    Ok(())
}
