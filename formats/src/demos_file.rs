//! `demos.mcap`: writing demonstrations in the channel contract (`docs/contract.md`) and reading them back.
//!
//! Cartesian demonstrations are a `geometry_msgs/msg/PointStamped` position channel and a
//! `geometry_msgs/msg/Vector3Stamped` velocity channel each; joint-space ones (the record's `space` names the
//! joints) one `sensor_msgs/msg/JointState` channel each, whose messages carry the joints' names, positions and
//! velocities, so that ROS tools plot them by joint.

use crate::demonstration::Demonstration;
use crate::ingest_record::IngestRecord;
use crate::point::Point;
use crate::record;
use crate::space::StateSpace;
use contract::msgs::{Header, JointState, PointStamped, Time, Vector3Stamped};
use contract::{topics, McapFile, ReadError, Ros2McapWriter, WriterError};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Demonstrations with the record of how they were made.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    /// The demonstrations in `k` order.
    pub demos: Vec<Demonstration>,
    /// How they were made.
    pub record: IngestRecord,
    /// SHA-256 of the demos file itself, when read from disk (the next stage's provenance).
    pub file_sha256: Option<String>,
}

/// Why a demos file could not be read or written.
#[derive(Debug, Error)]
pub enum DemosFileError {
    /// The file could not be read as a cdsp MCAP file, has no `cdsp.ingest` record, or a demonstration
    /// channel has the wrong type or undecodable messages.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Writing the file failed.
    #[error(transparent)]
    Write(#[from] WriterError),
    /// The `cdsp.ingest` record does not parse, or its `dim` is not 2 or 3.
    #[error("{path}: metadata record {record} is malformed: {detail}")]
    BadRecord {
        /// The file.
        path: PathBuf,
        /// The record's name.
        record: String,
        /// What is wrong with it.
        detail: String,
    },
    /// A demonstration's position and velocity channels hold different numbers of messages.
    #[error("{path}: demonstration {k} has {positions} positions but {velocities} velocities")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// The demonstration.
        k: usize,
        /// Messages on its position channel.
        positions: usize,
        /// Messages on its velocity channel.
        velocities: usize,
    },
    /// A demonstration's velocity is stamped at another time than the position it pairs with.
    #[error("{path}: demonstration {k}: velocity stamp {velocity_ns} does not match position stamp {position_ns}")]
    StampMismatch {
        /// The file.
        path: PathBuf,
        /// The demonstration.
        k: usize,
        /// The position's stamp (ns).
        position_ns: u64,
        /// The velocity's stamp (ns).
        velocity_ns: u64,
    },
    /// A joint-space demonstration's message does not give every joint of the record's space.
    #[error("{path}: demonstration {k}: {detail}")]
    BadJointState {
        /// The file.
        path: PathBuf,
        /// The demonstration.
        k: usize,
        /// What is wrong.
        detail: String,
    },
    /// The file has no demonstration channels.
    #[error("{path} holds no demonstrations (no /cdsp/demos/<k>/position or /cdsp/demos/<k>/joint_state topics)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A demonstration's channels are declared but empty. ingest never writes a demonstration without
    /// samples; learning and scoring need at least one.
    #[error("{path}: demonstration {k} has no samples (its topics exist but carry no messages)")]
    EmptyDemo {
        /// The file.
        path: PathBuf,
        /// The demonstration.
        k: usize,
    },
}

/// Writes every demonstration's channels (in the record's space) and the `cdsp.ingest` record:
/// [`write_demo_messages`], then [`write_ingest_record`].
pub fn write_demos<W: Write + Seek>(
    writer: &mut Ros2McapWriter<W>,
    demos: &[Demonstration],
    record: &IngestRecord,
) -> Result<(), WriterError> {
    write_demo_messages(writer, demos, &record.space)?;
    write_ingest_record(writer, record)
}

/// The `cdsp.ingest` record, after the demonstrations ([`write_demo_messages`]); it names the
/// recording's hash, which a tool may still be computing while the messages are written.
pub fn write_ingest_record<W: Write + Seek>(
    writer: &mut Ros2McapWriter<W>,
    record: &IngestRecord,
) -> Result<(), WriterError> {
    writer.metadata(topics::METADATA_INGEST, record::to_map(record)?)
}

