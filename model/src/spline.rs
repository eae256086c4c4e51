//! Uniform cubic B-splines on `[lo, lo + segments·step]`, extended linearly beyond: the profiles of the
//! shear layers of [`crate::flow`].
//!
//! A spline with coefficients `c_0 … c_{segments+2}` is `t(s) = Σ_i c_i B_i(s)` with the cardinal cubic
//! B-splines `B_i` of the knot grid. Outside the grid it continues along its end tangent, so `t` is C¹
//! everywhere, its slope is bounded on all of R, and the flow it shapes stays a diffeomorphism of the whole
//! space with a uniformly bounded Jacobian. The slope bound is cheap and exact for the spline:
//! `t' = Σ_i (c_{i+1} − c_i)/step · N_i` with quadratic B-splines `N_i ≥ 0` that sum to one, so
//! `|t'| ≤ max_i |c_{i+1} − c_i| / step` on the grid, and the linear extension keeps the end slopes.

use serde::{Deserialize, Serialize};

/// The knot grid shared by every spline of a flow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Knots {
    /// Left end of the grid.
    pub lo: f64,
    /// Knot spacing (positive).
    pub step: f64,
    /// Number of polynomial pieces; a spline has `segments + 3` coefficients.
    pub segments: usize,
}

/// The four B-splines that are non-zero at a point, their first and second derivatives, and how far the
/// point lies beyond the grid (the linear extension).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Local {
    /// Index of the first of the four coefficients that act here.
    pub first: usize,
    /// `B_{first+q}(s)` for `q = 0..4`.
    pub value: [f64; 4],
    /// `B'_{first+q}(s)`.
    pub slope: [f64; 4],
    /// `B''_{first+q}(s)`.
    pub curvature: [f64; 4],
    /// `s − clamp(s)`: zero on the grid.
    pub beyond: f64,
}

impl Local {
    /// `t(s)`, `t'(s)` and `t''(s)` of the spline with coefficients `c`.
    #[inline(always)]
    pub fn eval(&self, c: &[f64]) -> (f64, f64, f64) {
        let c = &c[self.first..self.first + 4];
        let (mut t, mut d, mut dd) = (0.0, 0.0, 0.0);
        for (q, &cq) in c.iter().enumerate() {
            t += cq * self.value[q];
            d += cq * self.slope[q];
            dd += cq * self.curvature[q];
        }
        if self.beyond != 0.0 {
            (t + d * self.beyond, d, 0.0)
        } else {
            (t, d, dd)
        }
    }

    /// `∂t(s)/∂c_{first+q}` (the linear extension included).
    #[inline(always)]
    pub fn value_weight(&self, q: usize) -> f64 {
        self.value[q] + self.slope[q] * self.beyond
    }

    /// `∂t'(s)/∂c_{first+q}`.
    #[inline(always)]
    pub fn slope_weight(&self, q: usize) -> f64 {
        self.slope[q]
    }
}

impl Knots {
    /// A grid of `segments` pieces covering `[−radius, radius]`.
    pub fn symmetric(radius: f64, segments: usize) -> Knots {
        Knots {
            lo: -radius,
            step: 2.0 * radius / segments as f64,
            segments,
        }
    }

    /// Number of coefficients of a spline on this grid.
    pub fn coefficients(&self) -> usize {
        self.segments + 3
    }

    /// Right end of the grid.
    pub fn hi(&self) -> f64 {
        self.lo + self.step * self.segments as f64
    }

    /// Whether the grid has at least one piece and a finite left end and positive finite step.
    pub fn is_valid(&self) -> bool {
        self.segments >= 1 && self.step > 0.0 && self.step.is_finite() && self.lo.is_finite()
    }

