//! Reading `rollouts.mcap` (written by `cdsp-replay`, `replay::mcap_sink`; `docs/contract.md`): every
//! rollout's positions and events with its row of the `cdsp.replay` record. A Cartesian model's rollouts are
//! `geometry_msgs/PointStamped` on `/cdsp/rollouts/<k>/position`; a joint-space model's are
//! `sensor_msgs/JointState` on `/cdsp/rollouts/<k>/joint_state`, read back with their joint names and velocities.
//!
//! Below the stages with the other file formats (the Python package reads rollouts with it). The record's
//! part that every reader of rollouts needs — dimension, frame and the table of rollouts — is
//! [`RolloutTable`], defined here; `replay::record::ReplayRecord`, the whole record its writer and
//! `cdsp-replay info` use, is it and what only replay knows (the run's settings, the scene, the model's lineage).
//!
//! ```
//! use contract::msgs::{Header, PointStamped};
//! use contract::{topics, Ros2McapWriter};
//! use formats::rollouts_file::{EndReason, RolloutReport, RolloutRow, RolloutTable};
//!
//! // A rollouts file as cdsp-replay writes one (docs/contract.md): a position channel per rollout and the
//! // `cdsp.replay` record, every value JSON text.
//! let path = std::env::temp_dir().join(format!("cdsp-formats-doctest-{}.mcap", std::process::id()));
//! let mut w = Ros2McapWriter::new(std::fs::File::create(&path)?)?;
//! w.declare::<PointStamped>(&topics::rollout_position(0))?;
//! for (i, x) in [0.5, 0.25, 0.125].into_iter().enumerate() {
//!     let stamp = i as u64 * 10_000_000;
//!     w.write(&topics::rollout_position(0), stamp, &PointStamped { header: Header::new(stamp, "world"), point: [x, 0.0, 0.0] })?;
//! }
//! let report = RolloutReport {
//!     end: EndReason::Converged,
//!     converged: true,
//!     final_error: 0.125,
//!     time_to_goal_s: Some(0.02),
//!     path_length: 0.375,
//!     min_clearance: None,
//!     penetrated: false,
//!     stuck: false,
//!     samples: 3,
//! };
//! let row = RolloutRow { rollout: 0, label: "start 0".into(), arm: None, start: vec![0.5, 0.0], goal: vec![0.0, 0.0], report };
//! let table = RolloutTable { dim: 2, frame_id: "world".into(), space: Default::default(), rollouts: vec![row] };
//! w.metadata(topics::METADATA_REPLAY, formats::record::to_map(&table)?)?;
//! w.finish()?;
//!
//! let file = formats::rollouts_file::read_rollouts(&path)?;
//! std::fs::remove_file(&path)?;
//! assert_eq!((file.dim, file.frame_id.as_str()), (2, "world"));
//! let r = &file.rollouts[0];
//! assert_eq!(r.label, "start 0");
//! assert_eq!(r.row.as_ref().map(|row| row.report.end), Some(EndReason::Converged));
//! assert_eq!(r.stamps_ns, [0, 10_000_000, 20_000_000]);
//! assert_eq!(r.positions.last().map(|p| &p[..3]), Some(&[0.125, 0.0, 0.0][..]));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::dim::MAX_DIM;
use crate::record;
use crate::space::StateSpace;
use contract::msgs::cdsp::ReplayEvent;
use contract::msgs::{JointState, PointStamped};
use contract::{topics, McapFile, ReadError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The part of the `cdsp.replay` record every reader of a rollouts file needs (the keys `dim`, `frame_id` and
/// `rollouts` of the record).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutTable {
    /// The model's dimension (2 to 8).
    pub dim: usize,
    /// The coordinate frame of the positions.
    pub frame_id: String,
    /// What the coordinates are (the model's): omitted for Cartesian models, so their records keep their bytes.
    #[serde(default, skip_serializing_if = "StateSpace::is_cartesian")]
    pub space: StateSpace,
    /// One row per rollout, in rollout order.
    pub rollouts: Vec<RolloutRow>,
}

/// One rollout in the record's table: which it is, where it went from and to, and how it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutRow {
    /// The `k` of its topics.
    pub rollout: usize,
    /// `start 3`, or a task segment's name.
    pub label: String,
    /// The arm of a task segment; `None` for rollouts from starts.
    pub arm: Option<Arm>,
    /// The first position (`dim` coordinates).
    pub start: Vec<f64>,
    /// The goal it was run towards (`dim` coordinates).
    pub goal: Vec<f64>,
    /// How it ended and how close it came to obstacles (stored beside the other keys of the row).
    #[serde(flatten)]
    pub report: RolloutReport,
}

/// Which arm a task segment moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Arm {
    /// The left arm (`left`).
    Left,
    /// The right arm (`right`).
    Right,
}

