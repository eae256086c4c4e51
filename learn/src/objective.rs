//! The fitting objective `Φ(θ) = α · mean_j |v_j − f(z_j)|² / mean_j |v_j|² + β (|W|² + |U|² + |b|²)` and
//! its Gauss–Newton model (`H = (α/N v̄²) GᵀG + β D`, `g = (α/N v̄²) Gᵀr − β D θ`, where `G = ∂f/∂θ` is
//! stacked over samples, `r = v − f` and `D` selects the regularised, network, parameters). The data term is
//! the paper's sum of squared velocity errors, normalised by the number of samples and by the mean squared
//! speed, so that it is dimensionless (1 = predicting zero velocity everywhere) and `α`, `β` mean the same for
//! any data set size, speed or time scale.

use crate::lm::GaussNewton;
use crate::training::Samples;
use model::net::{ContractingNet, ParamLayout};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    pub alpha: f64,
    pub beta: f64,
}

/// Objective value split into its parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Value {
    pub total: f64,
    /// mean_j |v_j − f(z_j)|² (scaled units).
    pub data_mse: f64,
}

fn regulariser(theta: &[f64], layout: ParamLayout) -> f64 {
    theta[layout.network_start()..].iter().map(|x| x * x).sum()
}

pub fn value(net: &ContractingNet, samples: &Samples, w: Weights) -> Value {
    let n = samples.n;
    let mut f = vec![0.0; n];
    let mut sse = 0.0;
    for j in 0..samples.len() {
        net.eval(samples.z(j), &mut f);
        sse += samples
            .v(j)
            .iter()
            .zip(&f)
            .map(|(v, f)| (v - f) * (v - f))
            .sum::<f64>();
    }
    let data_mse = sse / samples.len().max(1) as f64;
    let layout = ContractingNet::layout(net.dim(), net.hidden());
    let relative = data_mse / samples.mean_square_speed();
    Value {
        total: w.alpha * relative + w.beta * regulariser(&net.params(), layout),
        data_mse,
    }
}

/// Writes `∂f/∂θ` at `z` into `rows` (n rows of length p, row-major) and returns f(z) in `f`.
fn param_jacobian(net: &ContractingNet, z: &[f64], f: &mut [f64], rows: &mut [f64]) {
    let (n, hid) = (net.dim(), net.hidden());
    let p = net.param_count();
    let layout = ContractingNet::layout(n, hid);
    rows.iter_mut().for_each(|x| *x = 0.0);
    net.eval(z, f);
    for r in 0..n {
        for c in 0..n {
            rows[r * p + layout.k(r, c)] = -z[c];
        }
    }
    for i in 0..hid {
        let u = net.u_col(i);
        let w = net.w_row(i);
        let a = net.bias()[i] + u.iter().zip(z).map(|(u, z)| u * z).sum::<f64>();
        let sig = model::net::sigmoid(a);
        let sb = model::net::sigmoid(net.bias()[i]);
        let (d, db) = (sig * (1.0 - sig), sb * (1.0 - sb));
        for r in 0..n {
            rows[r * p + layout.w(i, r)] = sig - sb;
            for c in 0..n {
                rows[r * p + layout.u(i, c)] = w[r] * d * z[c];
            }
            rows[r * p + layout.b(i)] = w[r] * (d - db);
        }
    }
}

pub fn gauss_newton(net: &ContractingNet, samples: &Samples, w: Weights) -> GaussNewton {
    let n = samples.n;
    let p = net.param_count();
    let count = samples.len();
    let mut g_mat = DMatrix::<f64>::zeros(count * n, p);
    let mut r = DVector::<f64>::zeros(count * n);
    let mut rows = vec![0.0; n * p];
    let mut f = vec![0.0; n];
    for j in 0..count {
        param_jacobian(net, samples.z(j), &mut f, &mut rows);
        for a in 0..n {
            let row = j * n + a;
            r[row] = samples.v(j)[a] - f[a];
            for c in 0..p {
                g_mat[(row, c)] = rows[a * p + c];
            }
        }
    }
    let start = ContractingNet::layout(n, net.hidden()).network_start();
    GaussNewton::assemble(&g_mat, &r, samples, w, &net.params(), start..p)
}

impl GaussNewton {
    /// `H = (α/N v̄²) GᵀG + β D`, `g = (α/N v̄²) Gᵀr − β D θ` from the stacked model Jacobian `G = ∂f/∂θ`
    /// and residuals `r = v − f`; `D` is the identity on the `regularised` parameters, zero elsewhere.
    pub fn assemble(
        g_mat: &DMatrix<f64>,
        r: &DVector<f64>,
        samples: &Samples,
        w: Weights,
        theta: &[f64],
        regularised: std::ops::Range<usize>,
    ) -> GaussNewton {
        let scale = w.alpha / (samples.len().max(1) as f64 * samples.mean_square_speed());
        let mut h = g_mat.tr_mul(g_mat) * scale;
        let mut g = g_mat.tr_mul(r) * scale;
        for i in regularised {
            h[(i, i)] += w.beta;
            g[i] -= w.beta * theta[i];
        }
        GaussNewton { h, g }
    }

    /// The relative data error `mean_j |v_j − f_j|² / mean_j |v_j|²` of predictions `f` (flat, like
    /// `samples.v`) and their mean squared error.
    pub fn data_error(samples: &Samples, f: &[f64]) -> (f64, f64) {
        let sse: f64 = samples
            .v
            .iter()
            .zip(f)
            .map(|(v, f)| (v - f) * (v - f))
            .sum();
        let mse = sse / samples.len().max(1) as f64;
        (mse / samples.mean_square_speed(), mse)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_newton_gradient_matches_finite_differences() {
        let net = ContractingNet::new(
            2,
            2,
            vec![1.0, 0.2, -0.1, 0.8],
            vec![0.5, -0.3, 0.2, 0.9],
            vec![1.5, -0.7, 0.4, 2.0],
            vec![0.3, -0.5],
        )
        .unwrap();
        let samples = Samples {
            n: 2,
            z: vec![0.3, 0.1, -0.5, 0.8, 0.9, -0.2],
            v: vec![-0.2, 0.1, 0.3, -0.6, -1.0, 0.4],
        };
        let w = Weights {
            alpha: 1.3,
            beta: 0.01,
        };
        let gn = gauss_newton(&net, &samples, w);
        let theta = net.params();
        for k in 0..theta.len() {
            let eps = 1e-6;
            let (mut tp, mut tm) = (theta.clone(), theta.clone());
            tp[k] += eps;
            tm[k] -= eps;
            let vp = value(
                &ContractingNet::from_params(2, 2, &tp).unwrap(),
                &samples,
                w,
            )
            .total;
            let vm = value(
                &ContractingNet::from_params(2, 2, &tm).unwrap(),
                &samples,
                w,
            )
            .total;
            // dΦ/dθ = −2g.
            let fd = (vp - vm) / (2.0 * eps);
            assert!(
                (fd + 2.0 * gn.g[k]).abs() < 1e-7,
                "parameter {k}: {fd} vs {}",
                -2.0 * gn.g[k]
            );
        }
    }
}