    /// The B-splines acting at `s`.
    #[inline(always)]
    pub fn locate(&self, s: f64) -> Local {
        let (lo, hi) = (self.lo, self.hi());
        let clamped = s.clamp(lo, hi);
        let q = (clamped - lo) / self.step;
        // The right end belongs to the last piece (f = 1).
        let first = (q as usize).min(self.segments - 1);
        let f = q - first as f64;
        let (f2, f3) = (f * f, f * f * f);
        let g = 1.0 - f;
        let inv = 1.0 / self.step;
        let inv2 = inv * inv;
        Local {
            first,
            value: [
                g * g * g / 6.0,
                (3.0 * f3 - 6.0 * f2 + 4.0) / 6.0,
                (-3.0 * f3 + 3.0 * f2 + 3.0 * f + 1.0) / 6.0,
                f3 / 6.0,
            ],
            slope: [
                -0.5 * g * g * inv,
                (1.5 * f2 - 2.0 * f) * inv,
                (-1.5 * f2 + f + 0.5) * inv,
                0.5 * f2 * inv,
            ],
            curvature: [
                g * inv2,
                (3.0 * f - 2.0) * inv2,
                (1.0 - 3.0 * f) * inv2,
                f * inv2,
            ],
            beyond: s - clamped,
        }
    }

    /// An upper bound of `|t'|` over all of R for coefficients `c`: `max_i |c_{i+1} − c_i| / step`,
    /// enlarged by a relative 1e-12 for the rounding of the differences and the division.
    pub fn slope_bound(&self, c: &[f64]) -> f64 {
        let max = c
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        max / self.step * (1.0 + 1e-12)
    }
}

/// Splines on one grid in power form, for evaluation: piece i of spline k is
/// `a₀ + a₁f + a₂f² + a₃f³` with `f = (s − lo)/step − i`, and beyond the grid the end tangents. The
/// same function as the B-spline form up to rounding; cheaper to evaluate (three products per value).
#[derive(Debug, Clone, PartialEq)]
pub struct Pieces {
    segments: usize,
    inv_step: f64,
    /// `lo / step`.
    offset: f64,
    /// `[a₀, a₁, a₂, a₃]` of piece i of spline k at `k · segments + i`.
    polys: Vec<[f64; 4]>,
    /// Per spline: value and slope at the left end, value and slope at the right end.
    ends: Vec<[f64; 4]>,
}

