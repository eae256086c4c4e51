//! [`Warp`]: a diffeomorphism `φ` of Rⁿ put in front of the contracting network (`docs/learning.md`,
//! "Warped model").
//!
//! `φ = φ_L ∘ … ∘ φ_1` with invertible residual layers `φ_k(z) = z + Σ_j v_j tanh(a_jᵀz + c_j)`
//! (`A_k` has rows `a_j`, `V_k` rows `v_j`). If `‖V_k‖₂‖A_k‖₂ < 1` the residual part is a contraction
//! (tanh' ∈ (0, 1]), so every layer is a global C¹ diffeomorphism (Banach fixed point for the inverse) and
//! the singular values of `Jφ` lie in `[Π(1 − Lip_k), Π(1 + Lip_k)]`; `crate::certificate` checks this.
//!
//! The model in goal-relative scaled coordinates is `y = φ(z) − φ(0)`, `ẏ = g(y)`, i.e.
//! `f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0))`. `f(0) = 0` exactly: `φ(0) − φ(0)` is exactly zero and `g(0) = 0`.
//! Everything here works on the stack for n ≤ [`MAX_DIM`] (every state dimension cdsp handles), so
//! evaluating `f` allocates nothing.

use crate::net::ContractingNet;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use formats::MAX_DIM;

/// Why a warp's parameters were rejected (on construction and when read from a file).
#[derive(Debug, Error, PartialEq)]
pub enum WarpError {
    /// The dimension or a layer's sizes are wrong; the text says which.
    #[error("warp dimensions are inconsistent: {0}")]
    Shape(String),
    /// A layer holds a NaN or infinite number.
    #[error("warp layer {layer} has a non-finite parameter")]
    NonFinite {
        /// Index of the layer.
        layer: usize,
    },
}

/// One residual layer `z ↦ z + Vᵀ tanh(A z + c)`; `A` and `V` are hidden×n, row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarpLayer {
    /// Number of tanh units.
    pub hidden: usize,
    /// `A`, hidden×n row-major: row `j` is `a_j`.
    pub a: Vec<f64>,
    /// The offsets `c_j` (length hidden).
    pub c: Vec<f64>,
    /// `V`, hidden×n row-major: row `j` is `v_j`.
    pub v: Vec<f64>,
}

