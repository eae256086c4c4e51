//! [`RadialField`]: the latent field of the flow model (`docs/learning.md`, "Flow model").
//!
//! `g(y) = −(λ + c/ρ(y)) y + Ω y`, `ρ(y) = √(|y|² + ε²)`, with λ > 0, c ≥ 0, ε > 0 and Ω skew-symmetric.
//! Far from the goal it moves at about the constant speed c (plus λ|y|), as a human reach does; near it
//! (|y| ≪ ε) it is the exponential `−(λ + c/ε) y`; Ω turns it.
//!
//! **Contraction, exactly.** `J_g = −λI − c(I/ρ − yyᵀ/ρ³) + Ω`. The middle matrix has the eigenvalues 1/ρ and
//! ε²/ρ³ (both positive) and Ω is skew, so `sym J_g ⪯ −λI` for every y: g contracts at rate λ in the
//! identity metric. **Distance, exactly.** `yᵀΩy = 0`, so `d|y|/dt = −(λ + c/ρ)|y|`: the distance to the goal
//! solves the scalar equation `ṙ = −(λ + c/√(r² + ε²)) r` whatever the direction, and the direction only
//! turns, `y(t) = (r(t)/r(0)) e^{Ωt} y(0)`. The fit integrates that scalar equation instead of the field.

use serde::{Deserialize, Serialize};
use thiserror::Error;

const MAX_DIM: usize = 3;

#[derive(Debug, Error, PartialEq)]
pub enum LatentError {
    #[error("latent field: {0}")]
    Invalid(String),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RadialParams {
    n: usize,
    /// λ (1/s).
    rate: f64,
    /// c (scaled units per second).
    speed: f64,
    /// ε (scaled units).
    radius: f64,
    /// Ω, row-major n×n.
    turn: Vec<f64>,
}

/// `g(y) = −(λ + c/√(|y|² + ε²)) y + Ω y`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RadialParams", into = "RadialParams")]
pub struct RadialField {
    n: usize,
    rate: f64,
    speed: f64,
    radius: f64,
    turn: [f64; MAX_DIM * MAX_DIM],
}

impl TryFrom<RadialParams> for RadialField {
    type Error = LatentError;
    fn try_from(p: RadialParams) -> Result<Self, LatentError> {
        RadialField::new(p.n, p.rate, p.speed, p.radius, &p.turn)
    }
}

impl From<RadialField> for RadialParams {
    fn from(g: RadialField) -> Self {
        RadialParams {
            n: g.n,
            rate: g.rate,
            speed: g.speed,
            radius: g.radius,
            turn: g.turn[..g.n * g.n].to_vec(),
        }
    }
}

impl RadialField {
    /// A field of dimension n; the shape and finiteness are checked here, the signs by the certificate
    /// (`learn::certificate::verify_radial`), so that a tampered file loads and is refused there.
    pub fn new(
        n: usize,
        rate: f64,
        speed: f64,
        radius: f64,
        turn: &[f64],
    ) -> Result<Self, LatentError> {
        if !(1..=MAX_DIM).contains(&n) || turn.len() != n * n {
            return Err(LatentError::Invalid(format!(
                "dimension {n} with a {}-entry Ω",
                turn.len()
            )));
        }
        if ![rate, speed, radius].iter().chain(turn).all(|x| x.is_finite()) {
            return Err(LatentError::Invalid("a parameter is not finite".into()));
        }
        let mut t = [0.0; MAX_DIM * MAX_DIM];
        t[..n * n].copy_from_slice(turn);
        Ok(RadialField {
            n,
            rate,
            speed,
            radius,
            turn: t,
        })
    }

    pub fn dim(&self) -> usize {
        self.n
    }
    /// λ, the contraction rate (1/s).
    pub fn rate(&self) -> f64 {
        self.rate
    }
    /// c, the speed far from the goal (scaled units per second).
    pub fn speed(&self) -> f64 {
        self.speed
    }
    /// ε, the radius inside which the field is exponential.
    pub fn radius(&self) -> f64 {
        self.radius
    }
    /// Ω, row-major n×n.
    pub fn turn(&self) -> &[f64] {
        &self.turn[..self.n * self.n]
    }

    /// `out = g(y)`.
    #[inline(always)]
    pub fn eval(&self, y: &[f64], out: &mut [f64]) {
        let n = self.n;
        let r2: f64 = y[..n].iter().map(|v| v * v).sum();
        let gain = self.rate + self.speed / (r2 + self.radius * self.radius).sqrt();
        for r in 0..n {
            let mut turn = 0.0;
            for c in 0..n {
                turn += self.turn[r * n + c] * y[c];
            }
            out[r] = turn - gain * y[r];
        }
    }

    /// `g(y)` and `J_g(y) = −λI − c(I/ρ − yyᵀ/ρ³) + Ω` (row-major).
    pub fn eval_with_jacobian(&self, y: &[f64], out: &mut [f64], jac: &mut [f64]) {
        let n = self.n;
        self.eval(y, out);
        let r2: f64 = y[..n].iter().map(|v| v * v).sum();
        let rho = (r2 + self.radius * self.radius).sqrt();
        for r in 0..n {
            for c in 0..n {
                let eye = if r == c { 1.0 } else { 0.0 };
                jac[r * n + c] = self.turn[r * n + c]
                    - self.rate * eye
                    - self.speed * (eye / rho - y[r] * y[c] / (rho * rho * rho));
            }
        }
    }

