//! A fit of either family: settings checked, `--model auto`'s choice, the flow's fit and its certificate, and the
//! paper's network (`network_fit`, with the `sdp` feature). A model leaves here certified (its certificate
//! passes `cdsp-model`'s independent verifier) or explicitly unconstrained.

use crate::cancel::Cancel;
use crate::flow_fit::{fit_flow, Stage};
#[cfg(feature = "sdp")]
use crate::sdp::SdpError;
use crate::selection::choose;
use crate::training::TrainingSet;
use model::certificate::{
    self, Certificate, CertificateError, CertificateMethod, FlowBounds, WarpBounds,
};
use model::net::ContractingNet;
use model::settings::Selection;
pub use model::settings::{
    Family, FitSettings, MetricMode, Phase, ProgressRecord, SettingsError, StopReason,
};
use model::{flow::ShearFlow, warp::Warp};
use thiserror::Error;

/// Upper limit of the network's hidden units: every certified step is an SDP over the network's
/// parameters, and the warm start's Gauss–Newton matrix grows with the square of their count.
pub const MAX_HIDDEN: usize = 64;

/// Upper limit of the warp's total hidden units (layers × units): the warp fit's Gauss–Newton matrix grows
/// with the square of the parameter count.
pub const MAX_WARP_UNITS: usize = 256;

/// A fit larger than fitting can afford.
#[derive(Debug, Error, PartialEq)]
pub enum SizeError {
    /// More than [`MAX_HIDDEN`] hidden units in the network.
    #[error(
        "the network must have at most {MAX_HIDDEN} hidden units for a practical fit; got {0}"
    )]
    Hidden(usize),
    /// More than [`MAX_WARP_UNITS`] hidden units in the warp's layers together.
    #[error("a warp must have at most {MAX_WARP_UNITS} hidden units in all for a practical fit; got {layers} layers of {hidden}")]
    Warp {
        /// Warp layers asked for.
        layers: usize,
        /// Hidden units per warp layer asked for.
        hidden: usize,
    },
}

/// Checks settings before any work: what they mean ([`FitSettings::validate`]) and whether a fit of that
/// size is affordable ([`SizeError`]). [`fit`] checks them too.
pub fn check_settings(s: &FitSettings) -> Result<(), FitError> {
    s.validate()?;
    if s.hidden > MAX_HIDDEN {
        return Err(SizeError::Hidden(s.hidden).into());
    }
    if s.warp_layers.saturating_mul(s.warp_hidden) > MAX_WARP_UNITS {
        return Err(SizeError::Warp {
            layers: s.warp_layers,
            hidden: s.warp_hidden,
        }
        .into());
    }
    Ok(())
}

/// What a build without the SDP solver says when the paper's network is asked for.
pub const NO_SOLVER: &str = "the paper's network (--model paper or warp) needs the SDP solver Clarabel with \
OpenBLAS, which this build of cdsp leaves out (the Python wheel links no system library); fit it with the \
cdsp-learn tool, or choose model=\"auto\" or \"flow\"";

