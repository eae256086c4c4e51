//! The `cdsp.replay` metadata record of a rollouts file (`docs/contract.md`): [`ReplayRecord`], written and
//! read through `formats::record` (every value JSON text), and what `cdsp-replay` prints ([`RolloutsInfo`] for
//! `info`, [`RunSummary`] after a run).

use crate::generate::{Replay, Settings};
use crate::limits::LimitsReport;
use crate::obstacles::Scene;
use crate::report::Summary;
use contract::{topics, McapFile, ReadError};
use formats::rollouts_file::{RolloutRow, RolloutTable};
use model::lineage::{FileRef, Lineage};
use model::{Certification, ModelLineage};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The `cdsp.replay` record: where the field came from, every setting of the run, the obstacles, the totals
/// and a row per rollout. The one type its writer (`mcap_sink`) and its readers (`cdsp-replay info`; the
/// dimension, frame and rows through [`RolloutTable`], which `formats::rollouts_file` reads) use. A file written
/// with `--robot` also has a `robot` key (`robot_sink`), which this record leaves aside.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReplayRecord {
    /// The version of the tools that wrote it.
    pub tool_version: String,
    /// The model file the field came from, if any.
    pub model_path: Option<String>,
    /// SHA-256 of the model file (hex), if any.
    pub model_sha256: Option<String>,
    /// Whether the model's certificate was verified.
    pub certified: bool,
    /// The verified certificate's details, or why it failed.
    pub certification: Certification,
    /// The model's `cdsp.learn` record, its demonstrations' `cdsp.ingest` record and its provenance.
    pub lineage: Option<ModelLineage>,
    /// The dimension, the frame and one row per rollout (keys `dim`, `frame_id`, `rollouts`).
    #[serde(flatten)]
    pub table: RolloutTable,
    /// Every setting of the run.
    pub settings: Settings,
    /// The obstacles, if any.
    pub scene: Option<Scene>,
    /// Totals over the rollouts.
    pub summary: Summary,
    /// A joint-space replay's rollouts against the robot's joint limits (absent when none were checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limits: Option<LimitsReport>,
}

impl ReplayRecord {
    /// The record of `replay`.
    pub fn of(replay: &Replay) -> Self {
        let dim = replay.dim;
        let p = &replay.source;
        let rollouts = (replay.rollouts.iter().enumerate())
            .map(|(k, r)| RolloutRow {
                rollout: k,
                label: r.label.clone(),
                arm: r.arm,
                start: r.start[..dim].to_vec(),
                goal: r.goal[..dim].to_vec(),
                report: r.report.clone(),
            })
            .collect();
        ReplayRecord {
            tool_version: contract::TOOL_VERSION.into(),
            model_path: p.model_path.clone(),
            model_sha256: p.model_sha256.clone(),
            certified: p.certification.is_certified(),
            certification: p.certification.clone(),
            lineage: p.lineage.clone(),
            table: RolloutTable {
                dim,
                frame_id: replay.frame_id.clone(),
                space: replay.space.clone(),
                rollouts,
            },
            settings: replay.settings.clone(),
            scene: replay.scene.clone(),
            summary: replay.summary.clone(),
            joint_limits: replay.limits.clone(),
        }
    }

    /// The metadata map (each field under its key, as JSON text).
    pub fn to_map(&self) -> Result<BTreeMap<String, String>, serde_json::Error> {
        formats::record::to_map(self)
    }

    /// The record of a metadata map.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<Self, serde_json::Error> {
        formats::record::from_map(map)
    }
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
    /// The record's `summary`.
    pub summary: Summary,
    /// The record's `settings`.
    pub settings: Settings,
    /// What the rollouts were made from.
    pub lineage: RolloutLineage,
}

impl RolloutsInfo {
    /// Reads the `cdsp.replay` record of `path` (read once, hashed from memory).
    pub fn read(path: &Path) -> Result<RolloutsInfo, InfoError> {
        let file = McapFile::open(path)?;
        let map = file.metadata(topics::METADATA_REPLAY, "cdsp-replay")?;
        let bad = |detail: String| InfoError::Record {
            path: path.into(),
            detail,
        };
        let record = ReplayRecord::from_map(&map).map_err(|e| bad(e.to_string()))?;
        let lineage = record
            .lineage
            .ok_or_else(|| bad("it names no model (no lineage)".into()))?;
        let model = Lineage::of_model(
            &lineage.model_provenance,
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
        let s = &self.summary;
        writeln!(
            f,
            "rollouts {}: {}/{} converged, {} stuck, {} diverged, {} penetrating{}",
            self.rollouts,
            s.converged,
            s.rollouts,
            s.stuck,
            s.diverged,
            s.penetrating,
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
        let mut json = serde_json::json!({
            "outputs": { "mcap": path(self.mcap), "plot": path(self.plot), "joints_plot": path(self.joints_plot) },
            "model": {
                "path": self.model_path.display().to_string(),
                "sha256": self.model.sha256,
                "certified": self.model.certification.is_certified(),
            },
            "summary": self.replay.summary,
            "lineage": self.lineage(),
        });
        // Only joint-space replays are checked against joint limits; other summaries keep their keys.
        if let Some(limits) = &self.replay.limits {
            json["joint_limits"] = serde_json::json!(limits);
        }
        json
    }
}

impl fmt::Display for RunSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.replay.summary.line())?;
        if let Some(limits) = &self.replay.limits {
            writeln!(f, "{}", limits.line())?;
        }
        write!(f, "lineage:\n{}", self.lineage())
    }
}