/// Writes every demonstration's channels: position and velocity for Cartesian data, joint states in joint
/// space.
///
/// Channels are declared in demonstration order and messages written demonstration by demonstration,
/// so the same input always gives the same bytes.
pub fn write_demo_messages<W: Write + Seek>(
    writer: &mut Ros2McapWriter<W>,
    demos: &[Demonstration],
    space: &StateSpace,
) -> Result<(), WriterError> {
    if let StateSpace::Joints { .. } = space {
        return write_joint_states(writer, demos, &space.joint_names());
    }
    for k in 0..demos.len() {
        writer.declare::<PointStamped>(&topics::demo_position(k))?;
        writer.declare::<Vector3Stamped>(&topics::demo_velocity(k))?;
    }
    for (k, demo) in demos.iter().enumerate() {
        let (pos_topic, vel_topic) = (topics::demo_position(k), topics::demo_velocity(k));
        // One message of each kind, refilled sample after sample: no allocation per message.
        let mut position = PointStamped {
            header: Header::new(0, &demo.frame_id),
            point: [0.0; 3],
        };
        let mut velocity = Vector3Stamped {
            header: position.header.clone(),
            vector: [0.0; 3],
        };
        for ((&t, p), v) in demo
            .stamps_ns
            .iter()
            .zip(&demo.positions)
            .zip(&demo.velocities)
        {
            position.header.stamp = Time::from_nanos(t);
            position.point = [p[0], p[1], p[2]];
            writer.write(&pos_topic, t, &position)?;
            velocity.header.stamp = position.header.stamp;
            velocity.vector = [v[0], v[1], v[2]];
            writer.write(&vel_topic, t, &velocity)?;
        }
    }
    Ok(())
}

/// Writes every demonstration as a `sensor_msgs/msg/JointState` channel of the joints `names`.
fn write_joint_states<W: Write + Seek>(
    writer: &mut Ros2McapWriter<W>,
    demos: &[Demonstration],
    names: &[&str],
) -> Result<(), WriterError> {
    for k in 0..demos.len() {
        writer.declare::<JointState>(&topics::demo_joint_state(k))?;
    }
    let n = names.len();
    for (k, demo) in demos.iter().enumerate() {
        let topic = topics::demo_joint_state(k);
        // One message, refilled sample after sample.
        let mut message = JointState {
            header: Header::new(0, &demo.frame_id),
            name: names.iter().map(|&s| s.to_owned()).collect(),
            position: vec![0.0; n],
            velocity: vec![0.0; n],
            effort: Vec::new(),
        };
        for ((&t, p), v) in demo
            .stamps_ns
            .iter()
            .zip(&demo.positions)
            .zip(&demo.velocities)
        {
            message.header.stamp = Time::from_nanos(t);
            message.position.copy_from_slice(&p.as_slice()[..n]);
            message.velocity.copy_from_slice(&v.as_slice()[..n]);
            writer.write(&topic, t, &message)?;
        }
    }
    Ok(())
}

/// Reads the demonstrations of a `demos.mcap` written by `cdsp-ingest` (or of any file that carries them, such
/// as `model.mcap`).
pub fn read_demonstrations(path: &Path) -> Result<DemoSet, DemosFileError> {
    demos_from(&McapFile::open(path)?)
}

