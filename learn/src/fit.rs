//! The fitting pipeline (docs/learning.md, "Fitting the network"): unconstrained Levenberg–Marquardt warm start, the nearest certified
//! K, then certified sequential convex steps with a trust region (and, with `--metric learn`, M-steps in
//! between). Every accepted iterate passes the independent verifier; a model leaves this module either
//! certified or explicitly unconstrained.

use crate::flow_fit::{fit_flow, Stage};
use crate::lm::{fit_unconstrained, linear_k};
use crate::metric::metric_step;
use crate::objective::{gauss_newton, value, Weights};
use crate::scp::{certified_step, Step};
use crate::sdp::SdpError;
use crate::selection::choose;
use crate::training::{Samples, TrainingSet};
use crate::warp_fit::{fit_warp, map_samples, WarpSettings};
use model::certificate::{
    self, Certificate, CertificateError, CertificateMethod, FlowBounds, WarpBounds,
};
use model::flow::ShearFlow;
use model::net::ContractingNet;
use model::settings::Selection;
pub use model::settings::{
    Family, FitSettings, MetricMode, Phase, ProgressRecord, SettingsError, StopReason,
};
use model::warp::Warp;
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
    #[error("{0}")]
    Solver(#[from] SdpError),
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

fn record(
    net: &ContractingNet,
    samples: &Samples,
    w: Weights,
    phase: Phase,
    iteration: usize,
) -> ProgressRecord {
    let v = value(net, samples, w);
    ProgressRecord {
        phase,
        iteration,
        objective: v.total,
        data_error: v.data_mse.sqrt(),
        constraint_margin: None,
        step_size: 0.0,
        trust_radius: None,
        accepted: true,
    }
}

fn check(
    net: &ContractingNet,
    metric: &[f64],
    rate: f64,
    p: Vec<Vec<f64>>,
) -> Result<(Certificate, f64), CertificateError> {
    let cert = Certificate {
        metric: metric.to_vec(),
        rate,
        method: CertificateMethod::Polynomial { p },
    };
    let report = certificate::verify(net, &cert)?;
    Ok((cert, report.margin))
}

/// Fits a model of the settings' family to the training set; `on_progress` sees every progress record as
/// it is made.
pub fn fit(
    training: &TrainingSet,
    s: &FitSettings,
    on_progress: &mut dyn FnMut(&ProgressRecord),
) -> Result<FitOutcome, FitError> {
    check_settings(s)?;
    match s.family {
        Family::Auto => {
            let (flow, selection) = choose(&training.paths, training.dim, training.scale);
            let resolved = FitSettings {
                family: Family::Flow,
                flow,
                ..s.clone()
            };
            let mut outcome = fit_flow_model(training, &resolved, on_progress)?;
            outcome.selection = Some(selection);
            Ok(outcome)
        }
        Family::Flow => fit_flow_model(training, s, on_progress),
        Family::Network => fit_network(&training.train, s, on_progress),
    }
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

fn identity_metric(n: usize) -> Vec<f64> {
    (0..n * n)
        .map(|k| if k / n == k % n { 1.0 } else { 0.0 })
        .collect()
}

fn fit_flow_model(
    training: &TrainingSet,
    s: &FitSettings,
    on_progress: &mut dyn FnMut(&ProgressRecord),
) -> Result<FitOutcome, FitError> {
    s.flow
        .validate()
        .map_err(|e| FitError::Settings(SettingsError::Flow(e)))?;
    let mut records = Vec::new();
    let fitted = fit_flow(&training.paths, training.dim, &s.flow, &mut |step| {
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
    });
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

/// Where the certified iterations are: the network, its verified certificate and its objective.
struct Iterate {
    net: ContractingNet,
    cert: Certificate,
    objective: f64,
}

/// The progress records of a fit, shown as they are made.
struct Progress<'a> {
    records: Vec<ProgressRecord>,
    on_progress: &'a mut dyn FnMut(&ProgressRecord),
}

impl Progress<'_> {
    fn emit(&mut self, r: ProgressRecord) {
        (self.on_progress)(&r);
        self.records.push(r);
    }
}

/// Step A of a warped fit: φ fitted with a linear field; returns it and the samples mapped through it.
fn fit_warp_first(
    samples: &Samples,
    s: &FitSettings,
    w: Weights,
    progress: &mut Progress,
) -> (Warp, Samples) {
    let settings = WarpSettings {
        layers: s.warp_layers,
        hidden: s.warp_hidden,
        lipschitz: s.warp_lipschitz,
        iterations: s.warp_iterations,
        seed: s.seed,
        weights: w,
    };
    let a = fit_warp(samples, settings);
    progress.emit(ProgressRecord {
        phase: Phase::Warp,
        iteration: a.iterations,
        objective: a.objective,
        data_error: a.data_mse.sqrt(),
        constraint_margin: None,
        step_size: 0.0,
        trust_radius: None,
        accepted: true,
    });
    let mapped = map_samples(&a.warp, samples);
    (a.warp, mapped)
}

/// The warp's bounds in the metric of g's certificate (identity when there is none).
fn warp_bounds_in(warp: &Option<Warp>, metric: &[f64]) -> Result<Option<WarpBounds>, FitError> {
    warp.as_ref()
        .map(|wp| certificate::warp_bounds(wp, metric))
        .transpose()
        .map_err(|source| FitError::NotCertified {
            phase: "warp".into(),
            source,
        })
}

/// The first certified network. Two feasible starts: the nearest certified K for the warm start, and for
/// the warm start's hidden units with W = 0 (the linear field, from which the steps grow the network back
/// inside the certificate). The warm start's units can be far from certifiable, so the second is often
/// better.
fn feasible_start(
    warm: &ContractingNet,
    samples: &Samples,
    w: Weights,
    metric: &[f64],
    s: &FitSettings,
) -> Result<(Iterate, f64), FitError> {
    let linear = warm
        .with_linear_part_only(linear_k(samples))
        .map_err(|e| SdpError::Setup {
            problem: "feasibility".into(),
            detail: e.to_string(),
        })?;
    let mut feasible: Option<(Step, f64)> = None;
    for start in [warm.clone(), linear] {
        let gn = gauss_newton(&start, samples, w);
        let step = certified_step(
            &start,
            &gn,
            metric,
            s.rate,
            s.solver_margin,
            None,
            "feasibility",
        )?;
        let v = value(&step.net, samples, w).total;
        if feasible.as_ref().is_none_or(|(_, best)| v < *best) {
            feasible = Some((step, v));
        }
    }
    let (step, objective) = feasible.expect("two candidates");
    let (cert, margin) =
        check(&step.net, metric, s.rate, step.p).map_err(|source| FitError::NotCertified {
            phase: "feasibility".into(),
            source,
        })?;
    let net = step.net;
    Ok((
        Iterate {
            net,
            cert,
            objective,
        },
        margin,
    ))
}

/// Certified trust-region steps from `it` in `metric` until convergence, no progress, a solver failure or
/// `s.iterations` steps in all (`steps` counts over every round).
fn certified_round(
    it: &mut Iterate,
    samples: &Samples,
    w: Weights,
    metric: &[f64],
    s: &FitSettings,
    steps: &mut usize,
    progress: &mut Progress,
) -> StopReason {
    let mut rho = s.initial_trust;
    while *steps < s.iterations {
        *steps += 1;
        let gn = gauss_newton(&it.net, samples, w);
        tracing::debug!(gradient = gn.g.norm(), "certified step {steps}");
        let step = match certified_step(
            &it.net,
            &gn,
            metric,
            s.rate,
            s.solver_margin,
            Some(rho),
            "step",
        ) {
            Ok(step) => step,
            Err(e) => {
                return StopReason::SolverFailure {
                    detail: e.to_string(),
                }
            }
        };
        let candidate = value(&step.net, samples, w).total;
        let actual = it.objective - candidate;
        let ratio = if step.predicted_decrease > 0.0 {
            actual / step.predicted_decrease
        } else {
            0.0
        };
        let verified = check(&step.net, metric, s.rate, step.p.clone());
        let accepted = actual > 0.0 && ratio > 0.1 && verified.is_ok();
        let mut r = record(&step.net, samples, w, Phase::Step, *steps);
        r.step_size = step.step_size;
        r.trust_radius = Some(rho);
        r.accepted = accepted;
        r.constraint_margin = verified.as_ref().ok().map(|v| v.1);
        progress.emit(r);
        if accepted {
            let relative = actual / it.objective.max(1e-300);
            it.net = step.net;
            it.cert = verified.expect("accepted steps are verified").0;
            it.objective = candidate;
            if ratio > 0.75 && step.step_size > 0.9 * rho {
                rho = (rho * 2.0).min(10.0);
            }
            if relative < 1e-5 {
                return StopReason::Converged;
            }
        } else {
            if step.predicted_decrease.abs() <= 1e-9 * it.objective {
                return StopReason::Converged;
            }
            rho *= 0.25;
            if rho < 1e-6 {
                return StopReason::NoProgress;
            }
        }
    }
    StopReason::MaxIterations
}

/// Fits the network family to the (subsampled) training samples: the warp first (with one), the
/// unconstrained warm start, a feasible certified start, then rounds of certified steps, each round but
/// the first after a new metric (`--metric learn`).
pub fn fit_network(
    samples: &Samples,
    s: &FitSettings,
    on_progress: &mut dyn FnMut(&ProgressRecord),
) -> Result<FitOutcome, FitError> {
    check_settings(s)?;
    let n = samples.n;
    let w = Weights {
        alpha: s.alpha,
        beta: s.beta,
    };
    let mut progress = Progress {
        records: Vec::new(),
        on_progress,
    };
    let (warp, mapped) = match s.warp_layers {
        0 => (None, None),
        _ => {
            let (warp, mapped) = fit_warp_first(samples, s, w, &mut progress);
            (Some(warp), Some(mapped))
        }
    };
    let samples = mapped.as_ref().unwrap_or(samples);
    let lm = fit_unconstrained(n, s.hidden, samples, w, s.restarts, s.lm_iterations, s.seed);
    progress.emit(record(&lm.net, samples, w, Phase::Lm, lm.iterations));
    // The outcome of either path: unconstrained (no certificate) or certified.
    let outcome = |net: ContractingNet,
                   certificate: Option<Certificate>,
                   stop: StopReason,
                   progress: Progress,
                   objective: f64,
                   steps: usize|
     -> Result<FitOutcome, FitError> {
        let metric =
            (certificate.as_ref()).map_or_else(|| identity_metric(n), |c| c.metric.clone());
        Ok(FitOutcome {
            net,
            warp_bounds: warp_bounds_in(&warp, &metric)?,
            warp: warp.clone(),
            flow: None,
            flow_bounds: None,
            certificate,
            stop,
            progress: progress.records,
            unconstrained_objective: lm.objective,
            objective,
            certified_steps: steps,
            settings: s.clone(),
            selection: None,
        })
    };
    if s.unconstrained {
        return outcome(
            lm.net.clone(),
            None,
            StopReason::Unconstrained,
            progress,
            lm.objective,
            0,
        );
    }

    let mut metric = identity_metric(n);
    if s.metric == MetricMode::Learn {
        metric = metric_step(None, &lm.net, s.rate, s.solver_margin)?.metric;
    }
    let (mut it, margin) = feasible_start(&lm.net, samples, w, &metric, s)?;
    let mut r = record(&it.net, samples, w, Phase::Feasible, 0);
    r.constraint_margin = Some(margin);
    progress.emit(r);

    let mut steps = 0;
    let mut rounds_left = if s.metric == MetricMode::Learn {
        s.metric_rounds
    } else {
        0
    };
    let stop = loop {
        let round_start = it.objective;
        let stop = certified_round(&mut it, samples, w, &metric, s, &mut steps, &mut progress);
        if rounds_left == 0
            || steps >= s.iterations
            || matches!(stop, StopReason::SolverFailure { .. })
        {
            break stop;
        }
        rounds_left -= 1;
        if rounds_left + 1 < s.metric_rounds && round_start - it.objective < 1e-4 * round_start {
            break stop;
        }
        let m = metric_step(Some(&it.net), &lm.net, s.rate, s.solver_margin)?;
        let (cert, margin) =
            check(&it.net, &m.metric, s.rate, m.p).map_err(|source| FitError::NotCertified {
                phase: "metric".into(),
                source,
            })?;
        (metric, it.cert) = (m.metric, cert);
        let mut r = record(&it.net, samples, w, Phase::Metric, steps);
        r.constraint_margin = Some(margin);
        progress.emit(r);
    };
    let objective = it.objective;
    outcome(it.net, Some(it.cert), stop, progress, objective, steps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::training::{prepare, tests::curved_reaches, DataOptions};

    #[test]
    fn certified_fits_are_verified_and_a_learned_metric_fits_better() {
        let demos = curved_reaches(4, 300);
        let set = prepare(&demos, &DataOptions::default()).unwrap();
        let network = FitSettings {
            family: Family::Network,
            ..FitSettings::default()
        };
        let identity = fit_network(&set.train, &network, &mut |_| {}).unwrap();
        let learned = fit_network(
            &set.train,
            &FitSettings {
                metric: MetricMode::Learn,
                ..network
            },
            &mut |_| {},
        )
        .unwrap();
        eprintln!(
            "identity {} ({}), learned {} ({}), unconstrained {}",
            identity.objective,
            identity.stop,
            learned.objective,
            learned.stop,
            identity.unconstrained_objective
        );
        let pts = certificate::witness_points(3, 100, 1);
        for out in [&identity, &learned] {
            let cert = out.certificate.as_ref().unwrap();
            let report = certificate::verify(&out.net, cert).unwrap();
            assert!(report.margin < 0.0);
            assert!(out.objective >= out.unconstrained_objective);
            // The sampled witness can never be worse than the certified worst case.
            assert!(
                certificate::sampled_witness(&out.net, &cert.metric, cert.rate, &pts)
                    <= report.margin + 1e-9
            );
            assert!(out
                .progress
                .iter()
                .filter(|r| r.accepted && r.phase != Phase::Lm)
                .all(|r| r.constraint_margin.unwrap() < 0.0));
        }
        assert!(
            learned.objective < identity.objective,
            "{} vs {}",
            learned.objective,
            identity.objective
        );
    }
}
