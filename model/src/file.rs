//! [`Model`]: what `model.mcap` stores (attachment `cdsp-model.json`) and what `replay` evaluates.
//!
//! A model file is also a demos file: it carries the demonstrations it was fitted on, written with
//! `formats::write_demos` together with their original `cdsp.ingest` record, so `formats::read_demonstrations`
//! works on it and the lineage travels with the model. Beside them: the model attachment, the
//! training-progress channel and the `cdsp.learn` metadata record.

use crate::certificate::{
    self, Certificate, CertificateError, CertificateReport, Coordinates, FlowBounds, WarpBounds,
};
use crate::flow::ShearFlow;
use crate::lineage::DemosInput;
use crate::net::ContractingNet;
use crate::settings::{DataOptions, FitSettings, ProgressRecord, Selection, StopReason};
use crate::warp::Warp;
use contract::{
    topics, AtomicOutput, McapFile, OutputError, ReadError, Ros2McapWriter, WriterError,
};
use formats::{DemoSet, DemosFileError, SourceRef, MAX_DIM};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The version of the `cdsp-model.json` layout this build writes and reads. Version 2 added the optional
/// warp (`warp`, `warp_bounds`), version 3 the optional flow (`flow`, `flow_bounds`); older files read as
/// models without them.
pub const FORMAT_VERSION: u32 = 3;

/// Why a model file could not be read or written.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The file could not be read as a cdsp MCAP file, or has no `cdsp-model.json` attachment.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The model attachment is not JSON, or not the JSON of a model.
    #[error("{path}: {name} is not valid JSON for a cdsp model: {detail}")]
    Json {
        /// The model file.
        path: PathBuf,
        /// The attachment's name.
        name: String,
        /// What serde found wrong.
        detail: String,
    },
    /// The model was written by a newer cdsp with a layout this build does not know.
    #[error("{path}: {name} has format_version {found}, newer than this version of cdsp reads ({FORMAT_VERSION}); update cdsp")]
    NewerFormat {
        /// The model file.
        path: PathBuf,
        /// The attachment's name.
        name: String,
        /// Its `format_version`.
        found: u64,
    },
    /// The model attachment has no `format_version`: not a model cdsp wrote.
    #[error("{path}: {name} has no format_version field, so it is not a cdsp model")]
    NoVersion {
        /// The model file.
        path: PathBuf,
        /// The attachment's name.
        name: String,
    },
    /// The model's parts do not fit together (dimensions, both a warp and a flow) or its scale or goal is
    /// not a usable number.
    #[error("{path}: inconsistent model: {detail}")]
    Inconsistent {
        /// The model file.
        path: PathBuf,
        /// What does not fit.
        detail: String,
    },
    /// The demonstrations the model file carries cannot be read.
    #[error(transparent)]
    Demos(#[from] DemosFileError),
    /// The output file could not be created, written or renamed into place.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Writing the MCAP records failed.
    #[error(transparent)]
    Write(#[from] WriterError),
    /// The model could not be serialised to JSON.
    #[error("cannot encode the model: {0}")]
    Encode(#[from] serde_json::Error),
    /// A record of the training-progress channel names no phase of a fit.
    #[error("{path}: training progress: {detail}")]
    Progress {
        /// The model file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// The `cdsp.learn` metadata record does not parse.
    #[error("{path}: metadata record {record} is malformed: {detail}")]
    BadRecord {
        /// The model file.
        path: PathBuf,
        /// The record's name.
        record: String,
        /// What is wrong with it.
        detail: String,
    },
}

/// Summary numbers of the fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitStats {
    /// Why the certified iterations stopped.
    pub stop: StopReason,
    /// Final objective of the fit.
    pub objective: f64,
    /// Objective of the unconstrained warm start (a lower bound of what the certified fit can reach).
    pub unconstrained_objective: f64,
    /// Number of certified steps taken.
    pub certified_steps: usize,
    /// Samples the fit was run on (at most `max_train_samples`).
    pub train_samples: usize,
    /// Samples of the used demonstrations in all.
    pub total_samples: usize,
    /// Velocity RMSE over every sample of the used demonstrations, world units per second.
    pub vrmse: f64,
    /// Largest distance of a demonstration's end point from their mean, world units.
    pub goal_spread: f64,
    /// Number of seeded random restarts of the warm start. (Training time in seconds is deliberately
    /// absent: outputs must be byte-identical across runs.)
    pub lm_restarts: usize,
    /// How `--model auto` chose the flow (absent for other models and files before format 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection: Option<Selection>,
}

/// Where the model came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The cdsp version that fitted the model.
    pub tool_version: String,
    /// SHA-256 of the demos file the fit read (none when it read several: see `inputs`).
    pub demos_sha256: Option<String>,
    /// Indices of the used demonstrations in that file, or in the files of `inputs` concatenated in
    /// order (in the model file they are renumbered 0..).
    pub demos_used: Vec<usize>,
    /// The recordings the demonstrations were made from (from the embedded `cdsp.ingest` record).
    pub sources: Vec<SourceRef>,
    /// Every demos file the fit read, in order, with its sha256 (empty in models written before it).
    #[serde(default)]
    pub inputs: Vec<DemosInput>,
}

/// A learned vector field `ẋ = s · f((x − goal)/s)` with its certificate; `f = g` (the network) without a
/// warp, `f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0))` with one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// The `cdsp-model.json` layout version the model was written with ([`FORMAT_VERSION`] when made).
    pub format_version: u32,
    /// State dimension n, 2 to 8 (`formats::Dim`).
    pub dim: usize,
    /// Training goal, world units.
    pub goal: Vec<f64>,
    /// Scale s: z = (x − goal)/s.
    pub scale: f64,
    /// The contracting network g (the whole field when there is no warp).
    pub net: ContractingNet,
    /// The diffeomorphism φ in front of g (absent: φ = identity, as in every version 1 file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warp: Option<Warp>,
    /// The warp's certified bounds as computed when the model was made; `verify` recomputes them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warp_bounds: Option<WarpBounds>,
    /// The ridge-shear flow φ in front of g (the default family since format 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow: Option<ShearFlow>,
    /// The flow's certified bounds as computed when the model was made; `verify` recomputes them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow_bounds: Option<FlowBounds>,
    /// The metric the fit used (row-major); only [`Model::verify`] says whether it certifies anything.
    pub metric: Vec<f64>,
    /// The requested contraction rate (1/s).
    pub rate: f64,
    /// Absent for `--unconstrained` models.
    pub certificate: Option<Certificate>,
    /// Every setting of the fit.
    pub settings: FitSettings,
    /// How the training set was chosen.
    pub data: DataOptions,
    /// Summary numbers of the fit.
    pub fit: FitStats,
    /// Where the model came from.
    pub provenance: Provenance,
    /// Mean sampling period of the demonstrations, seconds (replay's default RK4 step).
    pub sample_period_s: f64,
}