impl Pieces {
    /// The power form of the splines with coefficients `splines` (each `knots.coefficients()` long).
    pub fn new<'a>(knots: &Knots, splines: impl Iterator<Item = &'a [f64]>) -> Pieces {
        let (mut polys, mut ends) = (Vec::new(), Vec::new());
        for c in splines {
            for i in 0..knots.segments {
                let c = &c[i..i + 4];
                polys.push([
                    (c[0] + 4.0 * c[1] + c[2]) / 6.0,
                    0.5 * (c[2] - c[0]),
                    0.5 * (c[0] - 2.0 * c[1] + c[2]),
                    (-c[0] + 3.0 * c[1] - 3.0 * c[2] + c[3]) / 6.0,
                ]);
            }
            let (t0, d0, _) = knots.locate(knots.lo).eval(c);
            let (t1, d1, _) = knots.locate(knots.hi()).eval(c);
            ends.push([t0, d0, t1, d1]);
        }
        Pieces {
            segments: knots.segments,
            inv_step: 1.0 / knots.step,
            offset: knots.lo / knots.step,
            polys,
            ends,
        }
    }

    /// `lo / step`: the knot position of s is `s/step − offset`.
    #[inline(always)]
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// `t_k(s)` and `t_k'(s)`.
    #[inline(always)]
    pub fn value_and_slope(&self, k: usize, s: f64) -> (f64, f64) {
        let (t, d) = self.value_and_slope_in_knots(k, s * self.inv_step - self.offset);
        (t, d * self.inv_step)
    }

    /// `t_k` and `dt_k/dq` at `q = (s − lo)/step` (the position in knot units).
    #[inline(always)]
    pub fn value_and_slope_in_knots(&self, k: usize, q: f64) -> (f64, f64) {
        if q >= 0.0 && q < self.segments as f64 {
            // Through i64: one instruction each way on x86-64, where usize ↔ f64 takes several; the same
            // numbers, since 0 ≤ q < segments.
            let i = q as i64;
            let f = q - i as f64;
            let [a0, a1, a2, a3] = self.polys[k * self.segments + i as usize];
            let t = a0 + f * (a1 + f * (a2 + f * a3));
            let d = a1 + f * (2.0 * a2 + 3.0 * f * a3);
            (t, d)
        } else {
            self.beyond(k, q)
        }
    }

    /// The linear extension in knot units (out of line: the data keeps evaluations on the grid).
    #[inline(never)]
    fn beyond(&self, k: usize, q: f64) -> (f64, f64) {
        let [t0, d0, t1, d1] = self.ends[k];
        let step = 1.0 / self.inv_step;
        if q < 0.0 {
            (t0 + d0 * step * q, d0 * step)
        } else {
            (t1 + d1 * step * (q - self.segments as f64), d1 * step)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coefficients() -> Vec<f64> {
        vec![0.3, -0.2, 0.5, 0.1, -0.4, 0.25, 0.0, 0.6]
    }

    #[test]
    fn derivatives_match_finite_differences_on_and_beyond_the_grid() {
        let knots = Knots::symmetric(1.0, 5);
        let c = coefficients();
        assert_eq!(c.len(), knots.coefficients());
        let eps = 1e-6;
        for k in -30..=30 {
            let s = k as f64 * 0.05 + 0.0123;
            let (t, d, dd) = knots.locate(s).eval(&c);
            let (tp, dp, _) = knots.locate(s + eps).eval(&c);
            let (tm, dm, _) = knots.locate(s - eps).eval(&c);
            assert!((d - (tp - tm) / (2.0 * eps)).abs() < 1e-7, "t' at {s}");
            assert!((dd - (dp - dm) / (2.0 * eps)).abs() < 1e-5, "t'' at {s}");
            // The power form agrees with the B-spline form.
            let (tv, dv) = Pieces::new(&knots, [c.as_slice()].into_iter()).value_and_slope(0, s);
            assert!(
                (tv - t).abs() < 1e-14 && (dv - d).abs() < 1e-12,
                "power form at {s}"
            );
            // Weights are the derivatives with respect to the coefficients.
            let local = knots.locate(s);
            let by_weights: f64 = (0..4)
                .map(|q| local.value_weight(q) * c[local.first + q])
                .sum();
            assert!((by_weights - t).abs() < 1e-14);
        }
    }

    #[test]
    fn spline_is_continuously_differentiable_across_knots_and_ends() {
        let knots = Knots::symmetric(1.0, 5);
        let c = coefficients();
        for &s in &[-1.0, -0.6, -0.2, 0.2, 0.6, 1.0] {
            let (a, da, _) = knots.locate(s - 1e-12).eval(&c);
            let (b, db, _) = knots.locate(s + 1e-12).eval(&c);
            assert!((a - b).abs() < 1e-9 && (da - db).abs() < 1e-9, "at {s}");
        }
        // Beyond the grid the spline is its end tangent.
        let (t1, d1, _) = knots.locate(1.0).eval(&c);
        let (t3, d3, dd3) = knots.locate(3.0).eval(&c);
        assert!((t3 - (t1 + 2.0 * d1)).abs() < 1e-12 && d3 == d1 && dd3 == 0.0);
    }

    #[test]
    fn slope_bound_holds_everywhere_and_is_attained_for_a_ramp() {
        let knots = Knots::symmetric(1.0, 5);
        let c = coefficients();
        let bound = knots.slope_bound(&c);
        for k in -400..=400 {
            let (_, d, _) = knots.locate(k as f64 * 0.01).eval(&c);
            assert!(d.abs() <= bound, "{d} > {bound}");
        }
        // Coefficients on a line give the line itself, whose slope is the bound.
        let ramp: Vec<f64> = (0..8).map(|i| 0.2 * i as f64).collect();
        let slope = 0.2 / knots.step;
        let (_, d, _) = knots.locate(0.37).eval(&ramp);
        assert!((d - slope).abs() < 1e-12 && (knots.slope_bound(&ramp) - slope).abs() < 1e-9);
    }
}