impl Arm {
    /// The name used in task files, records and messages: `left` or `right`.
    pub fn name(self) -> &'static str {
        match self {
            Arm::Left => "left",
            Arm::Right => "right",
        }
    }
}

/// What happened to one rollout (computed by `replay::report::assess` from the samples).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutReport {
    /// Why the integration stopped.
    pub end: EndReason,
    /// It stopped within the goal tolerance.
    pub converged: bool,
    /// Distance from the goal at the last sample.
    pub final_error: f64,
    /// First time within the goal tolerance (seconds since the rollout's start).
    pub time_to_goal_s: Option<f64>,
    /// Length of the polyline through the samples, in the model's units.
    pub path_length: f64,
    /// Smallest distance to any obstacle surface over the samples (`None` without obstacles).
    pub min_clearance: Option<f64>,
    /// A sample lay inside an obstacle.
    pub penetrated: bool,
    /// Not converged and not moving: blocked by the step guard, or it covered less than the goal
    /// tolerance over the last tenth of the time limit (a spurious equilibrium, e.g. a potential's saddle).
    pub stuck: bool,
    /// Number of samples.
    pub samples: usize,
}

/// Why a rollout ended: the integrator's verdict (`model::integrate`), stored in each row of the record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// Reached the goal tolerance.
    Converged,
    /// Ran out of time before reaching the goal.
    TimeLimit,
    /// The guard refused every step down to a vanishing step size.
    Blocked,
    /// The state became non-finite or left every reasonable bound.
    Diverged,
}

/// Why a rollouts file could not be read.
#[derive(Debug, Error)]
pub enum RolloutsFileError {
    /// The file could not be read as a cdsp MCAP file, has no `cdsp.replay` record, or a channel has the
    /// wrong type or undecodable messages.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A value of the `cdsp.replay` record is not JSON text, or `dim`, `frame_id` or `rollouts` is missing
    /// or malformed, or `dim` is neither 2 nor 3.
    #[error("{path}: metadata record {record} is malformed: {detail}")]
    BadRecord {
        /// The file.
        path: PathBuf,
        /// The record's name.
        record: String,
        /// What is wrong with it.
        detail: String,
    },
    /// A joint-state rollout's message does not hold `dim` positions, or names other joints than the
    /// rollout's first message.
    #[error("{path}: rollout {k}, message {index}: {detail}")]
    BadJointState {
        /// The file.
        path: PathBuf,
        /// The rollout.
        k: usize,
        /// The message's index in the rollout, in stamp order.
        index: usize,
        /// What is wrong with it.
        detail: String,
    },
    /// The file has no rollout channels.
    #[error("{path} holds no rollouts (no /cdsp/rollouts/<k>/position or /cdsp/rollouts/<k>/joint_state topics)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A rollout's channel is declared but empty.
    #[error("{path}: rollout {k} has no samples (its topic exists but carries no messages)")]
    EmptyRollout {
        /// The file.
        path: PathBuf,
        /// The rollout.
        k: usize,
    },
}

/// One rollout as stored: the samples of `/cdsp/rollouts/<k>/position` (or `.../joint_state`) and its row of
/// the record.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRollout {
    /// The `k` of the topic.
    pub index: usize,
    /// `start 3`, or a task segment's name (empty when the record has no row for it).
    pub label: String,
    /// Stamps in nanoseconds on the run's clock, ascending.
    pub stamps_ns: Vec<u64>,
    /// Positions (a joint-space rollout's joint positions), coordinates past the model's dimension 0.
    pub positions: Vec<[f64; MAX_DIM]>,
    /// A joint-space rollout's joint velocities at each sample (the field's), coordinates past the model's
    /// dimension 0; empty for Cartesian rollouts, whose file stores positions only.
    pub velocities: Vec<[f64; MAX_DIM]>,
    /// A joint-space rollout's joint names (the model's), empty for Cartesian rollouts.
    pub joint_names: Vec<String>,
    /// The events of this rollout (perturbations, dwells), in file order.
    pub events: Vec<ReplayEvent>,
    /// The row of the record's `rollouts` table (start, goal, report), `None` when absent.
    pub row: Option<RolloutRow>,
}

/// A whole rollouts file.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutsFile {
    /// 2 for planar models, 3 for positions, the number of joints in joint space (checked to be 2 to 8).
    pub dim: usize,
    /// The frame of every position.
    pub frame_id: String,
    /// What the coordinates are: Cartesian, or the joints of a joint-space model.
    pub space: StateSpace,
    /// Ordered by `k`.
    pub rollouts: Vec<StoredRollout>,
}

