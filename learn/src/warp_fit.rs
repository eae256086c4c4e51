//! Fitting the warp φ (step A of the warped fit, `docs/learning.md`): φ together with a linear contracting
//! field `ẏ = −K y`, `K = e^κ I + S(ω)` (S skew-symmetric, so `sym(K) = e^κ I ≻ 0`), by Levenberg–Marquardt
//! on the x-space velocity error `ż_j − Jφ(z_j)⁻¹(−K(φ(z_j) − φ(0)))`, normalised like the network
//! objective. Step B maps the data through φ ([`map_samples`]) and fits the certified network g there.
//!
//! **Parameterisation.** Each layer has free parameters `Â`, `V̂` (hidden×n) and `c`; the layer uses
//! `A = Â` and `V = ρ V̂ / (‖Â‖_F √(1 + ‖V̂‖_F²))`, so `‖V‖₂‖A‖₂ ≤ ‖V‖_F‖A‖_F = ρ‖V̂‖_F/√(1 + ‖V̂‖_F²) < ρ`
//! for every parameter vector: the optimiser cannot leave the certified set, and the map is smooth.
//!
//! **Derivatives.** The Gauss–Newton matrix uses forward differences of the predictions in each
//! parameter (as MINPACK's `lmdif` does): the analytic parameter derivative of `Jφ⁻¹` through a
//! composition of layers is long, and the optimiser only needs a descent direction — every accepted
//! step is checked on the exact objective.

use crate::cancel::Cancel;
use crate::lm::{minimise, GaussNewton, LeastSquares, Stopping};
use crate::objective::Weights;
use crate::training::Samples;
use crate::warm_start::linear_k;
use model::net::ContractingNet;
use model::warp::{identity, Warp, WarpLayer};
use model::MAX_DIM;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Settings of step A.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarpSettings {
    pub layers: usize,
    pub hidden: usize,
    /// ρ: every layer's residual has Lipschitz constant below this (by construction).
    pub lipschitz: f64,
    pub iterations: usize,
    pub seed: u64,
    pub weights: Weights,
}

/// The fitted warp (step A: fitted together with a linear field, which the network then replaces).
#[derive(Debug, Clone)]
pub struct WarpFit {
    pub warp: Warp,
    pub objective: f64,
    /// mean_j |ż_j − f(z_j)|² of the warped linear field (scaled units).
    pub data_mse: f64,
    pub iterations: usize,
}

struct WarpProblem<'a> {
    n: usize,
    s: WarpSettings,
    samples: &'a Samples,
}

impl WarpProblem<'_> {
    fn layer_len(&self) -> usize {
        2 * self.s.hidden * self.n + self.s.hidden
    }
    /// Parameters that are regularised: all layer parameters (not κ and ω).
    fn warp_len(&self) -> usize {
        self.s.layers * self.layer_len()
    }
    fn len(&self) -> usize {
        self.warp_len() + 1 + self.n * (self.n - 1) / 2
    }

    fn decode(&self, theta: &[f64]) -> Option<(Warp, ContractingNet)> {
        let (n, m) = (self.n, self.s.hidden);
        let mut layers = Vec::with_capacity(self.s.layers);
        for chunk in theta[..self.warp_len()].chunks(self.layer_len()) {
            let (a, rest) = chunk.split_at(m * n);
            let (v_hat, c) = rest.split_at(m * n);
            let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
            let (na, nv) = (norm(a), norm(v_hat));
            if na.is_nan() || na <= 1e-12 {
                return None;
            }
            let factor = self.s.lipschitz / (na * (1.0 + nv * nv).sqrt());
            layers.push(WarpLayer {
                hidden: m,
                a: a.to_vec(),
                c: c.to_vec(),
                v: v_hat.iter().map(|x| x * factor).collect(),
            });
        }
        let rest = &theta[self.warp_len()..];
        let speed = rest[0].exp();
        if !speed.is_finite() {
            return None;
        }
        let mut k = vec![0.0; n * n];
        for d in 0..n {
            k[d * n + d] = speed;
        }
        let mut idx = 1;
        for r in 0..n {
            for c in r + 1..n {
                k[r * n + c] = rest[idx];
                k[c * n + r] = -rest[idx];
                idx += 1;
            }
        }
        Some((
            Warp::new(n, layers).ok()?,
            ContractingNet::linear(n, k).ok()?,
        ))
    }

    fn predictions(&self, theta: &[f64], out: &mut [f64]) -> bool {
        let Some((warp, linear)) = self.decode(theta) else {
            return false;
        };
        let n = self.n;
        for j in 0..self.samples.len() {
            warp.field(&linear, self.samples.z(j), &mut out[j * n..(j + 1) * n]);
        }
        out.iter().all(|x| x.is_finite())
    }

    fn regulariser(&self, theta: &[f64]) -> f64 {
        theta[..self.warp_len()].iter().map(|x| x * x).sum()
    }

    fn evaluate(&self, theta: &[f64]) -> Option<(f64, f64)> {
        let mut f = vec![0.0; self.samples.v.len()];
        if !self.predictions(theta, &mut f) {
            return None;
        }
        let (relative, mse) = GaussNewton::data_error(self.samples, &f);
        let w = self.s.weights;
        Some((w.alpha * relative + w.beta * self.regulariser(theta), mse))
    }
}