    /// The right-hand side of the distance equation, `F(r) = −(λ + c/√(r² + ε²)) r`, and its derivatives
    /// in r, λ, c and ε (for the fit's sensitivities).
    #[inline(always)]
    pub fn distance_rate(&self, r: f64) -> DistanceRate {
        let e2 = self.radius * self.radius;
        let rho = (r * r + e2).sqrt();
        let rho3 = rho * rho * rho;
        DistanceRate {
            value: -(self.rate + self.speed / rho) * r,
            d_r: -self.rate - self.speed * e2 / rho3,
            d_rate: -r,
            d_speed: -r / rho,
            d_radius: self.speed * r * self.radius / rho3,
        }
    }
}

/// `F(r)` of [`RadialField::distance_rate`] and its partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistanceRate {
    pub value: f64,
    pub d_r: f64,
    pub d_rate: f64,
    pub d_speed: f64,
    pub d_radius: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example(n: usize) -> RadialField {
        let turn = if n == 2 {
            vec![0.0, -0.7, 0.7, 0.0]
        } else {
            vec![0.0, -0.7, 0.2, 0.7, 0.0, -0.4, -0.2, 0.4, 0.0]
        };
        RadialField::new(n, 0.3, 0.8, 0.05, &turn).unwrap()
    }

    #[test]
    fn jacobian_matches_central_differences_and_contracts_at_the_rate() {
        for n in [2, 3] {
            let g = example(n);
            for y in [[0.3, -0.2, 0.5], [0.001, 0.002, -0.001], [40.0, -3.0, 7.0]] {
                let y = &y[..n];
                let (mut f, mut jac) = ([0.0; 3], [0.0; 9]);
                g.eval_with_jacobian(y, &mut f[..n], &mut jac[..n * n]);
                let eps = 1e-7;
                for c in 0..n {
                    let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
                    yp[c] += eps;
                    ym[c] -= eps;
                    let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
                    g.eval(&yp, &mut fp[..n]);
                    g.eval(&ym, &mut fm[..n]);
                    for r in 0..n {
                        let fd = (fp[r] - fm[r]) / (2.0 * eps);
                        assert!((fd - jac[r * n + c]).abs() < 1e-5, "J[{r}][{c}] at {y:?}");
                    }
                }
                let m = nalgebra::DMatrix::from_row_slice(n, n, &jac[..n * n]);
                let sym = (&m + m.transpose()) * 0.5;
                let top = sym.symmetric_eigen().eigenvalues.max();
                assert!(top <= -g.rate() + 1e-12, "{top} at {y:?}");
            }
        }
    }

    #[test]
    fn the_distance_follows_the_scalar_equation() {
        // Integrate the field in y and the scalar equation in r side by side.
        let g = example(3);
        let (dt, steps) = (1e-3, 3000);
        let mut y = [0.6, -0.4, 0.3];
        let mut r = (0.36f64 + 0.16 + 0.09).sqrt();
        for _ in 0..steps {
            let mut f = [0.0; 3];
            // Two midpoint steps (second order) are enough for the comparison at this step.
            g.eval(&y, &mut f);
            let mid: Vec<f64> = (0..3).map(|c| y[c] + 0.5 * dt * f[c]).collect();
            g.eval(&mid, &mut f);
            for c in 0..3 {
                y[c] += dt * f[c];
            }
            let k1 = g.distance_rate(r).value;
            r += dt * g.distance_rate(r + 0.5 * dt * k1).value;
        }
        let norm = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        assert!((norm - r).abs() < 1e-6 * (1.0 + r), "{norm} vs {r}");
    }

    #[test]
    fn derivatives_of_the_distance_rate_match_differences() {
        let g = example(2);
        let r = 0.37;
        let d = g.distance_rate(r);
        let eps = 1e-7;
        let at = |rate: f64, speed: f64, radius: f64, r: f64| {
            RadialField::new(2, rate, speed, radius, g.turn())
                .unwrap()
                .distance_rate(r)
                .value
        };
        let (l, c, e) = (g.rate(), g.speed(), g.radius());
        let fd = |f: &dyn Fn(f64) -> f64, x: f64| (f(x + eps) - f(x - eps)) / (2.0 * eps);
        assert!((fd(&|x| at(l, c, e, x), r) - d.d_r).abs() < 1e-6);
        assert!((fd(&|x| at(x, c, e, r), l) - d.d_rate).abs() < 1e-6);
        assert!((fd(&|x| at(l, x, e, r), c) - d.d_speed).abs() < 1e-6);
        assert!((fd(&|x| at(l, c, x, r), e) - d.d_radius).abs() < 1e-6);
    }

    #[test]
    fn serde_round_trips_and_refuses_bad_shapes() {
        let g = example(3);
        let json = serde_json::to_string(&g).unwrap();
        assert_eq!(serde_json::from_str::<RadialField>(&json).unwrap(), g);
        assert!(RadialField::new(2, 0.3, 0.8, 0.05, &[0.0; 9]).is_err());
        assert!(RadialField::new(2, f64::NAN, 0.8, 0.05, &[0.0; 4]).is_err());
    }
}