impl Model {
    /// Reads the model attachment of a `model.mcap` ([`ModelFile::read`] reads everything the file holds).
    pub fn load(path: &Path) -> Result<Model, ModelError> {
        Self::from_file(&McapFile::open(path)?)
    }

    /// The model attachment of an MCAP file already read.
    pub fn from_file(file: &McapFile) -> Result<Model, ModelError> {
        let bytes = file.attachment(topics::MODEL_ATTACHMENT)?;
        Self::from_json(file.path(), &bytes)
    }

    fn from_json(path: &Path, bytes: &[u8]) -> Result<Model, ModelError> {
        let name = topics::MODEL_ATTACHMENT.to_string();
        let json = |e: serde_json::Error| ModelError::Json {
            path: path.into(),
            name: name.clone(),
            detail: e.to_string(),
        };
        let value: serde_json::Value = serde_json::from_slice(bytes).map_err(json)?;
        let version = value
            .get("format_version")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| ModelError::NoVersion {
                path: path.into(),
                name: name.clone(),
            })?;
        if version > FORMAT_VERSION as u64 {
            return Err(ModelError::NewerFormat {
                path: path.into(),
                name,
                found: version,
            });
        }
        let model: Model = serde_json::from_value(value).map_err(json)?;
        model.check().map_err(|detail| ModelError::Inconsistent {
            path: path.into(),
            detail,
        })?;
        Ok(model)
    }

    fn check(&self) -> Result<(), String> {
        formats::Dim::try_from(self.dim).map_err(|e| e.to_string())?;
        if self.net.dim() != self.dim
            || self.goal.len() != self.dim
            || self.metric.len() != self.dim * self.dim
        {
            return Err(format!(
                "network, goal and metric do not all have dimension {}",
                self.dim
            ));
        }
        if let Some(w) = &self.warp {
            if w.dim() != self.dim {
                return Err(format!(
                    "the warp is {}-D, the model {}-D",
                    w.dim(),
                    self.dim
                ));
            }
        }
        if let Some(f) = &self.flow {
            if f.dim() != self.dim {
                return Err(format!(
                    "the flow is {}-D, the model {}-D",
                    f.dim(),
                    self.dim
                ));
            }
            if self.warp.is_some() {
                return Err("a model has a warp or a flow, not both".into());
            }
        }
        if !(self.scale > 0.0 && self.scale.is_finite()) || self.goal.iter().any(|g| !g.is_finite())
        {
            return Err("scale must be positive and goal finite".into());
        }
        Ok(())
    }

    /// The state dimension n.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The training goal (world units).
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    /// `out = s · f((x − goal)/s)`: the velocity at `x` for a reach to `goal` (world units, no allocation).
    #[inline]
    pub fn velocity(&self, x: &[f64], goal: &[f64], out: &mut [f64]) {
        let n = self.dim;
        let mut z = [0.0; MAX_DIM];
        let mut f = [0.0; MAX_DIM];
        for c in 0..n {
            z[c] = (x[c] - goal[c]) / self.scale;
        }
        match (&self.flow, &self.warp) {
            (Some(flow), _) => flow.field(&self.net, &z[..n], &mut f[..n]),
            (None, Some(warp)) => warp.field(&self.net, &z[..n], &mut f[..n]),
            (None, None) => self.net.eval(&z[..n], &mut f[..n]),
        }
        for c in 0..n {
            out[c] = self.scale * f[c];
        }
    }

    /// `∂ẋ/∂x` at `x`, row-major dim×dim; scaling cancels (s · J(z) · 1/s), so it is `J(z)`.
    pub fn jacobian(&self, x: &[f64], goal: &[f64], out: &mut [f64]) {
        let n = self.dim;
        let mut z = [0.0; MAX_DIM];
        let mut f = [0.0; MAX_DIM];
        for c in 0..n {
            z[c] = (x[c] - goal[c]) / self.scale;
        }
        match (&self.flow, &self.warp) {
            (Some(flow), _) => {
                flow.field_with_jacobian(&self.net, &z[..n], &mut f[..n], &mut out[..n * n])
            }
            (None, Some(warp)) => {
                warp.field_with_jacobian(&self.net, &z[..n], &mut f[..n], &mut out[..n * n])
            }
            (None, None) => self
                .net
                .eval_with_jacobian(&z[..n], &mut f[..n], &mut out[..n * n]),
        }
    }

    /// Recomputes the certificate from the parameters alone.
    pub fn verify(&self) -> Result<CertificateReport, CertificateError> {
        let cert = self.certificate.as_ref().ok_or(CertificateError::Missing)?;
        let orphan = (self.warp.is_none() && self.warp_bounds.is_some())
            || (self.flow.is_none() && self.flow_bounds.is_some());
        if orphan {
            return Err(CertificateError::WarpBoundsMissing);
        }
        certificate::verify_model(&self.net, self.coordinates(), cert)
    }

    /// The change of coordinates in front of the network, with its stored bounds.
    pub fn coordinates(&self) -> Coordinates<'_> {
        match (&self.flow, &self.warp) {
            (Some(flow), _) => Coordinates::Shear {
                flow,
                stored: self.flow_bounds.as_ref(),
            },
            (None, Some(warp)) => Coordinates::Residual {
                warp,
                stored: self.warp_bounds.as_ref(),
            },
            (None, None) => Coordinates::Identity,
        }
    }

    /// Mean sampling period of the demonstrations, seconds (replay's default RK4 step).
    pub fn sample_period_s(&self) -> f64 {
        self.sample_period_s
    }

    /// The model family in words: the flow with its size, the paper's network, or the warped network.
    pub fn family_name(&self) -> String {
        match (&self.flow, &self.warp) {
            (Some(f), _) => format!(
                "certified flow: {} ridge shears of {} spline pieces in front of a linear contracting field",
                f.layers().len(),
                f.knots().segments
            ),
            (None, Some(w)) => format!(
                "the paper's network (h = {}) behind a residual warp of {} layers",
                self.net.hidden(),
                w.layers().len()
            ),
            (None, None) => format!("the paper's network (h = {})", self.net.hidden()),
        }
    }

    /// `cdsp-learn certify`: the certificate recomputed from the parameters, the exact vertex margin where
    /// it is cheap (h ≤ 16) and the sampled witness over [`certificate::witness_points`] (500 per radius):
    /// `max λ_max(sym(M J_g) + λM)` at the points where g is evaluated.
    pub fn audit(&self) -> Result<Audit, CertificateError> {
        let report = self.verify()?;
        let n = self.dim;
        let vertex_margin = (self.net.hidden() <= certificate::MAX_VERTEX_HIDDEN)
            .then(|| {
                let m = nalgebra::DMatrix::from_row_slice(n, n, &report.metric);
                certificate::vertex_margin(&self.net, &m, report.rate)
            })
            .transpose()?;
        let points = certificate::witness_points(n, 500, 0);
        let (metric, rate) = (&report.metric, report.rate);
        let witness_margin = match self.coordinates() {
            Coordinates::Identity => certificate::sampled_witness(&self.net, metric, rate, &points),
            Coordinates::Residual { warp, .. } => {
                let map = |z: &[f64], y: &mut [f64]| warp.map(z, y);
                certificate::sampled_witness_mapped(&self.net, map, metric, rate, &points)
            }
            Coordinates::Shear { flow, .. } => {
                let map = |z: &[f64], y: &mut [f64]| flow.map(z, y);
                certificate::sampled_witness_mapped(&self.net, map, metric, rate, &points)
            }
        };
        Ok(Audit {
            report,
            vertex_margin,
            witness_margin,
            witness_points: points.len(),
        })
    }
}

