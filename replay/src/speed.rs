//! Joint speed limits applied while a rollout is integrated.
//!
//! A first-order field moves off at full speed where a kinesthetic teacher started from rest, so a joint-space
//! model can ask a joint to move faster than the robot allows near the starts. [`SpeedLimited`] integrates
//! `ẋ = α(x) f(x)` with `α(x) = min(1, min_j limit_j / |f_j(x)|)`: where every joint is within its limit the
//! field is unchanged, elsewhere it is scaled down until the fastest joint (relative to its limit) is at it.
//! α is positive and continuous, so the rollout follows the same path as the field's own (the orbits of `αf`
//! and `f` are the same curves) and reaches the same goal, only later; near the goal α = 1 and the certified
//! convergence rate applies unchanged. The certificate is a statement about `f`; this is how it is executed.

use model::field::{VectorField, MAX_DIM};

/// `field` slowed wherever a coordinate's speed would exceed its limit (same units per second).
pub struct SpeedLimited<'a> {
    field: &'a dyn VectorField,
    limits: [f64; MAX_DIM],
}

impl<'a> SpeedLimited<'a> {
    /// `limits` holds one positive speed per coordinate of `field` (e.g. rad/s per joint).
    pub fn new(field: &'a dyn VectorField, limits: &[f64]) -> Self {
        let mut l = [f64::INFINITY; MAX_DIM];
        let n = field.dim().min(limits.len());
        l[..n].copy_from_slice(&limits[..n]);
        Self { field, limits: l }
    }
}

impl VectorField for SpeedLimited<'_> {
    fn dim(&self) -> usize {
        self.field.dim()
    }

    fn eval(&self, x: &[f64], out: &mut [f64]) {
        self.field.eval(x, out);
        let scale = (out.iter().zip(&self.limits))
            .map(|(v, limit)| limit / v.abs())
            .fold(1.0, f64::min);
        if scale < 1.0 {
            out.iter_mut().for_each(|v| *v *= scale);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ẋ = −k (x − g)` in 3 coordinates.
    struct Linear(f64);

    impl VectorField for Linear {
        fn dim(&self) -> usize {
            3
        }
        fn eval(&self, x: &[f64], out: &mut [f64]) {
            for (o, xi) in out.iter_mut().zip(x) {
                *o = -self.0 * (xi - 1.0);
            }
        }
    }

    #[test]
    fn a_fast_state_is_slowed_to_its_tightest_limit_along_the_same_direction() {
        let field = Linear(4.0);
        let limited = SpeedLimited::new(&field, &[1.0, 0.5, 10.0]);
        let (x, mut raw, mut out) = ([0.0, 2.0, 1.5], [0.0; 3], [0.0; 3]);
        field.eval(&x, &mut raw);
        limited.eval(&x, &mut out);
        // raw = (4, −4, −2): joint 1 needs 8× its limit, so everything is divided by 8.
        assert_eq!(out, [0.5, -0.5, -0.25]);
        let ratio: Vec<f64> = out.iter().zip(&raw).map(|(o, r)| o / r).collect();
        assert!(ratio.iter().all(|r| (r - 0.125).abs() < 1e-15));
    }

    #[test]
    fn a_state_within_every_limit_keeps_the_fields_bits() {
        let field = Linear(0.1);
        let limited = SpeedLimited::new(&field, &[1.0, 1.0, 1.0]);
        let x = [0.3, -0.7, 1.9];
        let (mut raw, mut out) = ([0.0; 3], [0.0; 3]);
        field.eval(&x, &mut raw);
        limited.eval(&x, &mut out);
        assert_eq!(out, raw);
        let mut at_goal = [9.0; 3];
        limited.eval(&[1.0; 3], &mut at_goal);
        assert_eq!(at_goal, [0.0; 3]);
    }
}
