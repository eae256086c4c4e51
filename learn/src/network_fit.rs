//! The paper's network, fitted (docs/learning.md, "Fitting the network"): the unconstrained Levenberg–Marquardt
//! warm start, the nearest certified K, then certified sequential convex steps with a trust region (and, with
//! `--metric learn`, M-steps in between). Every accepted iterate passes the independent verifier; a model
//! leaves this module either certified or explicitly unconstrained. Only with the `sdp` feature: every step is
//! a semidefinite program.

use crate::cancel::Cancel;
use crate::fit::{check_settings, identity_metric, FitError, FitOutcome};
use crate::metric::metric_step;
use crate::objective::{gauss_newton, value, Weights};
use crate::scp::{certified_step, Step};
use crate::sdp::SdpError;
use crate::training::Samples;
use crate::warm_start::{fit_unconstrained, linear_k, WarmStart};
use crate::warp_fit::{fit_warp, map_samples, WarpSettings};
use model::certificate::{self, Certificate, CertificateError, CertificateMethod, WarpBounds};
use model::net::ContractingNet;
use model::settings::{FitSettings, MetricMode, Phase, ProgressRecord, StopReason};
use model::warp::Warp;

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

/// Where the certified iterations are: the network, its verified certificate and its objective.
struct Iterate {
    net: ContractingNet,
    cert: Certificate,
    objective: f64,
}

/// The progress records of a fit, shown as they are made, and the flag that stops it.
struct Progress<'a> {
    records: Vec<ProgressRecord>,
    on_progress: &'a mut dyn FnMut(&ProgressRecord),
    cancel: &'a Cancel,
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
    let a = fit_warp(samples, settings, progress.cancel);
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
        if progress.cancel.is_cancelled() {
            return StopReason::NoProgress;
        }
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
    cancel: &Cancel,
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
        cancel,
    };
    let (warp, mapped) = match s.warp_layers {
        0 => (None, None),
        _ => {
            let (warp, mapped) = fit_warp_first(samples, s, w, &mut progress);
            (Some(warp), Some(mapped))
        }
    };
    let samples = mapped.as_ref().unwrap_or(samples);
    let warm_start = WarmStart {
        hidden: s.hidden,
        weights: w,
        restarts: s.restarts,
        max_iter: s.lm_iterations,
        seed: s.seed,
    };
    let lm = fit_unconstrained(samples, warm_start, cancel);
    if cancel.is_cancelled() {
        return Err(FitError::Cancelled);
    }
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
        if cancel.is_cancelled() {
            return Err(FitError::Cancelled);
        }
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
    use model::settings::Family;

    #[test]
    fn certified_fits_are_verified_and_a_learned_metric_fits_better() {
        let demos = curved_reaches(4, 300);
        let set = prepare(&demos, &DataOptions::default()).unwrap();
        let network = FitSettings {
            family: Family::Network,
            ..FitSettings::default()
        };
        let identity = fit_network(&set.train, &network, Cancel::never(), &mut |_| {}).unwrap();
        let learned = fit_network(
            &set.train,
            &FitSettings {
                metric: MetricMode::Learn,
                ..network
            },
            Cancel::never(),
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