/// What `cdsp-learn certify` checks beyond the certificate itself.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Audit {
    /// The certificate as recomputed by [`Model::verify`].
    pub report: CertificateReport,
    /// The exact margin over the 2^h slope vertices (h ≤ 16).
    pub vertex_margin: Option<f64>,
    /// The sampled witness (a valid certificate implies witness ≤ margin; positive refutes contraction).
    pub witness_margin: f64,
    /// Number of sampled points the witness was evaluated at.
    pub witness_points: usize,
}

/// Everything a `model.mcap` holds: the model, the demonstrations it was fitted on (with the `cdsp.ingest`
/// record of the file they came from) and the training progress. [`ModelFile::read`] and
/// [`ModelFile::write`] are the one way such a file is read and written; the `cdsp.learn` record is derived
/// from the model ([`LearnRecord::of`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// The model.
    pub model: Model,
    /// The demonstrations used; `file_sha256` is the model file's own when read from disk.
    pub demos: DemoSet,
    /// The training-progress records, in fit order.
    pub progress: Vec<ProgressRecord>,
}

impl ModelFile {
    /// Reads everything from `path`, opening and reading it once.
    pub fn read(path: &Path) -> Result<ModelFile, ModelError> {
        let file = McapFile::open(path)?;
        let model = Model::from_file(&file)?;
        let demos = formats::demos_from(&file)?;
        let progress = crate::progress::read(&file)?;
        Ok(ModelFile {
            model,
            demos,
            progress,
        })
    }

