//! The unconstrained warm start: Levenberg–Marquardt on the objective from seeded random initialisations.
//!
//! Initialisation: `K` = the least-squares linear field `v ≈ −K z` (the network then only has to model
//! what a linear field cannot), input weights `U` and biases `b` uniform in `[−2, 2]` and `[−1, 1]` so that
//! the sigmoids are neither flat nor saturated on the unit ball the data lives in, output weights `W`
//! uniform in `[−0.1, 0.1]`.

use crate::objective::{gauss_newton, value, GaussNewton, Weights};
use crate::training::Samples;
use model::net::ContractingNet;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Result of one run.
#[derive(Debug, Clone)]
pub struct LmResult {
    pub net: ContractingNet,
    pub objective: f64,
    pub iterations: usize,
}

/// The least-squares linear field: `K = −(Σ v zᵀ)(Σ z zᵀ + εI)⁻¹`.
pub(crate) fn linear_k(samples: &Samples) -> Vec<f64> {
    let n = samples.n;
    let mut zz = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut vz = nalgebra::DMatrix::<f64>::zeros(n, n);
    for j in 0..samples.len() {
        let (z, v) = (samples.z(j), samples.v(j));
        for r in 0..n {
            for c in 0..n {
                zz[(r, c)] += z[r] * z[c];
                vz[(r, c)] += v[r] * z[c];
            }
        }
    }
    let ridge = 1e-9 * (zz.trace() + 1e-300);
    for d in 0..n {
        zz[(d, d)] += ridge;
    }
    match zz.try_inverse() {
        Some(inv) => (-(vz * inv)).transpose().as_slice().to_vec(),
        None => vec![0.0; n * n],
    }
}

fn initial(n: usize, h: usize, k: &[f64], rng: &mut ChaCha8Rng) -> ContractingNet {
    let k = k.to_vec();
    let w = (0..h * n).map(|_| rng.random_range(-0.1..0.1)).collect();
    let u = (0..h * n).map(|_| rng.random_range(-2.0..2.0)).collect();
    let b = (0..h).map(|_| rng.random_range(-1.0..1.0)).collect();
    ContractingNet::new(n, h, k, w, u, b).expect("shapes match by construction")
}

/// A nonlinear least-squares problem over a parameter vector, as Levenberg–Marquardt sees it.
pub trait LeastSquares {
    /// The objective at θ, or `None` if θ does not describe a valid model.
    fn objective(&self, theta: &[f64]) -> Option<f64>;
    /// The Gauss–Newton model at θ (see [`GaussNewton`]).
    fn gauss_newton(&self, theta: &[f64]) -> GaussNewton;
}

/// Where [`minimise`] stopped.
#[derive(Debug, Clone)]
pub struct Minimum {
    pub theta: Vec<f64>,
    pub objective: f64,
    pub iterations: usize,
}

/// When [`minimise`] stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stopping {
    pub max_iter: usize,
    /// Stop once an accepted step lowers the objective by less than this fraction.
    pub tolerance: f64,
}

impl Stopping {
    /// At most `max_iter` iterations, until a step gains less than 1e-6 relative (the sixth digit).
    pub fn iterations(max_iter: usize) -> Stopping {
        Stopping {
            max_iter,
            tolerance: 1e-6,
        }
    }
}

