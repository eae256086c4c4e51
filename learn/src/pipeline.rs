//! From demonstrations to a [`Model`]: data preparation, the fit, the stats and the provenance.
//! The CLI, the tests and the benchmarks all go through [`learn_model`].

use crate::cancel::Cancel;
use crate::fit::{fit, FitError, FitOutcome, FitSettings, ProgressRecord};
use crate::metrics;
use crate::training::{prepare, DataError, DataOptions, TrainingSet};
use formats::DemoSet;
use model::file::{FitStats, Model, ModelError, ModelFile, Provenance, FORMAT_VERSION};
use std::path::Path;
use thiserror::Error;

/// Why [`learn_model`] produced no model.
#[derive(Debug, Error)]
pub enum LearnError {
    /// The demonstrations cannot be made into a training set.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The fit failed: invalid settings, a solver failure or a solution that does not certify.
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// A learned model with what is needed to write its file.
pub struct Learned {
    /// The fitted model, with its certificate, statistics and provenance.
    pub model: Model,
    /// The samples it was fitted on (its demonstrations are the ones the model file stores).
    pub training: TrainingSet,
    /// Every progress record of the fit, in order.
    pub progress: Vec<ProgressRecord>,
}

/// Fits a model to the demonstrations of `set`; `on_progress` sees every progress record, and setting
/// `cancel` stops the fit ([`FitError::Cancelled`]).
pub fn learn_model(
    set: &DemoSet,
    data: &DataOptions,
    settings: &FitSettings,
    cancel: &Cancel,
    on_progress: &mut dyn FnMut(&ProgressRecord),
) -> Result<Learned, LearnError> {
    let training = prepare(&set.demos, data)?;
    let outcome: FitOutcome = fit(&training, settings, cancel, on_progress)?;
    let n = training.dim;
    let metric = match &outcome.certificate {
        Some(c) => c.metric.clone(),
        None => (0..n * n)
            .map(|k| if k / n == k % n { 1.0 } else { 0.0 })
            .collect(),
    };
    let mut model = Model {
        format_version: FORMAT_VERSION,
        dim: n,
        goal: training.goal.clone(),
        scale: training.scale,
        net: outcome.net,
        warp: outcome.warp,
        warp_bounds: outcome.warp_bounds,
        flow: outcome.flow,
        flow_bounds: outcome.flow_bounds,
        metric,
        rate: outcome
            .certificate
            .as_ref()
            .map_or(settings.rate, |c| c.rate),
        certificate: outcome.certificate,
        settings: outcome.settings,
        data: data.clone(),
        fit: FitStats {
            stop: outcome.stop,
            objective: outcome.objective,
            unconstrained_objective: outcome.unconstrained_objective,
            certified_steps: outcome.certified_steps,
            train_samples: training.train.len(),
            total_samples: training.all.len(),
            vrmse: 0.0,
            goal_spread: training.goal_spread,
            lm_restarts: settings.restarts,
            selection: outcome.selection,
        },
        provenance: Provenance {
            tool_version: contract::TOOL_VERSION.into(),
            demos_sha256: set.file_sha256.clone(),
            demos_used: training.used.clone(),
            sources: set.record.sources.clone(),
            // The caller names the files (`inputs::combine`); a set has no path of its own.
            inputs: Vec::new(),
        },
        sample_period_s: training.sample_period_s,
    };
    model.fit.vrmse = metrics::vrmse(&model, &training.demos);
    Ok(Learned {
        model,
        training,
        progress: outcome.progress,
    })
}

impl Learned {
    /// What its model file holds: the model, the demonstrations used with `record` (the `cdsp.ingest` record of
    /// the set fitted), and the progress records.
    pub fn file(&self, record: &formats::IngestRecord) -> ModelFile {
        ModelFile {
            model: self.model.clone(),
            demos: DemoSet {
                demos: self.training.demos.clone(),
                record: record.clone(),
                file_sha256: None,
            },
            progress: self.progress.clone(),
        }
    }
}

/// Writes the model file of a [`Learned`] model (the demonstrations used and their ingest record with it).
pub fn write_learned(
    path: &Path,
    learned: &Learned,
    set: &DemoSet,
    inputs: &[&Path],
) -> Result<(), ModelError> {
    learned.file(&set.record).write(path, inputs)
}