    /// Writes `path` atomically; `inputs` are paths it must not overwrite.
    pub fn write(&self, path: &Path, inputs: &[&Path]) -> Result<(), ModelError> {
        let out = AtomicOutput::create(path, inputs)?;
        let mut w = Ros2McapWriter::new(out)?;
        formats::write_demos(&mut w, &self.demos.demos, &self.demos.record)?;
        crate::progress::write(&mut w, &self.progress)?;
        let bytes = serde_json::to_vec_pretty(&self.model)?;
        w.attach(topics::MODEL_ATTACHMENT, "application/json", &bytes)?;
        let record = LearnRecord::of(&self.model, self.model.verify().is_ok());
        w.metadata(topics::METADATA_LEARN, formats::record::to_map(&record)?)?;
        w.finish()?.commit()?;
        Ok(())
    }
}

/// The `cdsp.learn` metadata record (`docs/contract.md`): what a tool that does not parse the model
/// attachment needs to know about the fit. Every value is JSON text; before format 3, `tool_version` and
/// `demos_sha256` were written raw, and `""` for no `demos_sha256` ([`LearnRecord::read`] reads them).
///
/// It lives here rather than in `cdsp-formats` with the other records because what it holds — the fit's
/// settings, the training data's options, why the fit stopped — are the model's types ([`crate::settings`]),
/// which a reader of a model file needs anyway; it is still the one type its writer ([`ModelFile::write`]) and
/// every reader use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnRecord {
    /// The cdsp version that wrote the file.
    pub tool_version: String,
    /// The `cdsp-model.json` layout version.
    pub format_version: u32,
    /// SHA-256 of the demos file fitted on; `None` when the fit read several (see `inputs`).
    pub demos_sha256: Option<String>,
    /// Indices of the used demonstrations, through the input files in order.
    pub demos_used: Vec<usize>,
    /// Every demos file the fit read, in order (empty in models written before it).
    #[serde(default)]
    pub inputs: Vec<DemosInput>,
    /// Every setting of the fit.
    pub settings: FitSettings,
    /// How the training set was chosen.
    pub data: DataOptions,
    /// Why the certified iterations stopped.
    pub stop: StopReason,
    /// Whether the certificate verified when the file was written (a reader verifies again).
    pub certified: bool,
}

