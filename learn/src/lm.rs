//! Levenberg–Marquardt with Marquardt's diagonal scaling, for any nonlinear least-squares problem given by
//! its objective and Gauss–Newton model: the flow's fit (`flow_fit`) and, with the SDP solver, the network's
//! warm start (`warm_start`) and the warp (`warp_fit`).

use crate::cancel::Cancel;
use nalgebra::{DMatrix, DVector};

/// The Gauss–Newton model around θ: `Φ(θ + Δ) ≈ Φ(θ) − 2 gᵀΔ + ΔᵀHΔ`.
pub struct GaussNewton {
    pub h: DMatrix<f64>,
    pub g: DVector<f64>,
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

/// Minimises `problem` from `theta` by Levenberg–Marquardt with Marquardt's diagonal scaling;
/// `on_step(iteration, objective)` sees every accepted step. A cancelled fit stops before the next iteration.
pub fn minimise(
    problem: &dyn LeastSquares,
    theta: Vec<f64>,
    stopping: Stopping,
    cancel: &Cancel,
    on_step: &mut dyn FnMut(usize, f64),
) -> Minimum {
    let mut theta = theta;
    let mut current = problem.objective(&theta).unwrap_or(f64::INFINITY);
    let mut mu = 1e-3;
    let mut iterations = 0;
    while iterations < stopping.max_iter && !cancel.is_cancelled() {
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