impl LeastSquares for WarpProblem<'_> {
    fn objective(&self, theta: &[f64]) -> Option<f64> {
        self.evaluate(theta).map(|(total, _)| total)
    }

    fn gauss_newton(&self, theta: &[f64]) -> GaussNewton {
        let (n, count, layers) = (self.n, self.samples.len(), self.s.layers);
        let rows = self.samples.v.len();
        let p = theta.len();
        let (warp, linear) = self.decode(theta).expect("iterates decode");
        // The point and Jacobian of every sample before each layer (and at the end): a parameter of layer
        // k only changes layers k.. (and φ(0)), so its difference quotient re-runs only those.
        let mut states = Vec::with_capacity(count * (layers + 1));
        for j in 0..count {
            let mut point = [0.0; MAX_DIM];
            point[..n].copy_from_slice(self.samples.z(j));
            let mut state = (point, identity(n));
            states.push(state);
            for k in 0..layers {
                state = warp.run_layers(k..k + 1, state.0, state.1);
                states.push(state);
            }
        }
        let end = |j: usize| &states[j * (layers + 1) + layers];
        let mut f0 = vec![0.0; rows];
        for j in 0..count {
            let (point, jac) = end(j);
            warp.finish_field(&linear, point, jac, &mut f0[j * n..(j + 1) * n]);
        }
        let r = DVector::from_iterator(rows, self.samples.v.iter().zip(&f0).map(|(v, f)| v - f));
        let mut g_mat = DMatrix::<f64>::zeros(rows, p);
        let mut shifted = theta.to_vec();
        let mut f = vec![0.0; n];
        for i in 0..p {
            // √ε-sized forward step, relative to the parameter's size.
            let h = 1.5e-8 * theta[i].abs().max(1.0);
            shifted[i] = theta[i] + h;
            if let Some((warp_i, linear_i)) = self.decode(&shifted) {
                let layer = if i < self.warp_len() {
                    i / self.layer_len()
                } else {
                    layers
                };
                for j in 0..count {
                    let (point, jac) = states[j * (layers + 1) + layer];
                    let (point, jac) = warp_i.run_layers(layer..layers, point, jac);
                    warp_i.finish_field(&linear_i, &point, &jac, &mut f);
                    for c in 0..n {
                        g_mat[(j * n + c, i)] = (f[c] - f0[j * n + c]) / h;
                    }
                }
            }
            shifted[i] = theta[i];
        }
        GaussNewton::assemble(
            &g_mat,
            &r,
            self.samples,
            self.s.weights,
            theta,
            0..self.warp_len(),
        )
    }
}

/// The seeded start: random layers close to the identity (small `V̂`), `A` and `c` spread so that the
/// tanh units are neither flat nor saturated on the unit ball, and the least-squares rate for K.
fn initial(problem: &WarpProblem<'_>) -> Vec<f64> {
    let (n, m) = (problem.n, problem.s.hidden);
    let mut rng = ChaCha8Rng::seed_from_u64(problem.s.seed);
    let mut theta = Vec::with_capacity(problem.len());
    for _ in 0..problem.s.layers {
        theta.extend((0..m * n).map(|_| rng.random_range(-2.0..2.0)));
        theta.extend((0..m * n).map(|_| rng.random_range(-0.1..0.1)));
        theta.extend((0..m).map(|_| rng.random_range(-1.0..1.0)));
    }
    let k = linear_k(problem.samples);
    let rate = (0..n).map(|d| k[d * n + d]).sum::<f64>() / n as f64;
    theta.push(rate.max(1e-3).ln());
    theta.extend(std::iter::repeat_n(0.0, n * (n - 1) / 2));
    theta
}

/// The warp is fitted on at most this many of the training samples (evenly strided): its Gauss–Newton
/// matrix costs one pass over the samples per parameter, and the shapes are smooth at this density.
pub const WARP_TRAIN_SAMPLES: usize = 300;

fn strided(samples: &Samples, max: usize) -> Samples {
    let stride = samples.len().div_ceil(max.max(1)).max(1);
    let n = samples.n;
    let mut out = Samples {
        n,
        z: Vec::new(),
        v: Vec::new(),
    };
    for j in (0..samples.len()).step_by(stride) {
        out.z.extend_from_slice(samples.z(j));
        out.v.extend_from_slice(samples.v(j));
    }
    out
}

