//! Dynamical-system modulation (Khansari-Zadeh & Billard, "A dynamical system approach to realtime
//! obstacle avoidance", Autonomous Robots 2012): `x_dot = M(x) f(x)` with, per convex obstacle,
//! `M_i = E_i D_i E_i^-1`, E_i = [normal, tangents], D_i = diag(1 - w_i/Gamma_i^(1/rho), 1 + w_i/Gamma_i^(1/rho), ...).
//!
//! With an orthonormal basis (the normal is the gradient of the distance, tangents complete it)
//! `M_i v = lambda_t v + (lambda_n - lambda_t) (n . v) n`, so no basis is ever built.
//! Gamma_i = 1 + d_i / size_i is 1 on the surface and grows outwards; on a surface lambda_n = 0, so the
//! flow has no normal component there and cannot enter. Several obstacles combine as the product of
//! their M_i with the paper's weights w_i = prod_{j != i} (Gamma_j - 1) / ((Gamma_i - 1) + (Gamma_j - 1)),
//! which make every other M_j the identity on obstacle i's surface. As in the paper, the normal
//! eigenvalue is set to 1 when the flow already moves away from an obstacle (no "tail effect").

use super::{pad, Obstacle};
use model::field::MAX_DIM;

/// Gammas are clamped to this so that a state at an obstacle's centre stays finite.
const MIN_GAMMA: f64 = 1e-9;
/// Distances from a surface are clamped to this (relative to size) inside the weights.
const MIN_EXCESS: f64 = 1e-300;
/// The weights' product is over all obstacles, so their number is bounded on the stack.
const MAX_OBSTACLES: usize = 64;

/// Applies the modulation to `out` (which holds `f(x)` on entry).
pub fn modulate(obstacles: &[Obstacle], reactivity: f64, x: &[f64], out: &mut [f64]) {
    let p = pad(x);
    let n_dim = out.len().min(MAX_DIM);
    let count = obstacles.len().min(MAX_OBSTACLES);
    let mut gamma = [0.0; MAX_OBSTACLES];
    let mut normal = [[0.0; 3]; MAX_OBSTACLES];
    for (i, o) in obstacles.iter().take(count).enumerate() {
        let (d, n) = o.body.distance(&p);
        gamma[i] = (1.0 + d / o.body.size()).max(MIN_GAMMA);
        // In the plane (2-D models) only the in-plane part of the normal matters.
        let norm = n[..n_dim].iter().map(|v| v * v).sum::<f64>().sqrt();
        for k in 0..n_dim {
            normal[i][k] = if norm > 0.0 { n[k] / norm } else { 0.0 };
        }
    }
    for i in 0..count {
        let mut w = 1.0;
        let gi = (gamma[i] - 1.0).max(MIN_EXCESS);
        for (j, &g) in gamma.iter().enumerate().take(count) {
            if j != i {
                let gj = (g - 1.0).max(MIN_EXCESS);
                w *= gj / (gi + gj);
            }
        }
        let inv = w / gamma[i].powf(1.0 / reactivity);
        let n = &normal[i];
        let along: f64 = (0..n_dim).map(|k| n[k] * out[k]).sum();
        let lambda_t = 1.0 + inv;
        let lambda_n = if along >= 0.0 { 1.0 } else { 1.0 - inv };
        for k in 0..n_dim {
            out[k] = lambda_t * out[k] + (lambda_n - lambda_t) * along * n[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::{Body, Shape};

    fn sphere(c: [f64; 3], r: f64) -> Obstacle {
        let shape = Shape::Sphere {
            center: c,
            radius: r,
        };
        Obstacle {
            name: "s".into(),
            body: Body::new(shape.clone()),
            shape,
            influence: 0.1,
            line: 0,
        }
    }

    #[test]
    fn no_normal_velocity_on_a_surface_even_with_two_obstacles() {
        let obs = [sphere([0.0, 0.0, 0.0], 1.0), sphere([3.0, 0.0, 0.0], 1.0)];
        let x = [1.0, 0.0, 0.0]; // on the first sphere, facing the second
        let mut v = [-1.0, 0.3, 0.2];
        modulate(&obs, 1.0, &x, &mut v);
        assert!(v[0].abs() < 1e-12, "{v:?}");
        assert!(
            v[1] > 0.3 && v[2] > 0.2,
            "tangential flow is amplified: {v:?}"
        );
    }

    #[test]
    fn far_from_obstacles_the_field_is_unchanged() {
        let obs = [sphere([0.0, 0.0, 0.0], 0.01)];
        let mut v = [-1.0, 0.5];
        modulate(&obs, 1.0, &[1e6, 0.0], &mut v);
        assert!((v[0] + 1.0).abs() < 1e-6 && (v[1] - 0.5).abs() < 1e-6);
    }
}