/// Reads a rollouts file written by `cdsp-replay`.
pub fn read_rollouts(path: &Path) -> Result<RolloutsFile, RolloutsFileError> {
    let file = McapFile::open(path)?;
    let bad = |detail: String| RolloutsFileError::BadRecord {
        path: path.into(),
        record: topics::METADATA_REPLAY.into(),
        detail,
    };
    let map = file.metadata(topics::METADATA_REPLAY, "cdsp-replay")?;
    let table: RolloutTable = record::from_map(&map).map_err(|e| bad(e.to_string()))?;
    let RolloutTable {
        dim,
        frame_id,
        space,
        rollouts: rows,
    } = table;
    crate::dim::Dim::try_from(dim).map_err(|e| bad(e.to_string()))?;

    // Every rollout is one kind of channel: positions (Cartesian) or joint states (joint space).
    let mut samples: BTreeMap<usize, Vec<Sample>> = BTreeMap::new();
    for topic in file.topics().keys() {
        if let Some(k) = topics::parse_rollout_topic(topic) {
            file.expect_type::<PointStamped>(topic)?;
            samples.insert(k, Vec::new());
        } else if let Some(k) = topics::parse_rollout_joint_state_topic(topic) {
            file.expect_type::<JointState>(topic)?;
            samples.insert(k, Vec::new());
        }
    }
    if samples.is_empty() {
        return Err(RolloutsFileError::Empty { path: path.into() });
    }
    let has_events = file.topics().contains_key(topics::EVENTS);
    if has_events {
        file.expect_type::<ReplayEvent>(topics::EVENTS)?;
    }
    let mut events: BTreeMap<usize, Vec<ReplayEvent>> = BTreeMap::new();
    file.for_each_message(|topic, _, data| {
        if let Some(k) = topics::parse_rollout_topic(topic) {
            let m: PointStamped = file.decode(topic, data)?;
            samples.entry(k).or_default().push(Sample::Point(m));
        } else if let Some(k) = topics::parse_rollout_joint_state_topic(topic) {
            let m: JointState = file.decode(topic, data)?;
            samples.entry(k).or_default().push(Sample::Joints(m));
        } else if has_events && topic == topics::EVENTS {
            let e: ReplayEvent = file.decode(topic, data)?;
            events.entry(e.rollout as usize).or_default().push(e);
        }
        Ok(())
    })?;

    let mut rollouts = Vec::with_capacity(samples.len());
    for (k, mut points) in samples {
        if points.is_empty() {
            return Err(RolloutsFileError::EmptyRollout {
                path: path.into(),
                k,
            });
        }
        // A perturbation repeats its stamp (the jump happens at no time): a stable sort keeps file order.
        points.sort_by_key(|m| m.stamp_ns());
        let row = rows.iter().find(|r| r.rollout == k).cloned();
        let stamps_ns = points.iter().map(Sample::stamp_ns).collect();
        let (mut positions, mut velocities) = (Vec::new(), Vec::new());
        let mut joint_names: Vec<String> = Vec::new();
        for (index, sample) in points.iter().enumerate() {
            match sample {
                Sample::Point(m) => positions.push(padded(&m.point)),
                Sample::Joints(m) => {
                    let bad = |detail: String| RolloutsFileError::BadJointState {
                        path: path.into(),
                        k,
                        index,
                        detail,
                    };
                    if index == 0 {
                        joint_names = m.name.clone();
                    } else if m.name != joint_names {
                        return Err(bad(format!(
                            "names joints {:?}, the rollout's first message {:?}",
                            m.name, joint_names
                        )));
                    }
                    if m.position.len() != dim || m.name.len() != dim {
                        return Err(bad(format!(
                            "has {} names and {} positions, the model is {dim}-D",
                            m.name.len(),
                            m.position.len()
                        )));
                    }
                    if !m.velocity.is_empty() && m.velocity.len() != dim {
                        return Err(bad(format!(
                            "has {} velocities, the model is {dim}-D",
                            m.velocity.len()
                        )));
                    }
                    positions.push(padded(&m.position));
                    if !m.velocity.is_empty() {
                        velocities.push(padded(&m.velocity));
                    }
                }
            }
        }
        rollouts.push(StoredRollout {
            index: k,
            label: row.as_ref().map(|r| r.label.clone()).unwrap_or_default(),
            stamps_ns,
            positions,
            velocities,
            joint_names,
            events: events.remove(&k).unwrap_or_default(),
            row,
        });
    }
    Ok(RolloutsFile {
        dim,
        frame_id,
        space,
        rollouts,
    })
}

/// One message of a rollout's channel.
enum Sample {
    Point(PointStamped),
    Joints(JointState),
}

impl Sample {
    fn stamp_ns(&self) -> u64 {
        let header = match self {
            Sample::Point(m) => &m.header,
            Sample::Joints(m) => &m.header,
        };
        header.stamp.nanos().unwrap_or(0)
    }
}

/// `coords` padded with zeros to a state (at most `MAX_DIM` of them are kept; the callers check the count).
fn padded(coords: &[f64]) -> [f64; MAX_DIM] {
    let mut p = [0.0; MAX_DIM];
    for (dst, src) in p.iter_mut().zip(coords) {
        *dst = *src;
    }
    p
}