impl WarpLayer {
    fn a_row(&self, j: usize, n: usize) -> &[f64] {
        &self.a[j * n..(j + 1) * n]
    }
    fn v_row(&self, j: usize, n: usize) -> &[f64] {
        &self.v[j * n..(j + 1) * n]
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct WarpParams {
    n: usize,
    layers: Vec<WarpLayer>,
}

/// The composition of residual layers, with `φ(0)` cached so that `y = φ(z) − φ(0)` is exact at the goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WarpParams", into = "WarpParams")]
pub struct Warp {
    n: usize,
    layers: Vec<WarpLayer>,
    origin: [f64; MAX_DIM],
}

impl TryFrom<WarpParams> for Warp {
    type Error = WarpError;
    fn try_from(p: WarpParams) -> Result<Self, WarpError> {
        Warp::new(p.n, p.layers)
    }
}

impl From<Warp> for WarpParams {
    fn from(w: Warp) -> Self {
        WarpParams {
            n: w.n,
            layers: w.layers,
        }
    }
}

/// A point on the stack (the first n entries are used).
pub type Point = [f64; MAX_DIM];
/// A Jacobian on the stack, row-major n×n in the first n² entries.
pub type Mat = [f64; MAX_DIM * MAX_DIM];

impl Warp {
    /// A warp of `layers` in dimension `n` (1 to [`MAX_DIM`]), checked for sizes and finite parameters.
    pub fn new(n: usize, layers: Vec<WarpLayer>) -> Result<Self, WarpError> {
        if n == 0 || n > MAX_DIM {
            return Err(WarpError::Shape(format!(
                "state dimension {n}; a warp supports 1..={MAX_DIM}"
            )));
        }
        for (k, l) in layers.iter().enumerate() {
            if l.a.len() != l.hidden * n || l.v.len() != l.hidden * n || l.c.len() != l.hidden {
                return Err(WarpError::Shape(format!(
                    "layer {k}: A has {}, V {} and c {} entries for {} hidden units and n = {n}",
                    l.a.len(),
                    l.v.len(),
                    l.c.len(),
                    l.hidden
                )));
            }
            if l.a.iter().chain(&l.c).chain(&l.v).any(|x| !x.is_finite()) {
                return Err(WarpError::NonFinite { layer: k });
            }
        }
        let mut warp = Warp {
            n,
            layers,
            origin: [0.0; MAX_DIM],
        };
        let mut origin = [0.0; MAX_DIM];
        warp.forward(&[0.0; MAX_DIM], &mut origin);
        warp.origin = origin;
        Ok(warp)
    }

    /// The state dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// The layers, first applied first.
    pub fn layers(&self) -> &[WarpLayer] {
        &self.layers
    }

    /// `φ(z)` (not shifted).
    fn forward(&self, z: &[f64], out: &mut Point) {
        let n = self.n;
        out[..n].copy_from_slice(&z[..n]);
        for l in &self.layers {
            let p = *out;
            for j in 0..l.hidden {
                let a = l.a_row(j, n);
                let mut pre = l.c[j];
                for c in 0..n {
                    pre += a[c] * p[c];
                }
                let t = tanh(pre);
                let v = l.v_row(j, n);
                for r in 0..n {
                    out[r] += v[r] * t;
                }
            }
        }
    }

    /// `y = φ(z) − φ(0)`; `y` has length n.
    pub fn map(&self, z: &[f64], y: &mut [f64]) {
        let mut p = [0.0; MAX_DIM];
        self.forward(z, &mut p);
        for c in 0..self.n {
            y[c] = p[c] - self.origin[c];
        }
    }

    /// `y = φ(z) − φ(0)` and `Jφ(z)` (row-major n×n), by the chain rule layer by layer.
    pub fn map_with_jacobian(&self, z: &[f64], y: &mut [f64], jac: &mut [f64]) {
        let (p, j) = self.forward_with_jacobian(z);
        let n = self.n;
        for c in 0..n {
            y[c] = p[c] - self.origin[c];
        }
        jac[..n * n].copy_from_slice(&j[..n * n]);
    }

    fn forward_with_jacobian(&self, z: &[f64]) -> (Point, Mat) {
        let mut p = [0.0; MAX_DIM];
        p[..self.n].copy_from_slice(&z[..self.n]);
        self.run_layers(0..self.layers.len(), p, identity(self.n))
    }

    /// Applies `layers` to the point `p` and the Jacobian `jac` accumulated so far (`Jφ` of the layers
    /// before them): the chain rule `jac ← J_k(p) · jac`, `p ← φ_k(p)`, layer by layer. Starting part-way
    /// lets the warp fit re-run only the layers from a changed one on.
    pub fn run_layers(&self, layers: std::ops::Range<usize>, p: Point, jac: Mat) -> (Point, Mat) {
        // A fixed dimension lets the compiler unroll the tiny loops (about 2× faster than a runtime n).
        match self.n {
            1 => self.run_layers_n::<1>(layers, p, jac),
            n => with_dim!(n, self, run_layers_n(layers, p, jac)),
        }
    }

    fn run_layers_n<const N: usize>(
        &self,
        layers: std::ops::Range<usize>,
        mut p: Point,
        mut jac: Mat,
    ) -> (Point, Mat) {
        for l in &self.layers[layers] {
            // J_k = I + Σ_j (1 − t_j²) v_j a_jᵀ at the layer's input.
            let mut step = identity(N);
            let input = p;
            for (a, (v, &c)) in l.a.chunks_exact(N).zip(l.v.chunks_exact(N).zip(&l.c)) {
                let mut pre = c;
                for k in 0..N {
                    pre += a[k] * input[k];
                }
                let t = tanh(pre);
                let d = 1.0 - t * t;
                for r in 0..N {
                    p[r] += v[r] * t;
                    let dv = d * v[r];
                    for k in 0..N {
                        step[r * N + k] += dv * a[k];
                    }
                }
            }
            jac = mat_mul(N, &step, &jac);
        }
        (p, jac)
    }

    /// `f = Jφ⁻¹ g(p − φ(0))` from the end point `p = φ(z)` and `jac = Jφ(z)` of [`Warp::run_layers`].
    pub fn finish_field(&self, g: &ContractingNet, p: &Point, jac: &Mat, out: &mut [f64]) {
        let n = self.n;
        let mut y = [0.0; MAX_DIM];
        for c in 0..n {
            y[c] = p[c] - self.origin[c];
        }
        let mut gy = [0.0; MAX_DIM];
        g.eval(&y[..n], &mut gy[..n]);
        solve(n, jac, &mut gy);
        out[..n].copy_from_slice(&gy[..n]);
    }

    /// `out = f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0))`.
    #[inline]
    pub fn field(&self, g: &ContractingNet, z: &[f64], out: &mut [f64]) {
        let (p, jac) = self.forward_with_jacobian(z);
        self.finish_field(g, &p, &jac, out);
    }

    /// `f(z)` and `Df(z)` (row-major n×n). With `u = f(z)`, differentiating `Jφ u = g(φ(z) − φ(0))` gives
    /// `Df = Jφ⁻¹ (J_g(y) Jφ − T)` with column `c` of `T` the second derivative `D²φ(z)[e_c, u]`.
    pub fn field_with_jacobian(
        &self,
        g: &ContractingNet,
        z: &[f64],
        f: &mut [f64],
        out: &mut [f64],
    ) {
        let n = self.n;
        let (p, jphi) = self.forward_with_jacobian(z);
        let mut y = [0.0; MAX_DIM];
        for c in 0..n {
            y[c] = p[c] - self.origin[c];
        }
        let (mut u, mut jg) = ([0.0; MAX_DIM], [0.0; MAX_DIM * MAX_DIM]);
        g.eval_with_jacobian(&y[..n], &mut u[..n], &mut jg[..n * n]);
        solve(n, &jphi, &mut u);
        let mut rhs = mat_mul(n, &jg, &jphi);
        for c in 0..n {
            let mut e = [0.0; MAX_DIM];
            e[c] = 1.0;
            let t = self.second_derivative(z, &e, &u);
            for r in 0..n {
                rhs[r * n + c] -= t[r];
            }
        }
        // Df = Jφ⁻¹ rhs, column by column.
        for c in 0..n {
            let mut col = [0.0; MAX_DIM];
            for r in 0..n {
                col[r] = rhs[r * n + c];
            }
            solve(n, &jphi, &mut col);
            for r in 0..n {
                out[r * n + c] = col[r];
            }
        }
        f[..n].copy_from_slice(&u[..n]);
    }

    /// `D²φ(z)[a, b]` by forward propagation through the layers:
    /// `D²(F∘G)[a, b] = D²F(G)[DG a, DG b] + DF(G) D²G[a, b]`, and for one layer
    /// `D²φ_k[a, b] = Σ_j tanh''(a_jᵀp + c_j) (a_jᵀa)(a_jᵀb) v_j` with `tanh'' = −2 tanh (1 − tanh²)`.
    fn second_derivative(&self, z: &[f64], a0: &Point, b0: &Point) -> Point {
        let n = self.n;
        let mut p = [0.0; MAX_DIM];
        p[..n].copy_from_slice(&z[..n]);
        let (mut a, mut b, mut s) = (*a0, *b0, [0.0; MAX_DIM]);
        for l in &self.layers {
            let (pin, ain, bin, sin) = (p, a, b, s);
            for j in 0..l.hidden {
                let w = l.a_row(j, n);
                let dot = |x: &Point| (0..n).map(|c| w[c] * x[c]).sum::<f64>();
                let t = tanh(l.c[j] + dot(&pin));
                let d1 = 1.0 - t * t;
                let d2 = -2.0 * t * d1;
                let (wa, wb, ws) = (dot(&ain), dot(&bin), dot(&sin));
                let v = l.v_row(j, n);
                for r in 0..n {
                    p[r] += v[r] * t;
                    a[r] += v[r] * d1 * wa;
                    b[r] += v[r] * d1 * wb;
                    s[r] += v[r] * (d1 * ws + d2 * wa * wb);
                }
            }
        }
        s
    }
}

/// tanh through one `exp`: libm's `tanh` goes through `expm1` for a last-bit-accurate result near 0 and
/// costs about twice as much, which is most of the warp fit's time. Here the error near 0 is a few ulps of
/// 1 (absolute), far below what matters for φ; the same function serves every use, so `φ(0) − φ(0)` still
/// cancels exactly.
#[inline(always)]
fn tanh(x: f64) -> f64 {
    if x.abs() > 20.0 {
        // tanh(20) = 1 − 8e-18: already 1 in f64 (and exp(2x) could overflow to ∞/∞).
        return x.signum();
    }
    let e = (2.0 * x).exp();
    (e - 1.0) / (e + 1.0)
}

/// The n×n identity as a [`Mat`].
pub fn identity(n: usize) -> Mat {
    let mut m = [0.0; MAX_DIM * MAX_DIM];
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

#[inline(always)]
fn mat_mul(n: usize, a: &Mat, b: &Mat) -> Mat {
    let mut out = [0.0; MAX_DIM * MAX_DIM];
    for r in 0..n {
        for c in 0..n {
            let mut acc = 0.0;
            for k in 0..n {
                acc += a[r * n + k] * b[k * n + c];
            }
            out[r * n + c] = acc;
        }
    }
    out
}

/// Solves `J x = rhs` in place by Gaussian elimination with partial pivoting. `Jφ` is certified
/// non-singular (its singular values are at least `Π(1 − Lip_k) > 0`), so no pivot vanishes.
fn solve(n: usize, jac: &Mat, rhs: &mut Point) {
    let mut m = *jac;
    for col in 0..n {
        let mut pivot = col;
        for r in col + 1..n {
            if m[r * n + col].abs() > m[pivot * n + col].abs() {
                pivot = r;
            }
        }
        if pivot != col {
            for c in 0..n {
                m.swap(col * n + c, pivot * n + c);
            }
            rhs.swap(col, pivot);
        }
        let d = m[col * n + col];
        for r in col + 1..n {
            let factor = m[r * n + col] / d;
            for c in col..n {
                m[r * n + c] -= factor * m[col * n + c];
            }
            rhs[r] -= factor * rhs[col];
        }
    }
    for col in (0..n).rev() {
        let mut acc = rhs[col];
        for c in col + 1..n {
            acc -= m[col * n + c] * rhs[c];
        }
        rhs[col] = acc / m[col * n + col];
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::test_support::central;

    /// Two layers in 2-D with spectral-norm products well below 1.
    pub(crate) fn example_warp() -> Warp {
        Warp::new(
            2,
            vec![
                WarpLayer {
                    hidden: 2,
                    a: vec![1.5, -0.7, 0.4, 2.0],
                    c: vec![0.3, -0.5],
                    v: vec![0.2, 0.1, -0.15, 0.12],
                },
                WarpLayer {
                    hidden: 3,
                    a: vec![-1.0, 0.8, 2.2, 0.3, 0.5, -1.4],
                    c: vec![0.1, 0.7, -0.2],
                    v: vec![0.1, -0.08, 0.05, 0.1, -0.07, 0.02],
                },
            ],
        )
        .unwrap()
    }

    pub(crate) fn example_net() -> ContractingNet {
        ContractingNet::new(
            2,
            2,
            vec![1.0, 0.2, -0.1, 0.8],
            vec![0.5, -0.3, 0.2, 0.9],
            vec![1.5, -0.7, 0.4, 2.0],
            vec![0.3, -0.5],
        )
        .unwrap()
    }

    #[test]
    fn fast_tanh_matches_libm() {
        for k in -4000..=4000 {
            let x = k as f64 * 0.01;
            assert!((tanh(x) - x.tanh()).abs() < 4.0 * f64::EPSILON, "{x}");
        }
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(800.0), 1.0);
        assert_eq!(tanh(-800.0), -1.0);
    }

    #[test]
    fn goal_is_an_equilibrium_exactly() {
        let (warp, net) = (example_warp(), example_net());
        let mut y = [1.0; 2];
        warp.map(&[0.0, 0.0], &mut y);
        assert_eq!(y, [0.0, 0.0]);
        let mut f = [1.0; 2];
        warp.field(&net, &[0.0, 0.0], &mut f);
        assert_eq!(f, [0.0, 0.0]);
    }

    #[test]
    fn jacobians_match_central_differences() {
        let (warp, net) = (example_warp(), example_net());
        for z in [[0.4, -0.8], [-1.3, 0.2], [2.5, 1.7]] {
            let (mut y, mut jphi) = ([0.0; 2], [0.0; 4]);
            warp.map_with_jacobian(&z, &mut y, &mut jphi);
            let fd = central(|z, out| warp.map(z, out), &z, 2);
            for k in 0..4 {
                assert!(
                    (fd[k] - jphi[k]).abs() < 1e-8,
                    "Jφ {k}: {} vs {}",
                    jphi[k],
                    fd[k]
                );
            }
            let (mut f, mut df) = ([0.0; 2], [0.0; 4]);
            warp.field_with_jacobian(&net, &z, &mut f, &mut df);
            let mut plain = [0.0; 2];
            warp.field(&net, &z, &mut plain);
            assert_eq!(f, plain);
            let fd = central(|z, out| warp.field(&net, z, out), &z, 2);
            for k in 0..4 {
                assert!(
                    (fd[k] - df[k]).abs() < 1e-7,
                    "Df {k}: {} vs {}",
                    df[k],
                    fd[k]
                );
            }
        }
    }

    /// A warp and a network in `n`-D (up to [`MAX_DIM`]) with seeded small layers.
    fn warp_and_net(n: usize) -> (Warp, ContractingNet) {
        let wave = |i: usize, k: usize, s: f64| s * ((i * 7 + k * 13) as f64 * 0.37).sin();
        let layers = (0..3)
            .map(|k| WarpLayer {
                hidden: 4,
                a: (0..4 * n).map(|i| wave(i, k, 0.8)).collect(),
                c: (0..4).map(|i| wave(i, k + 5, 0.5)).collect(),
                v: (0..4 * n).map(|i| wave(i + 3, k, 0.06)).collect(),
            })
            .collect();
        let h = 3;
        let k = (0..n * n)
            .map(|i| {
                if i % (n + 1) == 0 {
                    1.5
                } else {
                    wave(i, 9, 0.1)
                }
            })
            .collect();
        let net = ContractingNet::new(
            n,
            h,
            k,
            (0..h * n).map(|i| wave(i, 2, 0.4)).collect(),
            (0..h * n).map(|i| wave(i, 4, 0.9)).collect(),
            (0..h).map(|i| wave(i, 6, 0.5)).collect(),
        )
        .unwrap();
        (Warp::new(n, layers).unwrap(), net)
    }

    #[test]
    fn n_dimensional_jacobians_match_central_differences() {
        for n in [4, 7, MAX_DIM] {
            let (warp, net) = warp_and_net(n);
            let z: Vec<f64> = (0..n).map(|c| 0.3 * c as f64 - 0.8).collect();
            let mut f0 = [1.0; MAX_DIM];
            warp.field(&net, &[0.0; MAX_DIM][..n], &mut f0[..n]);
            assert!(f0[..n].iter().all(|&x| x == 0.0), "{n}-D: {f0:?}");
            let (mut y, mut jphi) = ([0.0; MAX_DIM], [0.0; MAX_DIM * MAX_DIM]);
            warp.map_with_jacobian(&z, &mut y[..n], &mut jphi[..n * n]);
            let fd = central(|z, out| warp.map(z, out), &z, n);
            for k in 0..n * n {
                assert!((fd[k] - jphi[k]).abs() < 1e-8, "{n}-D Jφ {k}");
            }
            let (mut f, mut df) = ([0.0; MAX_DIM], [0.0; MAX_DIM * MAX_DIM]);
            warp.field_with_jacobian(&net, &z, &mut f[..n], &mut df[..n * n]);
            let fd = central(|z, out| warp.field(&net, z, out), &z, n);
            for k in 0..n * n {
                assert!(
                    (fd[k] - df[k]).abs() < 1e-7,
                    "{n}-D Df {k}: {} vs {}",
                    df[k],
                    fd[k]
                );
            }
            // The paper's network alone (`--model paper`) in n-D.
            let (mut g, mut jg) = ([0.0; MAX_DIM], [0.0; MAX_DIM * MAX_DIM]);
            net.eval_with_jacobian(&z, &mut g[..n], &mut jg[..n * n]);
            let fd = central(|z, out| net.eval(z, out), &z, n);
            for k in 0..n * n {
                assert!((fd[k] - jg[k]).abs() < 1e-8, "{n}-D J_g {k}");
            }
        }
    }

    #[test]
    fn field_solves_the_pulled_back_equation() {
        // Jφ(z) f(z) must equal g(φ(z) − φ(0)).
        let (warp, net) = (example_warp(), example_net());
        let z = [0.7, -0.3];
        let (mut y, mut jphi, mut f, mut gy) = ([0.0; 2], [0.0; 4], [0.0; 2], [0.0; 2]);
        warp.map_with_jacobian(&z, &mut y, &mut jphi);
        warp.field(&net, &z, &mut f);
        net.eval(&y, &mut gy);
        for r in 0..2 {
            let lhs = jphi[r * 2] * f[0] + jphi[r * 2 + 1] * f[1];
            assert!((lhs - gy[r]).abs() < 1e-14, "{lhs} vs {}", gy[r]);
        }
    }

    #[test]
    fn no_layers_is_the_identity_and_bad_shapes_are_refused() {
        let warp = Warp::new(3, vec![]).unwrap();
        let mut y = [0.0; 3];
        warp.map(&[0.1, 0.2, 0.3], &mut y);
        assert_eq!(y, [0.1, 0.2, 0.3]);
        assert!(Warp::new(MAX_DIM + 1, vec![]).is_err());
        let bad = WarpLayer {
            hidden: 2,
            a: vec![1.0; 3],
            c: vec![0.0; 2],
            v: vec![0.0; 4],
        };
        assert!(matches!(
            Warp::new(2, vec![bad]).unwrap_err(),
            WarpError::Shape(_)
        ));
        let json = serde_json::to_string(&example_warp()).unwrap();
        assert!(!json.contains("origin"), "{json}");
        assert_eq!(serde_json::from_str::<Warp>(&json).unwrap(), example_warp());
    }
}