/// The demonstrations of an MCAP file already read (a model file is read once for everything it holds).
pub fn demos_from(file: &McapFile) -> Result<DemoSet, DemosFileError> {
    let path = file.path();
    let map = file.metadata(topics::METADATA_INGEST, "cdsp-ingest")?;
    let bad = |detail: String| DemosFileError::BadRecord {
        path: path.into(),
        record: topics::METADATA_INGEST.into(),
        detail,
    };
    let record: IngestRecord = record::from_map(&map).map_err(|e| bad(e.to_string()))?;
    crate::dim::Dim::try_from(record.dim).map_err(|e| bad(e.to_string()))?;
    if let StateSpace::Joints { joints } = &record.space {
        if joints.len() != record.dim {
            return Err(bad(format!(
                "dim is {} but the space has {} joints",
                record.dim,
                joints.len()
            )));
        }
        let demos = joint_demos_from(file, &record)?;
        return Ok(DemoSet {
            demos,
            record,
            file_sha256: Some(file.sha256()),
        });
    }

    let mut positions: BTreeMap<usize, Vec<PointStamped>> = BTreeMap::new();
    let mut velocities: BTreeMap<usize, Vec<Vector3Stamped>> = BTreeMap::new();
    for (topic, _) in file.topics() {
        if let Some((k, what)) = topics::parse_demo_topic(&topic) {
            match what {
                "position" => file.expect_type::<PointStamped>(&topic)?,
                "velocity" => file.expect_type::<Vector3Stamped>(&topic)?,
                _ => continue,
            }
            positions.entry(k).or_default();
            velocities.entry(k).or_default();
        }
    }
    file.for_each_message(|topic, _, data| {
        match topics::parse_demo_topic(topic) {
            Some((k, "position")) => positions
                .entry(k)
                .or_default()
                .push(file.decode(topic, data)?),
            Some((k, "velocity")) => velocities
                .entry(k)
                .or_default()
                .push(file.decode(topic, data)?),
            _ => {}
        }
        Ok(())
    })?;
    if positions.is_empty() {
        return Err(DemosFileError::Empty { path: path.into() });
    }

    let mut demos = Vec::with_capacity(positions.len());
    for (k, mut pos) in positions {
        let mut vel = velocities.remove(&k).unwrap_or_default();
        if pos.len() != vel.len() {
            return Err(DemosFileError::Mismatch {
                path: path.into(),
                k,
                positions: pos.len(),
                velocities: vel.len(),
            });
        }
        if pos.is_empty() {
            return Err(DemosFileError::EmptyDemo {
                path: path.into(),
                k,
            });
        }
        // Readers may deliver messages in log-time order across chunks; order by stamp to be safe.
        pos.sort_by_key(|m| m.header.stamp);
        vel.sort_by_key(|m| m.header.stamp);
        let mut demo = Demonstration {
            frame_id: pos
                .first()
                .map(|m| m.header.frame_id.clone())
                .unwrap_or_default(),
            dim: record.dim,
            stamps_ns: Vec::with_capacity(pos.len()),
            positions: Vec::with_capacity(pos.len()),
            velocities: Vec::with_capacity(pos.len()),
        };
        for (p, v) in pos.iter().zip(&vel) {
            let (position_ns, velocity_ns) = (
                p.header.stamp.nanos().unwrap_or(0),
                v.header.stamp.nanos().unwrap_or(0),
            );
            if position_ns != velocity_ns {
                return Err(DemosFileError::StampMismatch {
                    path: path.into(),
                    k,
                    position_ns,
                    velocity_ns,
                });
            }
            demo.stamps_ns.push(position_ns);
            demo.positions.push(crate::point::padded(&p.point));
            demo.velocities.push(crate::point::padded(&v.vector));
        }
        demos.push(demo);
    }
    let file_sha256 = Some(file.sha256());
    Ok(DemoSet {
        demos,
        record,
        file_sha256,
    })
}

