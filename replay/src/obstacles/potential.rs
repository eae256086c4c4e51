//! The paper's repulsive potential (Experiment 5): `V_i = eta/2 (1/d_i - 1/D_i)^2` for `d_i <= D_i`,
//! so `-grad V_i = eta (1/d_i - 1/D_i) / d_i^2 * grad d_i`. It can create saddles and stuck points and
//! is singular at `d -> 0`; replay reports both rather than hiding them.

use super::{pad, Obstacle};

/// Distances are clamped here (relative to `D`) so that a state on a surface gives a huge but finite push.
const MIN_RELATIVE_DISTANCE: f64 = 1e-9;

/// Adds `-sum_i grad V_i(x)` to `out`.
pub fn add_repulsion(obstacles: &[Obstacle], eta: f64, x: &[f64], out: &mut [f64]) {
    let p = pad(x);
    for o in obstacles {
        let (d, n) = o.body.distance(&p);
        if d > o.influence {
            continue;
        }
        let d = d.max(MIN_RELATIVE_DISTANCE * o.influence);
        let push = eta * (1.0 / d - 1.0 / o.influence) / (d * d);
        for (i, v) in out.iter_mut().enumerate() {
            *v += push * n[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::{Body, Shape};

    #[test]
    fn push_matches_the_numerical_gradient_of_the_potential() {
        let shape = Shape::Point {
            center: [0.0, 0.0, 0.0],
        };
        let o = Obstacle {
            name: "p".into(),
            body: Body::new(shape.clone()),
            shape,
            influence: 0.1,
            line: 0,
        };
        let (eta, big_d) = (0.01, 0.1);
        let v = |x: &[f64; 3]| {
            let d = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            if d > big_d {
                0.0
            } else {
                eta / 2.0 * (1.0 / d - 1.0 / big_d).powi(2)
            }
        };
        let x = [0.03, 0.04, 0.0];
        let mut out = [0.0; 3];
        add_repulsion(std::slice::from_ref(&o), eta, &x, &mut out);
        for k in 0..3 {
            let (mut xp, mut xm) = (x, x);
            xp[k] += 1e-7;
            xm[k] -= 1e-7;
            let minus_grad = -(v(&xp) - v(&xm)) / 2e-7;
            assert!(
                (minus_grad - out[k]).abs() < 1e-4 * (1.0 + out[k].abs()),
                "{k}: {minus_grad} vs {}",
                out[k]
            );
        }
        let mut far = [0.0; 3];
        add_repulsion(&[o], eta, &[0.2, 0.0, 0.0], &mut far);
        assert_eq!(far, [0.0; 3]);
    }
}