/// Why a fit produced no model.
#[derive(Debug, Error)]
pub enum FitError {
    /// The settings are out of range ([`FitSettings::validate`]).
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The settings ask for a larger fit than fitting affords.
    #[error(transparent)]
    Size(#[from] SizeError),
    /// A semidefinite subproblem the fit cannot go on without (a metric step or the feasible start) was
    /// infeasible, failed or rejected in Clarabel, or gave an unusable solution. (A failed certified step only
    /// ends the iterations: [`StopReason::SolverFailure`].)
    #[cfg(feature = "sdp")]
    #[error("{0}")]
    Solver(#[from] SdpError),
    /// The paper's network was asked of a build without the SDP solver its certified steps need.
    #[error("{NO_SOLVER}")]
    NoSolver,
    /// The fit was cancelled ([`Cancel`]) before it finished.
    #[error("the fit was interrupted")]
    Cancelled,
    /// A solution the fit would return does not pass `cdsp-model`'s independent verifier.
    #[error("the {phase} solution does not pass the independent certificate check: {source}")]
    NotCertified {
        /// The stage whose solution failed: `flow`, `warp`, `feasibility` or `metric`.
        phase: String,
        /// What the verifier found.
        source: CertificateError,
    },
}

/// A finished fit.
#[derive(Debug, Clone)]
pub struct FitOutcome {
    /// The contracting network g (the flow family's linear latent field `−K y`).
    pub net: ContractingNet,
    /// The warp φ (with `warp_layers > 0`) and its bounds in the certificate's metric.
    pub warp: Option<Warp>,
    /// The warp's certified bounds (with a warp).
    pub warp_bounds: Option<WarpBounds>,
    /// The flow φ (flow family) and its bounds in the certificate's metric.
    pub flow: Option<ShearFlow>,
    /// The flow's certified bounds (flow family).
    pub flow_bounds: Option<FlowBounds>,
    /// The verified certificate of `net`; `None` for an `--unconstrained` fit.
    pub certificate: Option<Certificate>,
    /// Why the iterations stopped.
    pub stop: StopReason,
    /// Every progress record of the fit, in order (the ones `on_progress` saw).
    pub progress: Vec<ProgressRecord>,
    /// Objective of the unconstrained warm start (a lower bound of what the certified fit can reach).
    pub unconstrained_objective: f64,
    /// Objective of the model returned.
    pub objective: f64,
    /// Certified steps taken (for the flow family: the flow fit's iterations).
    pub certified_steps: usize,
    /// The settings the model was fitted with (`Auto` resolved to the chosen flow).
    pub settings: FitSettings,
    /// How `Auto` chose.
    pub selection: Option<Selection>,
}

/// Fits a model of the settings' family to the training set; `on_progress` sees every progress record as
/// it is made. Once `cancel` is set, the fit stops within an iteration with [`FitError::Cancelled`].
pub fn fit(
    training: &TrainingSet,
    s: &FitSettings,
    cancel: &Cancel,
    on_progress: &mut dyn FnMut(&ProgressRecord),
) -> Result<FitOutcome, FitError> {
    check_settings(s)?;
    let outcome = match s.family {
        Family::Auto => {
            let (flow, selection) = choose(&training.paths, training.dim, training.scale, cancel);
            if cancel.is_cancelled() {
                return Err(FitError::Cancelled);
            }
            let resolved = FitSettings {
                family: Family::Flow,
                flow,
                ..s.clone()
            };
            fit_flow_model(training, &resolved, cancel, on_progress).map(|mut outcome| {
                outcome.selection = Some(selection);
                outcome
            })
        }
        Family::Flow => fit_flow_model(training, s, cancel, on_progress),
        #[cfg(feature = "sdp")]
        Family::Network => crate::network_fit::fit_network(&training.train, s, cancel, on_progress),
        #[cfg(not(feature = "sdp"))]
        Family::Network => Err(FitError::NoSolver),
    }?;
    if cancel.is_cancelled() {
        return Err(FitError::Cancelled);
    }
    Ok(outcome)
}

/// The latent certificate of a flow model: `g(y) = −K y` contracts in M = I at 0.999 λ_min(sym K), checked
/// exactly (one vertex: the Jacobian is constant).
fn latent_certificate(latent: &ContractingNet) -> Result<Certificate, FitError> {
    let n = latent.dim();
    let k = nalgebra::DMatrix::from_row_slice(n, n, latent.k());
    let sym_k = (&k + k.transpose()) * 0.5;
    let rate = 0.999 * certificate::min_eigenvalue(&sym_k);
    let cert = Certificate {
        metric: identity_metric(n),
        rate,
        method: CertificateMethod::Vertex,
    };
    certificate::verify(latent, &cert).map_err(|source| FitError::NotCertified {
        phase: "flow".into(),
        source,
    })?;
    Ok(cert)
}

pub(crate) fn identity_metric(n: usize) -> Vec<f64> {
    (0..n * n)
        .map(|k| if k / n == k % n { 1.0 } else { 0.0 })
        .collect()
}

fn fit_flow_model(
    training: &TrainingSet,
    s: &FitSettings,
    cancel: &Cancel,
    on_progress: &mut dyn FnMut(&ProgressRecord),
) -> Result<FitOutcome, FitError> {
    s.flow
        .validate()
        .map_err(|e| FitError::Settings(SettingsError::Flow(e)))?;
    let mut records = Vec::new();
    let fitted = fit_flow(
        &training.paths,
        training.dim,
        &s.flow,
        cancel,
        &mut |step| {
            let record = ProgressRecord {
                phase: match step.stage {
                    Stage::Shooting => Phase::FlowShooting { start: step.start },
                    Stage::Rollout { segments } => Phase::FlowLevel {
                        segments,
                        start: step.start,
                    },
                },
                iteration: step.iteration,
                objective: step.objective,
                data_error: step.rms,
                constraint_margin: None,
                step_size: 0.0,
                trust_radius: None,
                accepted: true,
            };
            on_progress(&record);
            records.push(record);
        },
    );
    let certificate = latent_certificate(&fitted.latent)?;
    let bounds = certificate::flow_bounds(&fitted.flow, &certificate.metric).map_err(|source| {
        FitError::NotCertified {
            phase: "flow".into(),
            source,
        }
    })?;
    let record = ProgressRecord {
        phase: Phase::Flow,
        iteration: fitted.iterations,
        objective: fitted.objective,
        data_error: fitted.trajectory_mse.sqrt(),
        constraint_margin: Some(-certificate.rate),
        step_size: 0.0,
        trust_radius: None,
        accepted: true,
    };
    on_progress(&record);
    records.push(record);
    Ok(FitOutcome {
        net: fitted.latent,
        warp: None,
        warp_bounds: None,
        flow: Some(fitted.flow),
        flow_bounds: Some(bounds),
        certificate: Some(certificate),
        stop: StopReason::Converged,
        progress: records,
        unconstrained_objective: fitted.objective,
        objective: fitted.objective,
        certified_steps: fitted.iterations,
        settings: s.clone(),
        selection: None,
    })
}