/// Step A: fits φ and the linear field to `samples` (scaled coordinates), deterministically for a seed
/// (a cancelled fit returns where it stopped).
pub fn fit_warp(samples: &Samples, s: WarpSettings, cancel: &Cancel) -> WarpFit {
    let subset = strided(samples, WARP_TRAIN_SAMPLES);
    let problem = WarpProblem {
        n: samples.n,
        s,
        samples: &subset,
    };
    let start = initial(&problem);
    let m = minimise(
        &problem,
        start,
        Stopping::iterations(s.iterations),
        cancel,
        &mut |_, _| {},
    );
    let (warp, _linear) = problem.decode(&m.theta).expect("accepted iterates decode");
    let (objective, data_mse) = problem
        .evaluate(&m.theta)
        .expect("accepted iterates evaluate");
    WarpFit {
        warp,
        objective,
        data_mse,
        iterations: m.iterations,
    }
}

/// The samples in y-space: `y_j = φ(z_j) − φ(0)`, `ẏ_j = Jφ(z_j) ż_j`.
pub fn map_samples(warp: &Warp, samples: &Samples) -> Samples {
    let n = samples.n;
    let mut out = Samples {
        n,
        z: vec![0.0; samples.z.len()],
        v: vec![0.0; samples.v.len()],
    };
    let mut jac = vec![0.0; n * n];
    for j in 0..samples.len() {
        warp.map_with_jacobian(samples.z(j), &mut out.z[j * n..(j + 1) * n], &mut jac);
        let v = samples.v(j);
        for r in 0..n {
            out.v[j * n + r] = (0..n).map(|c| jac[r * n + c] * v[c]).sum();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::certificate::warp_bounds;

    /// A 2-D curve that first moves away from the goal and then curls in: a linear field cannot follow it.
    pub(crate) fn hook(samples: usize) -> Samples {
        let mut s = Samples {
            n: 2,
            z: Vec::new(),
            v: Vec::new(),
        };
        for j in 0..samples {
            let t = 3.0 * j as f64 / (samples - 1) as f64;
            let (r, dr) = ((-t).exp(), -(-t).exp());
            let (a, da) = (2.5 * (1.0 - (-t).exp()), 2.5 * (-t).exp());
            s.z.extend([r * a.cos(), r * a.sin()]);
            s.v.extend([
                dr * a.cos() - r * a.sin() * da,
                dr * a.sin() + r * a.cos() * da,
            ]);
        }
        s
    }

    fn settings() -> WarpSettings {
        WarpSettings {
            layers: 2,
            hidden: 4,
            lipschitz: 0.9,
            iterations: 30,
            seed: 3,
            weights: Weights {
                alpha: 1.0,
                beta: 1e-5,
            },
        }
    }

    #[test]
    fn warp_fit_is_deterministic_certified_and_better_than_linear() {
        let data = hook(120);
        let a = fit_warp(&data, settings(), Cancel::never());
        let b = fit_warp(&data, settings(), Cancel::never());
        assert_eq!(a.warp, b.warp);
        assert_eq!(a.objective, b.objective);
        let identity = Warp::new(2, vec![]).unwrap();
        let linear_only = fit_warp(
            &data,
            WarpSettings {
                layers: 0,
                ..settings()
            },
            Cancel::never(),
        );
        assert_eq!(linear_only.warp, identity);
        assert!(
            a.data_mse < 0.5 * linear_only.data_mse,
            "{} vs {}",
            a.data_mse,
            linear_only.data_mse
        );
        let bounds = warp_bounds(&a.warp, &[1.0, 0.0, 0.0, 1.0]).unwrap();
        assert!(bounds.layer_lipschitz.iter().all(|&l| l < 0.9 + 1e-12));
    }

    #[test]
    fn gauss_newton_gradient_matches_the_objective() {
        let data = hook(40);
        let problem = WarpProblem {
            n: 2,
            s: settings(),
            samples: &data,
        };
        let theta = initial(&problem);
        let gn = problem.gauss_newton(&theta);
        for k in [0, 5, 17, theta.len() - 2, theta.len() - 1] {
            let eps = 1e-5;
            let (mut tp, mut tm) = (theta.clone(), theta.clone());
            tp[k] += eps;
            tm[k] -= eps;
            let fd =
                (problem.objective(&tp).unwrap() - problem.objective(&tm).unwrap()) / (2.0 * eps);
            // dΦ/dθ = −2g (up to the forward-difference error of g).
            assert!(
                (fd + 2.0 * gn.g[k]).abs() < 1e-5 * (1.0 + fd.abs()),
                "parameter {k}: {fd} vs {}",
                -2.0 * gn.g[k]
            );
        }
    }
}
