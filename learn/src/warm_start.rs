//! The network's unconstrained warm start: Levenberg–Marquardt on the objective from seeded random
//! initialisations.
//!
//! Initialisation: `K` = the least-squares linear field `v ≈ −K z` (the network then only has to model
//! what a linear field cannot), input weights `U` and biases `b` uniform in `[−2, 2]` and `[−1, 1]` so that
//! the sigmoids are neither flat nor saturated on the unit ball the data lives in, output weights `W`
//! uniform in `[−0.1, 0.1]`.

use crate::cancel::Cancel;
use crate::lm::{minimise, GaussNewton, LeastSquares, Stopping};
use crate::objective::{gauss_newton, value, Weights};
use crate::training::Samples;
use model::net::ContractingNet;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// The network's fits (warm start and warp) stop at the sixth digit.
impl Stopping {
    /// At most `max_iter` iterations, until a step gains less than 1e-6 relative (the sixth digit).
    pub fn iterations(max_iter: usize) -> Stopping {
        Stopping {
            max_iter,
            tolerance: 1e-6,
        }
    }
}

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
    cancel: &Cancel,
) -> LmResult {
    let (n, h) = (start.dim(), start.hidden());
    let problem = NetProblem { n, h, samples, w };
    let m = minimise(
        &problem,
        start.params(),
        Stopping::iterations(max_iter),
        cancel,
        &mut |_, _| {},
    );
    LmResult {
        net: ContractingNet::from_params(n, h, &m.theta).expect("accepted iterates are valid"),
        objective: m.objective,
        iterations: m.iterations,
    }
}

/// How the warm start runs.
#[derive(Debug, Clone, Copy)]
pub struct WarmStart {
    /// Hidden units of the network.
    pub hidden: usize,
    /// The objective's weights.
    pub weights: Weights,
    /// Seeded initialisations; the best is kept.
    pub restarts: usize,
    /// Levenberg–Marquardt iterations per restart.
    pub max_iter: usize,
    /// The first restart's seed (the others count up from it).
    pub seed: u64,
}

/// Runs `restarts` seeded initialisations and keeps the best (ties: the earliest), deterministically.
pub fn fit_unconstrained(samples: &Samples, s: WarmStart, cancel: &Cancel) -> LmResult {
    let (n, h, w, max_iter, seed) = (samples.n, s.hidden, s.weights, s.max_iter, s.seed);
    let mut best: Option<LmResult> = None;
    let k = linear_k(samples);
    for r in 0..s.restarts.max(1) {
        if r > 0 && cancel.is_cancelled() {
            break;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(r as u64));
        let result = levenberg_marquardt(initial(n, h, &k, &mut rng), samples, w, max_iter, cancel);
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
        let s = WarmStart {
            hidden: 6,
            weights: w,
            restarts: 2,
            max_iter: 200,
            seed: 5,
        };
        let a = fit_unconstrained(&set.train, s, Cancel::never());
        let b = fit_unconstrained(&set.train, s, Cancel::never());
        assert_eq!(a.net, b.net);
        let linear = WarmStart {
            hidden: 0,
            restarts: 1,
            ..s
        };
        let linear = fit_unconstrained(&set.train, linear, Cancel::never());
        assert!(
            value(&a.net, &set.train, w).data_mse
                < 0.5 * value(&linear.net, &set.train, w).data_mse
        );
    }
}
