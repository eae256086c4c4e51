//! The learned model as a [`GoalField`], and loading it with everything replay records about it:
//! its sha256, whether its certificate verifies, the demonstrations it carries and their lineage.

use crate::field::GoalField;
use crate::generate::Certification;
use contract::{topics, McapFile};
use ingest::DemoSet;
use learn::Model;
use std::path::{Path, PathBuf};
use thiserror::Error;

impl GoalField for Model {
    fn dim(&self) -> usize {
        Model::dim(self)
    }
    fn training_goal(&self) -> &[f64] {
        self.goal()
    }
    #[inline]
    fn eval_towards(&self, x: &[f64], goal: &[f64], out: &mut [f64]) {
        self.velocity(x, goal, out)
    }
}

#[derive(Debug, Error)]
pub enum LoadError {
    /// Names the file itself.
    #[error(transparent)]
    Model(#[from] learn::ModelError),
    #[error("cannot read the demonstrations stored in model {path}: {source}")]
    Demos {
        path: PathBuf,
        source: ingest::DemosFileError,
    },
    #[error("cannot read model {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "model {path} is not certified as contracting: {reason}. Its rollouts may not converge; \
         pass --allow-uncertified to replay it anyway (the output is then marked uncertified)"
    )]
    Uncertified { path: PathBuf, reason: String },
}

/// A model with what replay records about it.
pub struct LoadedModel {
    pub model: Model,
    pub demos: DemoSet,
    pub sha256: String,
    pub certification: Certification,
    /// `cdsp.learn` and `cdsp.ingest` records and the demos' sha256.
    pub lineage: serde_json::Value,
}

/// Loads `path`; a model whose certificate does not verify is refused unless `allow_uncertified`.
pub fn load(path: &Path, allow_uncertified: bool) -> Result<LoadedModel, LoadError> {
    let model = Model::load(path)?;
    let certification = match model.verify() {
        Ok(report) => Certification::Certified {
            detail: serde_json::json!({
                "method": report.method,
                "rate": report.rate,
                "margin": report.margin,
                "metric": report.metric,
            }),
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
    let demos = ingest::read_demonstrations(path).map_err(|source| LoadError::Demos {
        path: path.into(),
        source,
    })?;
    let sha256 = demos.file_sha256.clone().map(Ok).unwrap_or_else(|| {
        contract::sha256_file(path).map_err(|source| LoadError::Io {
            path: path.into(),
            source,
        })
    })?;
    // The learn record is optional for lineage: a model without it still replays.
    let learn_record = McapFile::open(path)
        .ok()
        .and_then(|f| f.metadata(topics::METADATA_LEARN, "cdsp-learn").ok())
        .map(|m| {
            m.into_iter()
                .map(|(k, v)| {
                    (
                        k,
                        // Models before format 3 wrote tool_version and demos_sha256 as raw text.
                        serde_json::from_str(&v).unwrap_or(serde_json::Value::String(v)),
                    )
                })
                .collect::<serde_json::Map<_, _>>()
        });
    let lineage = serde_json::json!({
        "cdsp.learn": learn_record,
        "cdsp.ingest": serde_json::to_value(&demos.record).unwrap_or_default(),
        "model_provenance": serde_json::to_value(&model.provenance).unwrap_or_default(),
    });
    Ok(LoadedModel {
        model,
        demos,
        sha256,
        certification,
        lineage,
    })
}
