//! Loading a model with everything a program that runs it records about it:
//! its sha256, whether its certificate verifies, the demonstrations it carries and their lineage.

use crate::certificate::{CertificateReport, MethodKind};
use crate::file::{LearnRecord, Model, ModelError, ModelFile, Provenance};
use crate::settings::ProgressRecord;
use formats::{DemoSet, IngestRecord};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a model could not be loaded for running.
#[derive(Debug, Error)]
pub enum LoadError {
    /// Names the file itself.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The demonstrations the model file carries cannot be read.
    #[error("cannot read the demonstrations stored in model {path}: {source}")]
    Demos {
        /// The model file.
        path: PathBuf,
        /// What is wrong with them.
        source: formats::DemosFileError,
    },
    /// The certificate does not verify and uncertified models were not allowed. (How to allow them is the
    /// caller's to say: the tools and the Python package add their own hint.)
    #[error(
        "model {path} is not certified as contracting: {reason}. Its rollouts may not converge"
    )]
    Uncertified {
        /// The model file.
        path: PathBuf,
        /// Why the certificate does not verify.
        reason: String,
    },
}

/// Whether the model carries a valid contraction certificate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Certification {
    /// `verify()` recomputed the certificate from the parameters.
    Certified {
        /// What the verified certificate is.
        detail: Verified,
    },
    /// Used only with `--allow-uncertified`: convergence is not guaranteed.
    Uncertified {
        /// Why the certificate does not verify.
        reason: String,
    },
    /// An analytic field (tests, benchmarks), not a learned model.
    Analytic {
        /// What the field is, e.g. `linear test field`.
        description: String,
    },
}

/// The verified certificate as a program that ran the model records it: method, rate, margin and metric
/// (what [`CertificateReport`] holds beyond them is recomputed by whoever needs it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verified {
    /// How the certificate covers the slope box.
    pub method: MethodKind,
    /// λ in 1/s, as certified.
    pub rate: f64,
    /// Largest eigenvalue that had to be negative.
    pub margin: f64,
    /// M, row-major.
    pub metric: Vec<f64>,
}

impl From<&CertificateReport> for Verified {
    fn from(report: &CertificateReport) -> Self {
        Verified {
            method: report.method,
            rate: report.rate,
            margin: report.margin,
            metric: report.metric.clone(),
        }
    }
}

impl Certification {
    /// `false` only for [`Certification::Uncertified`].
    pub fn is_certified(&self) -> bool {
        !matches!(self, Certification::Uncertified { .. })
    }
}

/// A model with what replay records about it.
pub struct LoadedModel {
    /// The model.
    pub model: Model,
    /// The demonstrations stored in the model file, with their `cdsp.ingest` record.
    pub demos: DemoSet,
    /// SHA-256 of the model file, lower-case hex.
    pub sha256: String,
    /// Whether the certificate verified.
    pub certification: Certification,
    /// The `cdsp.learn` and `cdsp.ingest` records and the model's provenance.
    pub lineage: ModelLineage,
    /// The fit's progress records, which the model file stores beside it.
    pub progress: Vec<ProgressRecord>,
}

/// Where a loaded model came from, as a rollouts file records it (`cdsp.replay` → `lineage`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelLineage {
    /// The model's `cdsp.learn` record.
    #[serde(rename = "cdsp.learn")]
    pub learn: LearnRecord,
    /// The `cdsp.ingest` record of the demonstrations it was fitted on.
    #[serde(rename = "cdsp.ingest")]
    pub ingest: IngestRecord,
    /// The model's provenance (the files it was fitted on).
    pub model_provenance: Provenance,
}

/// Loads `path` (read once); a model whose certificate does not verify is refused unless
/// `allow_uncertified`.
pub fn load(path: &Path, allow_uncertified: bool) -> Result<LoadedModel, LoadError> {
    let file = ModelFile::read(path).map_err(|e| match e {
        ModelError::Demos(source) => LoadError::Demos {
            path: path.into(),
            source,
        },
        other => LoadError::Model(other),
    })?;
    LoadedModel::verified(file, path, allow_uncertified)
}

impl LoadedModel {
    /// What its model file holds (`ModelFile::write` writes it): the model, its demonstrations and record, the
    /// fit's progress.
    pub fn to_file(&self) -> ModelFile {
        ModelFile {
            model: self.model.clone(),
            demos: DemoSet {
                demos: self.demos.demos.clone(),
                record: self.demos.record.clone(),
                file_sha256: None,
            },
            progress: self.progress.clone(),
        }
    }

    /// The model of `file` (read from `path`, or fitted in memory and named by `path` in messages), its
    /// certificate recomputed from the parameters: refused when it does not verify unless `allow_uncertified`.
    /// The sha256 is the file's (empty for a model not read from a file).
    pub fn verified(
        file: ModelFile,
        path: &Path,
        allow_uncertified: bool,
    ) -> Result<LoadedModel, LoadError> {
        let ModelFile {
            model,
            demos,
            progress,
        } = file;
        let certification = match model.verify() {
            Ok(report) => Certification::Certified {
                detail: Verified::from(&report),
            },
            Err(e) if allow_uncertified => Certification::Uncertified {
                reason: e.to_string(),
            },
            Err(e) => {
                return Err(LoadError::Uncertified {
                    path: path.into(),
                    reason: e.to_string(),
                })
            }
        };
        let lineage = ModelLineage {
            learn: LearnRecord::of(&model, certification.is_certified()),
            ingest: demos.record.clone(),
            model_provenance: model.provenance.clone(),
        };
        Ok(LoadedModel {
            sha256: demos.file_sha256.clone().unwrap_or_default(),
            model,
            demos,
            certification,
            lineage,
            progress,
        })
    }
}