/// The joint-space demonstrations of `file`, whose record is `record`: each joint's position and velocity
/// taken by name from every message.
fn joint_demos_from(
    file: &McapFile,
    record: &IngestRecord,
) -> Result<Vec<Demonstration>, DemosFileError> {
    let path = file.path();
    let mut messages: BTreeMap<usize, Vec<JointState>> = BTreeMap::new();
    for (topic, _) in file.topics() {
        if let Some((k, "joint_state")) = topics::parse_demo_topic(&topic) {
            file.expect_type::<JointState>(&topic)?;
            messages.entry(k).or_default();
        }
    }
    file.for_each_message(|topic, _, data| {
        if let Some((k, "joint_state")) = topics::parse_demo_topic(topic) {
            messages
                .entry(k)
                .or_default()
                .push(file.decode(topic, data)?);
        }
        Ok(())
    })?;
    if messages.is_empty() {
        return Err(DemosFileError::Empty { path: path.into() });
    }
    let names = record.space.joint_names();
    let mut demos = Vec::with_capacity(messages.len());
    for (k, mut samples) in messages {
        if samples.is_empty() {
            return Err(DemosFileError::EmptyDemo {
                path: path.into(),
                k,
            });
        }
        // Readers may deliver messages in log-time order across chunks; order by stamp to be safe.
        samples.sort_by_key(|m| m.header.stamp);
        let bad = |detail: String| DemosFileError::BadJointState {
            path: path.into(),
            k,
            detail,
        };
        let mut demo = Demonstration {
            frame_id: samples[0].header.frame_id.clone(),
            dim: record.dim,
            stamps_ns: Vec::with_capacity(samples.len()),
            positions: Vec::with_capacity(samples.len()),
            velocities: Vec::with_capacity(samples.len()),
        };
        for m in &samples {
            let stamp_ns = m.header.stamp.nanos().unwrap_or(0);
            let (mut position, mut velocity) = (Point::zeros(), Point::zeros());
            for (j, name) in names.iter().enumerate() {
                let at = (m.name.iter().position(|n| n == name))
                    .filter(|&i| i < m.position.len() && i < m.velocity.len())
                    .ok_or_else(|| {
                        bad(format!(
                            "the message at {stamp_ns} ns gives no position and velocity of joint {name} (it names {})",
                            m.name.join(", ")
                        ))
                    })?;
                (position[j], velocity[j]) = (m.position[at], m.velocity[at]);
            }
            demo.stamps_ns.push(stamp_ns);
            demo.positions.push(position);
            demo.velocities.push(velocity);
        }
        demos.push(demo);
    }
    Ok(demos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use contract::AtomicOutput;

    fn sample() -> (Vec<Demonstration>, IngestRecord) {
        let demo = |offset: f64| Demonstration {
            frame_id: "openni_depth_frame".into(),
            dim: 3,
            stamps_ns: (0..5).map(|i| 1_000_000_000 + i * 33_333_333).collect(),
            positions: (0..5)
                .map(|i| crate::point::padded(&[offset + i as f64, 0.5, -0.25]))
                .collect(),
            velocities: (0..5)
                .map(|_| crate::point::padded(&[30.0, 0.0, 0.0]))
                .collect(),
        };
        let record = crate::test_support::record("kinect.bag", Some("1"), 2);
        (vec![demo(0.0), demo(10.0)], record)
    }

    fn write(path: &Path, demos: &[Demonstration], record: &IngestRecord) {
        let out = AtomicOutput::create(path, &[]).unwrap();
        let mut w = Ros2McapWriter::new(out).unwrap();
        write_demos(&mut w, demos, record).unwrap();
        w.finish().unwrap().commit().unwrap();
    }

    #[test]
    fn round_trip_is_exact_and_deterministic() {
        let dir = tempfile::tempdir().unwrap();
        let (demos, record) = sample();
        let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
        write(&a, &demos, &record);
        write(&b, &demos, &record);
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        let set = read_demonstrations(&a).unwrap();
        assert_eq!(set.demos, demos);
        assert_eq!(set.record, record);
        assert_eq!(set.file_sha256.unwrap(), contract::sha256_file(&a).unwrap());
    }

    #[test]
    fn joint_space_demonstrations_are_joint_states_with_names_and_read_back() {
        use crate::space::{Joint, JointUnit};
        let dir = tempfile::tempdir().unwrap();
        let names = [
            "right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2",
        ];
        let demo = |offset: f64| Demonstration {
            frame_id: String::new(),
            dim: 7,
            stamps_ns: (0..4).map(|i| 2_000_000_000 + i * 10_000_000).collect(),
            positions: (0..4)
                .map(|i| crate::point::padded(&[offset, 0.1 * i as f64, -1.0, 2.0, 0.0, 0.5, 3.5]))
                .collect(),
            velocities: (0..4)
                .map(|_| crate::point::padded(&[0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
                .collect(),
        };
        let demos = vec![demo(0.0), demo(0.25)];
        let mut record = crate::test_support::record("teach.bag", None, 2);
        record.dim = 7;
        record.space = StateSpace::Joints {
            joints: names
                .iter()
                .map(|n| Joint {
                    name: (*n).into(),
                    unit: JointUnit::Radian,
                })
                .collect(),
        };
        let path = dir.path().join("joints.mcap");
        write(&path, &demos, &record);
        let file = McapFile::open(&path).unwrap();
        let topics: Vec<String> = file.topics().into_keys().collect();
        assert_eq!(
            topics,
            ["/cdsp/demos/0/joint_state", "/cdsp/demos/1/joint_state"]
        );
        let set = read_demonstrations(&path).unwrap();
        assert_eq!(set.demos, demos);
        assert_eq!(set.record, record);
        // The record names the joints; a Cartesian record has no `space` key at all.
        let map = file
            .metadata(topics::METADATA_INGEST, "cdsp-ingest")
            .unwrap();
        assert!(map["space"].contains("right_w2"), "{map:?}");
        let (cartesian, record) = sample();
        let plain = dir.path().join("plain.mcap");
        write(&plain, &cartesian, &record);
        let map = McapFile::open(&plain)
            .unwrap()
            .metadata(topics::METADATA_INGEST, "cdsp-ingest")
            .unwrap();
        assert!(!map.contains_key("space"));
    }

    #[test]
    fn a_file_without_the_record_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plain.mcap");
        let out = AtomicOutput::create(&path, &[]).unwrap();
        let mut w = Ros2McapWriter::new(out).unwrap();
        w.write("/cdsp/demos/0/position", 1, &PointStamped::default())
            .unwrap();
        w.finish().unwrap().commit().unwrap();
        let err = read_demonstrations(&path).unwrap_err().to_string();
        assert!(err.contains("cdsp.ingest"), "{err}");
    }
}
