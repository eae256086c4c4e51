//! Reading `rollouts.mcap` (written by `cdsp-replay`, `replay::mcap_sink`; `docs/contract.md`): every
//! rollout's positions and events with its row of the `cdsp.replay` record.
//!
//! Below the stages with the other file formats (the Python package reads rollouts with it).
//!
//! ```
//! use contract::msgs::{Header, PointStamped};
//! use contract::{topics, Ros2McapWriter};
//! use std::collections::BTreeMap;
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
//! let record = BTreeMap::from([
//!     ("dim".to_string(), "2".to_string()),
//!     ("frame_id".to_string(), "\"world\"".to_string()),
//!     ("rollouts".to_string(), r#"[{"rollout": 0, "label": "start 0", "end": "converged"}]"#.to_string()),
//! ]);
//! w.metadata(topics::METADATA_REPLAY, record)?;
//! w.finish()?;
//!
//! let file = formats::rollouts_file::read_rollouts(&path)?;
//! std::fs::remove_file(&path)?;
//! assert_eq!((file.dim, file.frame_id.as_str()), (2, "world"));
//! let r = &file.rollouts[0];
//! assert_eq!((r.label.as_str(), r.row["end"].as_str()), ("start 0", Some("converged")));
//! assert_eq!(r.stamps_ns, [0, 10_000_000, 20_000_000]);
//! assert_eq!(r.positions.last(), Some(&[0.125, 0.0, 0.0]));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use contract::msgs::cdsp::ReplayEvent;
use contract::msgs::PointStamped;
use contract::{topics, McapFile, ReadError};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a rollouts file could not be read.
#[derive(Debug, Error)]
pub enum RolloutsFileError {
    /// The file could not be read as a cdsp MCAP file, has no `cdsp.replay` record, or a channel has the
    /// wrong type or undecodable messages.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A value of the `cdsp.replay` record is not JSON text, or `dim`, `frame_id` or `rollouts` is missing
    /// or malformed.
    #[error("{path}: metadata record {record} is malformed: {detail}")]
    BadRecord {
        /// The file.
        path: PathBuf,
        /// The record's name.
        record: String,
        /// What is wrong with it.
        detail: String,
    },
    /// The file has no rollout channels.
    #[error("{path} holds no rollouts (no /cdsp/rollouts/<k>/position topics)")]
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

/// One rollout as stored: the samples of `/cdsp/rollouts/<k>/position` and its row of the record.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredRollout {
    /// The `k` of the topic.
    pub index: usize,
    /// `start 3`, or a task segment's name (empty when the record has no row for it).
    pub label: String,
    /// Stamps in nanoseconds on the run's clock, ascending.
    pub stamps_ns: Vec<u64>,
    /// Positions, unused coordinates 0.
    pub positions: Vec<[f64; 3]>,
    /// The events of this rollout (perturbations, dwells), in file order.
    pub events: Vec<ReplayEvent>,
    /// The row of the record's `rollouts` table (start, goal, report), `null` when absent.
    pub row: serde_json::Value,
}

/// A whole rollouts file.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutsFile {
    /// 2 for planar models, 3 otherwise (checked to be one of them).
    pub dim: usize,
    /// The frame of every position.
    pub frame_id: String,
    /// The `cdsp.replay` record, every value parsed from its JSON text.
    pub record: BTreeMap<String, serde_json::Value>,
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
    let record = file
        .metadata(topics::METADATA_REPLAY, "cdsp-replay")?
        .into_iter()
        .map(
            |(k, v)| match serde_json::from_str::<serde_json::Value>(&v) {
                Ok(value) => Ok((k, value)),
                Err(e) => Err(bad(format!("{k} is not JSON text: {e}"))),
            },
        )
        .collect::<Result<BTreeMap<_, _>, _>>()?;
    let dim = match record.get("dim").and_then(|d| d.as_u64()) {
        Some(d @ (2 | 3)) => d as usize,
        other => return Err(bad(format!("dim is {other:?}, expected 2 or 3"))),
    };
    let frame_id = record
        .get("frame_id")
        .and_then(|f| f.as_str())
        .ok_or_else(|| bad("frame_id is missing or not a string".into()))?
        .to_string();
    let rows = record
        .get("rollouts")
        .and_then(|r| r.as_array())
        .ok_or_else(|| bad("rollouts is missing or not a list".into()))?;

    let mut samples: BTreeMap<usize, Vec<PointStamped>> = BTreeMap::new();
    for topic in file.topics().keys() {
        if let Some(k) = topics::parse_rollout_topic(topic) {
            file.expect_type::<PointStamped>(topic)?;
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
            samples
                .entry(k)
                .or_default()
                .push(file.decode(topic, data)?);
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
        points.sort_by_key(|m| m.header.stamp.nanos().unwrap_or(0));
        let row = rows
            .iter()
            .find(|r| r.get("rollout").and_then(|i| i.as_u64()) == Some(k as u64))
            .cloned()
            .unwrap_or(serde_json::Value::Null);
        rollouts.push(StoredRollout {
            index: k,
            label: row
                .get("label")
                .and_then(|l| l.as_str())
                .unwrap_or_default()
                .to_string(),
            stamps_ns: points
                .iter()
                .map(|m| m.header.stamp.nanos().unwrap_or(0))
                .collect(),
            positions: points.iter().map(|m| m.point).collect(),
            events: events.remove(&k).unwrap_or_default(),
            row,
        });
    }
    Ok(RolloutsFile {
        dim,
        frame_id,
        record,
        rollouts,
    })
}
