//! The `cdsp.replay` metadata record of a rollouts file (`docs/contract.md`), written and read through
//! `formats::record` (every value JSON text), and `cdsp-replay info`'s view of it.

use crate::generate::{Replay, Settings};
use crate::obstacles::Scene;
use crate::report::{RolloutReport, Summary};
use contract::{topics, McapFile, ReadError};
use model::lineage::{FileRef, Lineage};
use model::{Certification, ModelLineage, Provenance};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The record as written (`mcap_sink::metadata`).
#[derive(Serialize)]
pub struct ReplayRecord<'a> {
    /// The version of the tools that wrote it.
    pub tool_version: &'a str,
    /// The model file the field came from, if any.
    pub model_path: &'a Option<String>,
    /// SHA-256 of the model file (hex), if any.
    pub model_sha256: &'a Option<String>,
    /// Whether the model's certificate was verified.
    pub certified: bool,
    /// The verified certificate's details, or why it failed.
    pub certification: &'a Certification,
    /// The model's `cdsp.learn` record, its demonstrations' `cdsp.ingest` record and its provenance.
    pub lineage: &'a Option<ModelLineage>,
    /// The model's dimension.
    pub dim: usize,
    /// The coordinate frame of the positions.
    pub frame_id: &'a str,
    /// Every setting of the run.
    pub settings: &'a Settings,
    /// The obstacles, if any.
    pub scene: &'a Option<Scene>,
    /// Totals over the rollouts.
    pub summary: &'a Summary,
    /// One row per rollout, in rollout order.
    pub rollouts: Vec<TableRow<'a>>,
}

/// One rollout in the record's table.
#[derive(Serialize)]
pub struct TableRow<'a> {
    rollout: usize,
    label: &'a str,
    arm: Option<&'static str>,
    start: &'a [f64],
    goal: &'a [f64],
    #[serde(flatten)]
    report: &'a RolloutReport,
}

impl<'a> ReplayRecord<'a> {
    /// The record of `replay` (the robot sink adds its `robot` entry to the map).
    pub fn of(replay: &'a Replay) -> Self {
        let dim = replay.dim;
        let p = &replay.provenance;
        ReplayRecord {
            tool_version: contract::TOOL_VERSION,
            model_path: &p.model_path,
            model_sha256: &p.model_sha256,
            certified: p.certification.is_certified(),
            certification: &p.certification,
            lineage: &p.lineage,
            dim,
            frame_id: &replay.frame_id,
            settings: &replay.settings,
            scene: &replay.scene,
            summary: &replay.summary,
            rollouts: (replay.rollouts.iter().enumerate())
                .map(|(k, r)| TableRow {
                    rollout: k,
                    label: &r.label,
                    arm: r.arm.map(|a| a.name()),
                    start: &r.start[..dim],
                    goal: &r.goal[..dim],
                    report: &r.report,
                })
                .collect(),
        }
    }

    /// The metadata map (each field under its key, as JSON text).
    pub fn to_map(&self) -> Result<BTreeMap<String, String>, serde_json::Error> {
        formats::record::to_map(self)
    }
}

/// What `cdsp-replay info` reads back from a record.
#[derive(Debug, Clone, Deserialize)]
struct StoredRecord {
    model_path: Option<String>,
    model_sha256: Option<String>,
    certified: bool,
    settings: serde_json::Value,
    summary: serde_json::Value,
    lineage: StoredLineage,
}

#[derive(Debug, Clone, Deserialize)]
struct StoredLineage {
    model_provenance: Provenance,
}

/// Why `cdsp-replay info` cannot read a rollouts file.
#[derive(Debug, Error)]
pub enum InfoError {
    /// The file is not a readable MCAP file, or has no `cdsp.replay` record.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The record is there but its values do not parse.
    #[error("{path}: the cdsp.replay record is not readable: {detail}")]
    Record {
        /// The file.
        path: PathBuf,
        /// What did not parse.
        detail: String,
    },
}

/// A model's lineage followed by the rollouts made from it (`lineage` keys plus `rollouts`).
#[derive(Debug, Clone, Serialize)]
pub struct RolloutLineage {
    /// The model's lineage (recording, demonstrations, model).
    #[serde(flatten)]
    pub model: Lineage,
    /// The rollouts file and its SHA-256, if one was written.
    pub rollouts: Option<FileRef>,
}