/// Minimises `problem` from `theta` by Levenberg–Marquardt with Marquardt's diagonal scaling;
/// `on_step(iteration, objective)` sees every accepted step.
pub fn minimise(
    problem: &dyn LeastSquares,
    theta: Vec<f64>,
    stopping: Stopping,
    on_step: &mut dyn FnMut(usize, f64),
) -> Minimum {
    let mut theta = theta;
    let mut current = problem.objective(&theta).unwrap_or(f64::INFINITY);
    let mut mu = 1e-3;
    let mut iterations = 0;
    while iterations < stopping.max_iter {
        iterations += 1;
        let gn = problem.gauss_newton(&theta);
        let mut improved = false;
        // Raise the damping until a step lowers the objective (or give up: a stationary point).
        while mu < 1e10 {
            // Marquardt scaling, floored so that parameters the data barely sees (a saturated unit, a
            // unit with tiny output weights) are still damped.
            let mean_diag =
                (0..gn.h.nrows()).map(|i| gn.h[(i, i)]).sum::<f64>() / gn.h.nrows().max(1) as f64;
            let floor = 1e-6 * mean_diag + 1e-300;
            let mut a = gn.h.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += mu * gn.h[(i, i)].max(floor);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&gn.g)) else {
                mu *= 4.0;
                continue;
            };
            let candidate: Vec<f64> = theta.iter().zip(step.iter()).map(|(t, s)| t + s).collect();
            let Some(v) = problem.objective(&candidate) else {
                mu *= 4.0;
                continue;
            };
            if v < current {
                let relative = (current - v) / current.max(1e-300);
                theta = candidate;
                current = v;
                mu = (mu / 3.0).max(1e-12);
                on_step(iterations, v);
                improved = relative > stopping.tolerance;
                break;
            }
            mu *= 4.0;
        }
        if !improved {
            break;
        }
    }
    Minimum {
        theta,
        objective: current,
        iterations,
    }
}

/// The network objective as a [`LeastSquares`] problem.
struct NetProblem<'a> {
    n: usize,
    h: usize,
    samples: &'a Samples,
    w: Weights,
}

impl NetProblem<'_> {
    fn net(&self, theta: &[f64]) -> Option<ContractingNet> {
        ContractingNet::from_params(self.n, self.h, theta).ok()
    }
}

impl LeastSquares for NetProblem<'_> {
    fn objective(&self, theta: &[f64]) -> Option<f64> {
        self.net(theta)
            .map(|net| value(&net, self.samples, self.w).total)
    }
    fn gauss_newton(&self, theta: &[f64]) -> GaussNewton {
        let net = self.net(theta).expect("iterates are valid networks");
        gauss_newton(&net, self.samples, self.w)
    }
}

/// Minimises the objective from `start` by Levenberg–Marquardt (Marquardt's diagonal scaling).
pub fn levenberg_marquardt(
    start: ContractingNet,
    samples: &Samples,
    w: Weights,
    max_iter: usize,
) -> LmResult {
    let (n, h) = (start.dim(), start.hidden());
    let problem = NetProblem { n, h, samples, w };
    let m = minimise(
        &problem,
        start.params(),
        Stopping::iterations(max_iter),
        &mut |_, _| {},
    );
    LmResult {
        net: ContractingNet::from_params(n, h, &m.theta).expect("accepted iterates are valid"),
        objective: m.objective,
        iterations: m.iterations,
    }
}

/// Runs `restarts` seeded initialisations and keeps the best (ties: the earliest), deterministically.
pub fn fit_unconstrained(
    n: usize,
    h: usize,
    samples: &Samples,
    w: Weights,
    restarts: usize,
    max_iter: usize,
    seed: u64,
) -> LmResult {
    let mut best: Option<LmResult> = None;
    let k = linear_k(samples);
    for r in 0..restarts.max(1) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(r as u64));
        let result = levenberg_marquardt(initial(n, h, &k, &mut rng), samples, w, max_iter);
        if best.as_ref().is_none_or(|b| result.objective < b.objective) {
            best = Some(result);
        }
    }
    best.expect("at least one restart")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::training::{prepare, tests::curved_reaches, DataOptions};

    #[test]
    fn restarts_are_deterministic_and_beat_the_linear_fit() {
        let set = prepare(&curved_reaches(4, 300), &DataOptions::default()).unwrap();
        let w = Weights {
            alpha: 1.0,
            beta: 1e-4,
        };
        let a = fit_unconstrained(3, 6, &set.train, w, 2, 200, 5);
        let b = fit_unconstrained(3, 6, &set.train, w, 2, 200, 5);
        assert_eq!(a.net, b.net);
        let linear = fit_unconstrained(3, 0, &set.train, w, 1, 200, 5);
        assert!(
            value(&a.net, &set.train, w).data_mse
                < 0.5 * value(&linear.net, &set.train, w).data_mse
        );
    }
}