/// The keys of `cdsp.learn` that models before format 3 wrote as raw text instead of JSON text.
const RAW_BEFORE_FORMAT_3: [&str; 2] = ["tool_version", "demos_sha256"];

impl LearnRecord {
    /// The `cdsp.learn` record of a model file already read, as stored (also from models of formats 1 and 2).
    pub fn read(file: &McapFile) -> Result<LearnRecord, ModelError> {
        let map = file.metadata(topics::METADATA_LEARN, "cdsp-learn")?;
        let legacy = map
            .get("format_version")
            .and_then(|v| v.parse::<u32>().ok())
            .is_some_and(|v| v < 3);
        let raw: &[&str] = if legacy { &RAW_BEFORE_FORMAT_3 } else { &[] };
        let mut record: LearnRecord =
            formats::record::from_map_with_raw(&map, raw).map_err(|e| ModelError::BadRecord {
                path: file.path().into(),
                record: topics::METADATA_LEARN.into(),
                detail: e.to_string(),
            })?;
        if legacy && record.demos_sha256.as_deref() == Some("") {
            record.demos_sha256 = None;
        }
        Ok(record)
    }

    /// The record of `model`; `certified`: whether its certificate verified (the caller has verified it).
    pub fn of(model: &Model, certified: bool) -> LearnRecord {
        let p = &model.provenance;
        LearnRecord {
            tool_version: p.tool_version.clone(),
            format_version: model.format_version,
            demos_sha256: p.demos_sha256.clone(),
            demos_used: p.demos_used.clone(),
            inputs: p.inputs.clone(),
            settings: model.settings.clone(),
            data: model.data.clone(),
            stop: model.fit.stop.clone(),
            certified,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newer_and_unversioned_formats_are_refused() {
        let p = Path::new("m.mcap");
        let err = Model::from_json(p, br#"{"format_version": 4, "dim": 2}"#).unwrap_err();
        assert!(
            matches!(err, ModelError::NewerFormat { found: 4, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("newer"), "{err}");
        assert!(matches!(
            Model::from_json(p, br#"{"dim": 2}"#).unwrap_err(),
            ModelError::NoVersion { .. }
        ));
        assert!(matches!(
            Model::from_json(p, b"not json").unwrap_err(),
            ModelError::Json { .. }
        ));
    }
}