impl fmt::Display for RolloutLineage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.model)?;
        match &self.rollouts {
            Some(r) => write!(f, "\n-> rollouts  {r}"),
            None => Ok(()),
        }
    }
}

/// `cdsp-replay info`: what a rollouts file was made from (`--json` prints it as is).
#[derive(Debug, Clone, Serialize)]
pub struct RolloutsInfo {
    /// The rollouts file's path.
    pub rollouts: String,
    /// Whether the model's certificate was verified when the rollouts were made.
    pub certified: bool,
    /// The record's `summary`, as stored.
    pub summary: serde_json::Value,
    /// The record's `settings`, as stored.
    pub settings: serde_json::Value,
    /// What the rollouts were made from.
    pub lineage: RolloutLineage,
}

impl RolloutsInfo {
    /// Reads the `cdsp.replay` record of `path` (read once, hashed from memory).
    pub fn read(path: &Path) -> Result<RolloutsInfo, InfoError> {
        let file = McapFile::open(path)?;
        let map = file.metadata(topics::METADATA_REPLAY, "cdsp-replay")?;
        let record: StoredRecord =
            formats::record::from_map(&map).map_err(|e| InfoError::Record {
                path: path.into(),
                detail: e.to_string(),
            })?;
        let model = Lineage::of_model(
            &record.lineage.model_provenance,
            record.model_path.as_deref().unwrap_or("-"),
            record.model_sha256.as_deref().unwrap_or("-"),
        );
        let rollouts = Some(FileRef {
            path: Some(path.display().to_string()),
            sha256: file.sha256(),
        });
        Ok(RolloutsInfo {
            rollouts: path.display().to_string(),
            certified: record.certified,
            summary: record.summary,
            settings: record.settings,
            lineage: RolloutLineage { model, rollouts },
        })
    }
}

impl fmt::Display for RolloutsInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let count = |key: &str| self.summary[key].as_u64().unwrap_or(0);
        writeln!(
            f,
            "rollouts {}: {}/{} converged, {} stuck, {} diverged, {} penetrating{}",
            self.rollouts,
            count("converged"),
            count("rollouts"),
            count("stuck"),
            count("diverged"),
            count("penetrating"),
            if self.certified {
                ""
            } else {
                " (model not certified)"
            }
        )?;
        write!(f, "lineage:\n{}", self.lineage)
    }
}

/// What `cdsp-replay` prints after a run (`--json`: the object of `docs/pipeline.md`).
pub struct RunSummary<'a> {
    /// The rollouts file written, if any.
    pub mcap: Option<&'a Path>,
    /// The PNG of the rollouts written, if any.
    pub plot: Option<&'a Path>,
    /// The PNG of the robot's joint angles written, if any.
    pub joints_plot: Option<&'a Path>,
    /// The model file.
    pub model_path: &'a Path,
    /// The loaded model (its hash, certification and provenance).
    pub model: &'a model::LoadedModel,
    /// What was generated.
    pub replay: &'a Replay,
    /// The SHA-256 of the rollouts file written (`mcap`).
    pub rollouts_sha256: Option<String>,
}

impl RunSummary<'_> {
    fn lineage(&self) -> RolloutLineage {
        let model = Lineage::of_model(
            &self.model.model.provenance,
            &self.model_path.display().to_string(),
            &self.model.sha256,
        );
        let rollouts = (self.mcap.zip(self.rollouts_sha256.as_ref())).map(|(p, sha256)| FileRef {
            path: Some(p.display().to_string()),
            sha256: sha256.clone(),
        });
        RolloutLineage { model, rollouts }
    }

    /// The `--json` object: outputs, model, summary and lineage.
    pub fn json(&self) -> serde_json::Value {
        let path = |p: Option<&Path>| p.map(|p| p.display().to_string());
        serde_json::json!({
            "outputs": { "mcap": path(self.mcap), "plot": path(self.plot), "joints_plot": path(self.joints_plot) },
            "model": {
                "path": self.model_path.display().to_string(),
                "sha256": self.model.sha256,
                "certified": self.model.certification.is_certified(),
            },
            "summary": self.replay.summary,
            "lineage": self.lineage(),
        })
    }
}

impl fmt::Display for RunSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.replay.summary.line())?;
        write!(f, "lineage:\n{}", self.lineage())
    }
}
