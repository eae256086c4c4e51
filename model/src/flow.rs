//! [`ShearFlow`]: the diffeomorphism `φ` of the default model family (`docs/learning.md`, "Flow model").
//!
//! `φ = φ_L ∘ … ∘ φ_1` with *ridge shears* `φ_k(z) = z + V_k t_k(a_kᵀz)`: the point moves along the
//! directions `V_k` (n − 1 columns orthogonal to `a_k`) by amounts `t_k` (cubic splines, [`crate::spline`])
//! that depend only on its coordinate along `a_k`. Since `a_kᵀV_k = 0`, `a_kᵀφ_k(z) = a_kᵀz`, so the layer
//! is inverted exactly by `z = y − V_k t_k(a_kᵀy)`, whatever the splines are: every layer, and so `φ`, is a
//! global diffeomorphism of Rⁿ. Its Jacobian `I + w aᵀ` (with `w = V t'(aᵀz)`) is bounded with its inverse
//! `I − w aᵀ/(1 + aᵀw)` by the splines' slope bounds; `certificate::flow_bounds` checks all of this
//! from the stored numbers, without assuming the stored directions are exactly orthogonal.
//!
//! The model is `y = φ(z) − φ(0)`, `ẏ = g(y)`, i.e. `f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0))`. Evaluating `f` costs
//! one pass through the layers (a dot product and a spline piece each) and one Sherman–Morrison solve per
//! layer on the way back: no transcendental functions and no allocation.

use crate::net::ContractingNet;
use crate::spline::{Knots, Local, Pieces};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use formats::MAX_DIM;
/// Largest number of layers (the per-layer slopes of one evaluation live on the stack).
pub const MAX_LAYERS: usize = 32;

type Vec3 = [f64; MAX_DIM];

/// Why a flow's parameters were rejected (on construction and when read from a file).
#[derive(Debug, Error, PartialEq)]
pub enum FlowError {
    /// The dimension, knot grid, layer count or a layer's shape is not what a flow needs.
    #[error("flow dimensions are inconsistent: {0}")]
    Shape(String),
    /// A layer holds a NaN or infinite number.
    #[error("flow layer {layer} has a non-finite parameter")]
    NonFinite {
        /// Index of the layer.
        layer: usize,
    },
}

/// One ridge shear `z ↦ z + Σ_j v_j t_j(aᵀz)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShearLayer {
    /// The ridge direction `a` (length n).
    pub direction: Vec<f64>,
    /// The shear directions `v_j` (n − 1 of them, each of length n), orthogonal to `a`.
    pub shears: Vec<Vec<f64>>,
    /// The spline coefficients of `t_j`, one row per shear direction.
    pub profiles: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FlowParams {
    n: usize,
    knots: Knots,
    layers: Vec<ShearLayer>,
}

/// The composition of ridge shears, with `φ(0)` cached so that `y = φ(z) − φ(0)` is exactly 0 at the goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FlowParams", into = "FlowParams")]
pub struct ShearFlow {
    n: usize,
    knots: Knots,
    layers: Vec<ShearLayer>,
    /// Packed copies for the hot loop: directions, shear vectors (n − 1 per layer), coefficients (spline
    /// `k·(n−1) + j` is profile j of layer k) and the same splines in power form.
    dirs: Vec<Vec3>,
    vecs: Vec<[Vec3; MAX_DIM - 1]>,
    coef: Vec<f64>,
    pieces: Pieces,
    /// `a_k / step`: the ridge coordinate in knot units, `q = (a_k/step)ᵀp − lo/step`.
    qdirs: Vec<Vec3>,
    origin: Vec3,
}

impl TryFrom<FlowParams> for ShearFlow {
    type Error = FlowError;
    fn try_from(p: FlowParams) -> Result<Self, FlowError> {
        ShearFlow::new(p.n, p.knots, p.layers)
    }
}

impl From<ShearFlow> for FlowParams {
    fn from(f: ShearFlow) -> Self {
        FlowParams {
            n: f.n,
            knots: f.knots,
            layers: f.layers,
        }
    }
}

/// What one layer did to a point: the spline pieces and the Jacobian's rank-one part `w`.
#[derive(Debug, Clone, Copy)]
pub struct LayerTrace {
    /// The four B-splines at the point's ridge coordinate.
    pub local: Local,
    /// `w = Σ_j v_j t_j'(s)`: the layer's Jacobian is `I + w aᵀ`.
    pub w: Vec3,
}

impl ShearFlow {
    /// A flow of `layers` on the knot grid `knots` in dimension `n` (2 or 3), checked for shape and finite
    /// parameters.
    pub fn new(n: usize, knots: Knots, layers: Vec<ShearLayer>) -> Result<Self, FlowError> {
        if !(2..=MAX_DIM).contains(&n) {
            return Err(FlowError::Shape(format!(
                "state dimension {n}; a flow supports 2..={MAX_DIM}"
            )));
        }
        if !knots.is_valid() {
            return Err(FlowError::Shape(format!("invalid knot grid {knots:?}")));
        }
        if layers.len() > MAX_LAYERS {
            return Err(FlowError::Shape(format!(
                "{} layers; at most {MAX_LAYERS}",
                layers.len()
            )));
        }
        let c = knots.coefficients();
        let mut dirs = Vec::with_capacity(layers.len());
        let mut vecs = Vec::with_capacity(layers.len());
        let mut coef = Vec::with_capacity(layers.len() * (n - 1) * c);
        for (k, l) in layers.iter().enumerate() {
            let shape_ok = l.direction.len() == n
                && l.shears.len() == n - 1
                && l.shears.iter().all(|v| v.len() == n)
                && l.profiles.len() == n - 1
                && l.profiles.iter().all(|p| p.len() == c);
            if !shape_ok {
                return Err(FlowError::Shape(format!(
                    "layer {k}: expected a direction of {n}, {} shear vectors of {n} and {} profiles of {c} coefficients",
                    n - 1,
                    n - 1
                )));
            }
            let all = l
                .direction
                .iter()
                .chain(l.shears.iter().flatten())
                .chain(l.profiles.iter().flatten());
            if all.clone().any(|x| !x.is_finite()) {
                return Err(FlowError::NonFinite { layer: k });
            }
            let mut a = [0.0; MAX_DIM];
            a[..n].copy_from_slice(&l.direction);
            let mut v = [[0.0; MAX_DIM]; MAX_DIM - 1];
            for (j, s) in l.shears.iter().enumerate() {
                v[j][..n].copy_from_slice(s);
            }
            dirs.push(a);
            vecs.push(v);
            for p in &l.profiles {
                coef.extend_from_slice(p);
            }
        }
        let pieces = Pieces::new(&knots, coef.chunks_exact(c));
        let qdirs = dirs.iter().map(|a| a.map(|x| x / knots.step)).collect();
        let mut flow = ShearFlow {
            n,
            knots,
            layers,
            dirs,
            vecs,
            coef,
            pieces,
            qdirs,
            origin: [0.0; MAX_DIM],
        };
        flow.origin = flow.forward(&[0.0; MAX_DIM]);
        Ok(flow)
    }

    /// Deterministic, well-spread ridge directions and shear directions exactly orthogonal to them for
    /// `layers` layers: golden-angle steps of the direction's angle in 2-D, a Fibonacci lattice on the half
    /// sphere in 3-D.
    pub fn default_directions(n: usize, layers: usize) -> Vec<(Vec<f64>, Vec<Vec<f64>>)> {
        Self::directions(n, layers, 0.0)
    }

    /// [`ShearFlow::default_directions`] turned by `offset` radians about the vertical (3-D) or the
    /// origin (2-D): another set as well spread.
    pub fn directions(n: usize, layers: usize, offset: f64) -> Vec<(Vec<f64>, Vec<Vec<f64>>)> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..layers)
            .map(|k| {
                let turn = golden * k as f64 + offset;
                if n == 2 {
                    let (s, c) = turn.sin_cos();
                    // (c, s)·(−s, c) = −cs + sc is exactly 0 for any floats c, s.
                    (vec![c, s], vec![vec![-s, c]])
                } else {
                    let h = 1.0 - (k as f64 + 0.5) / layers as f64;
                    let r = (1.0 - h * h).sqrt();
                    let (s, c) = turn.sin_cos();
                    let a = [r * c, r * s, h];
                    let (v1, v2) = exact_complement(&a);
                    (a.to_vec(), vec![v1.to_vec(), v2.to_vec()])
                }
            })
            .collect()
    }

    /// The state dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// The knot grid shared by every profile.
    pub fn knots(&self) -> Knots {
        self.knots
    }
    /// The layers, first applied first.
    pub fn layers(&self) -> &[ShearLayer] {
        &self.layers
    }
    /// `φ(0)`, subtracted so that the goal maps to 0.
    pub fn origin(&self) -> &[f64] {
        &self.origin[..self.n]
    }

    /// Coefficients of profile `j` of layer `k`.
    #[inline(always)]
    pub fn profile(&self, k: usize, j: usize) -> &[f64] {
        let c = self.knots.coefficients();
        let at = (k * (self.n - 1) + j) * c;
        &self.coef[at..at + c]
    }
    /// The ridge direction `a_k` of layer `k` (unused coordinates 0).
    pub fn direction(&self, k: usize) -> &Vec3 {
        &self.dirs[k]
    }
    /// Shear direction `v_j` of layer `k` (unused coordinates 0).
    pub fn shear(&self, k: usize, j: usize) -> &Vec3 {
        &self.vecs[k][j]
    }

    /// `φ(z)` (not shifted).
    pub fn forward(&self, z: &[f64]) -> Vec3 {
        let mut p = [0.0; MAX_DIM];
        p[..self.n].copy_from_slice(&z[..self.n]);
        match self.n {
            2 => self.shift_n::<2>(p, 1.0),
            _ => self.shift_n::<3>(p, 1.0),
        }
    }

    /// Applies the layers forwards (`sign` 1) or, in reverse order, their inverses (`sign` −1).
    #[inline(always)]
    fn shift_n<const N: usize>(&self, mut p: Vec3, sign: f64) -> Vec3 {
        if sign > 0.0 {
            (0..self.layers.len()).for_each(|k| self.shear_step::<N>(k, &mut p, sign));
        } else {
            (0..self.layers.len())
                .rev()
                .for_each(|k| self.shear_step::<N>(k, &mut p, sign));
        }
        p
    }

    /// Layer k's profiles at p: the knot position `q = (a_k/step)ᵀp − lo/step` and, per shear j, `t_j`
    /// and `dt_j/dq`. Every evaluation of φ and of f goes through here, so the same point is always
    /// mapped with the same rounding (and `φ(0) − φ(0)` is exactly 0 in `f`).
    #[inline(always)]
    fn profiles_at<const N: usize>(&self, k: usize, p: &Vec3) -> (f64, [(f64, f64); MAX_DIM - 1]) {
        let a = &self.qdirs[k];
        let mut q = -self.pieces.offset();
        for c in 0..N {
            q += a[c] * p[c];
        }
        let mut out = [(0.0, 0.0); MAX_DIM - 1];
        for (j, o) in out.iter_mut().enumerate().take(N - 1) {
            *o = self.pieces.value_and_slope_in_knots(k * (N - 1) + j, q);
        }
        (q, out)
    }

    /// `p ← p + sign · V_k t_k(a_kᵀp)`: layer k (sign 1) or its inverse (sign −1).
    #[inline(always)]
    fn shear_step<const N: usize>(&self, k: usize, p: &mut Vec3, sign: f64) {
        let (_, profiles) = self.profiles_at::<N>(k, p);
        for (j, &(t, _)) in profiles.iter().enumerate().take(N - 1) {
            let v = &self.vecs[k][j];
            for c in 0..N {
                p[c] += sign * v[c] * t;
            }
        }
    }

    /// `φ(p)` (sign 1) or `φ⁻¹(p)` (sign −1) of many unshifted points in place, four at a time: each
    /// point is a chain of dependent steps, and four independent chains keep the core busy.
    pub fn shift_many(&self, points: &mut [Vec3], sign: f64) {
        match self.n {
            2 => self.shift_many_n::<2>(points, sign),
            _ => self.shift_many_n::<3>(points, sign),
        }
    }

    fn shift_many_n<const N: usize>(&self, points: &mut [Vec3], sign: f64) {
        let layers = self.layers.len();
        let mut chunks = points.chunks_exact_mut(4);
        for chunk in &mut chunks {
            for i in 0..layers {
                let k = if sign > 0.0 { i } else { layers - 1 - i };
                for p in chunk.iter_mut() {
                    self.shear_step::<N>(k, p, sign);
                }
            }
        }
        for p in chunks.into_remainder() {
            *p = self.shift_n::<N>(*p, sign);
        }
    }

    /// Layer `k` (forwards, sign 1, or its inverse, sign −1) in place; returns its spline pieces (for the
    /// fit's derivatives) and the rank-one part `w = V t'(s)` of its Jacobian `I + w aᵀ` at the input.
    fn apply(&self, k: usize, p: &mut Vec3, sign: f64) -> (Local, Vec3) {
        match self.n {
            2 => self.apply_n::<2>(k, p, sign),
            _ => self.apply_n::<3>(k, p, sign),
        }
    }

    fn apply_n<const N: usize>(&self, k: usize, p: &mut Vec3, sign: f64) -> (Local, Vec3) {
        let step = self.knots.step;
        let (q, profiles) = self.profiles_at::<N>(k, p);
        let local = self.knots.locate(self.knots.lo + q * step);
        let mut w = [0.0; MAX_DIM];
        for (j, &(t, dq)) in profiles.iter().enumerate().take(N - 1) {
            let v = &self.vecs[k][j];
            for c in 0..N {
                p[c] += sign * v[c] * t;
                w[c] += v[c] * dq / step;
            }
        }
        (local, w)
    }

    /// `y = φ(z) − φ(0)`; `y` has length n.
    pub fn map(&self, z: &[f64], y: &mut [f64]) {
        let p = self.forward(z);
        for c in 0..self.n {
            y[c] = p[c] - self.origin[c];
        }
    }

    /// `z = φ⁻¹(y + φ(0))`, layer by layer backwards (`z = y − V t(aᵀy)` per layer). Exact for
    /// directions orthogonal to their shears, which [`ShearFlow::default_directions`] makes to round-off.
    pub fn unmap(&self, y: &[f64], z: &mut [f64]) {
        let n = self.n;
        let mut q = [0.0; MAX_DIM];
        for c in 0..n {
            q[c] = y[c] + self.origin[c];
        }
        let q = self.inverse_abs(q);
        z[..n].copy_from_slice(&q[..n]);
    }

    /// `φ⁻¹(q)` for an unshifted point `q`.
    pub fn inverse_abs(&self, q: Vec3) -> Vec3 {
        match self.n {
            2 => self.shift_n::<2>(q, -1.0),
            _ => self.shift_n::<3>(q, -1.0),
        }
    }

    /// `φ(z)` (unshifted) with what each layer did, for the fit's derivatives.
    pub fn forward_trace(&self, z: &Vec3, trace: &mut Vec<LayerTrace>) -> Vec3 {
        trace.clear();
        let mut p = *z;
        for k in 0..self.layers.len() {
            let (local, w) = self.apply(k, &mut p, 1.0);
            trace.push(LayerTrace { local, w });
        }
        p
    }

    /// `φ⁻¹(q)` (unshifted) with what each inverse layer did; `trace[k]` is layer k's inverse, evaluated at
    /// the point after undoing layers `L−1 … k+1` (its `w` is `V_k t_k'` there).
    pub fn inverse_trace(&self, q: &Vec3, trace: &mut Vec<LayerTrace>) -> Vec3 {
        let layers = self.layers.len();
        trace.clear();
        trace.resize(
            layers,
            LayerTrace {
                local: self.knots.locate(0.0),
                w: [0.0; MAX_DIM],
            },
        );
        let mut q = *q;
        for k in (0..layers).rev() {
            let (local, w) = self.apply(k, &mut q, -1.0);
            trace[k] = LayerTrace { local, w };
        }
        q
    }

    /// `out = f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0))`.
    #[inline]
    pub fn field(&self, g: &ContractingNet, z: &[f64], out: &mut [f64]) {
        match self.n {
            2 => self.field_n::<2>(g, z, out),
            _ => self.field_n::<3>(g, z, out),
        }
    }

    fn field_n<const N: usize>(&self, g: &ContractingNet, z: &[f64], out: &mut [f64]) {
        // One pass forward: the point and Jφ = Π (I + w aᵀ) (rank-one updates, no storage per layer),
        // then one n×n solve; Jφ's determinant is 1 for orthogonal shears, and never small (certified).
        let mut p = [0.0; N];
        p.copy_from_slice(&z[..N]);
        let mut jac = [[0.0; N]; N];
        for (r, row) in jac.iter_mut().enumerate() {
            row[r] = 1.0;
        }
        for k in 0..self.layers.len() {
            // In knot units: q = (a/step)ᵀp − lo/step and w = V t'(q) per unit of q, so that the rank-one
            // update uses a/step as well (Jφ gains w (a/step)ᵀ, the same as (V t'(s)) aᵀ).
            let a = &self.qdirs[k];
            let (_, profiles) = self.profiles_at::<N>(k, &p_full(&p));
            let mut w = [0.0; N];
            for (j, &(t, d)) in profiles.iter().enumerate().take(N - 1) {
                let v = &self.vecs[k][j];
                for c in 0..N {
                    p[c] += v[c] * t;
                    w[c] += v[c] * d;
                }
            }
            let mut aj = [0.0; N];
            for r in 0..N {
                for c in 0..N {
                    aj[c] += a[r] * jac[r][c];
                }
            }
            for r in 0..N {
                for c in 0..N {
                    jac[r][c] += w[r] * aj[c];
                }
            }
        }
        let mut y = [0.0; N];
        for c in 0..N {
            y[c] = p[c] - self.origin[c];
        }
        let mut u = [0.0; N];
        g.eval(&y, &mut u);
        out[..N].copy_from_slice(&solve_small(&jac, &u));
    }

    /// `y = φ(z) − φ(0)` and `Jφ(z)` (row-major n×n).
    pub fn map_with_jacobian(&self, z: &[f64], y: &mut [f64], jac: &mut [f64]) {
        let n = self.n;
        let mut p = [0.0; MAX_DIM];
        p[..n].copy_from_slice(&z[..n]);
        let mut j = identity(n);
        for k in 0..self.layers.len() {
            let (_, w) = self.apply(k, &mut p, 1.0);
            rank_one_left(n, &w, &self.dirs[k], &mut j);
        }
        for c in 0..n {
            y[c] = p[c] - self.origin[c];
        }
        jac[..n * n].copy_from_slice(&j[..n * n]);
    }

    /// `f(z)` and `Df(z)` (row-major n×n). With `u = f(z)`, differentiating `Jφ u = g(φ(z) − φ(0))` gives
    /// `Df = Jφ⁻¹ (J_g(y) Jφ − T)` with column c of `T` the second derivative `D²φ(z)[e_c, u]`. For one
    /// layer `D²φ_k[α, β] = Σ_j v_j t_j''(s)(aᵀα)(aᵀβ)`; through the layers
    /// `D²(F∘G)[α, β] = D²F[DG α, DG β] + DF D²G[α, β]`.
    pub fn field_with_jacobian(
        &self,
        g: &ContractingNet,
        z: &[f64],
        f: &mut [f64],
        out: &mut [f64],
    ) {
        let n = self.n;
        let mut u = [0.0; MAX_DIM];
        self.field(g, z, &mut u);
        let mut y = [0.0; MAX_DIM];
        let mut jphi = [0.0; MAX_DIM * MAX_DIM];
        self.map_with_jacobian(z, &mut y, &mut jphi);
        let mut jg = [0.0; MAX_DIM * MAX_DIM];
        let mut gy = [0.0; MAX_DIM];
        g.eval_with_jacobian(&y[..n], &mut gy[..n], &mut jg[..n * n]);
        // Forward propagation of the point, the images of e_c and of u, and D²φ[e_c, u].
        let mut p = [0.0; MAX_DIM];
        p[..n].copy_from_slice(&z[..n]);
        let mut e = identity(n); // column c = Dφ_{<k}[e_c]
        let mut b = u; // Dφ_{<k}[u]
        let mut sec = [0.0; MAX_DIM * MAX_DIM]; // column c = D²φ_{<k}[e_c, u]
        for k in 0..self.layers.len() {
            let a = self.dirs[k];
            let dot = |x: &[f64]| (0..n).map(|c| a[c] * x[c]).sum::<f64>();
            let s = dot(&p);
            let local = self.knots.locate(s);
            let ab = dot(&b);
            let mut ae = [0.0; MAX_DIM];
            let mut asec = [0.0; MAX_DIM];
            for c in 0..n {
                ae[c] = (0..n).map(|r| a[r] * e[r * n + c]).sum();
                asec[c] = (0..n).map(|r| a[r] * sec[r * n + c]).sum();
            }
            for j in 0..n - 1 {
                let (t, d, dd) = local.eval(self.profile(k, j));
                let v = self.vecs[k][j];
                for r in 0..n {
                    p[r] += v[r] * t;
                    b[r] += v[r] * d * ab;
                    for c in 0..n {
                        e[r * n + c] += v[r] * d * ae[c];
                        sec[r * n + c] += v[r] * (d * asec[c] + dd * ae[c] * ab);
                    }
                }
            }
        }
        let mut rhs = mat_mul(n, &jg, &jphi);
        for i in 0..n * n {
            rhs[i] -= sec[i];
        }
        // Df = Jφ⁻¹ rhs, column by column (Jφ is certified non-singular).
        for c in 0..n {
            let mut col = [0.0; MAX_DIM];
            for r in 0..n {
                col[r] = rhs[r * n + c];
            }
            let x = solve(n, &jphi, col);
            for r in 0..n {
                out[r * n + c] = x[r];
            }
        }
        f[..n].copy_from_slice(&u[..n]);
    }
}

/// An N-point as a [`Vec3`] (zero-padded).
#[inline(always)]
fn p_full<const N: usize>(p: &[f64; N]) -> Vec3 {
    let mut out = [0.0; MAX_DIM];
    out[..N].copy_from_slice(p);
    out
}

/// `J x = b` for n = 2, 3 by the adjugate (Cramer's rule): one division.
#[inline(always)]
fn solve_small<const N: usize>(j: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
    let mut x = [0.0; N];
    if N == 2 {
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        x[0] = (j[1][1] * b[0] - j[0][1] * b[1]) / det;
        x[1] = (j[0][0] * b[1] - j[1][0] * b[0]) / det;
    } else {
        let c00 = j[1][1] * j[2][2] - j[1][2] * j[2][1];
        let c01 = j[1][2] * j[2][0] - j[1][0] * j[2][2];
        let c02 = j[1][0] * j[2][1] - j[1][1] * j[2][0];
        let det = j[0][0] * c00 + j[0][1] * c01 + j[0][2] * c02;
        let inv = 1.0 / det;
        let adj = [
            [
                c00,
                j[0][2] * j[2][1] - j[0][1] * j[2][2],
                j[0][1] * j[1][2] - j[0][2] * j[1][1],
            ],
            [
                c01,
                j[0][0] * j[2][2] - j[0][2] * j[2][0],
                j[0][2] * j[1][0] - j[0][0] * j[1][2],
            ],
            [
                c02,
                j[0][1] * j[2][0] - j[0][0] * j[2][1],
                j[0][0] * j[1][1] - j[0][1] * j[1][0],
            ],
        ];
        for r in 0..3 {
            x[r] = (adj[r][0] * b[0] + adj[r][1] * b[1] + adj[r][2] * b[2]) * inv;
        }
    }
    x
}

/// Two shear directions orthogonal to the unit vector `a` *exactly*, in real arithmetic on the stored
/// numbers: with m the largest coordinate of a and p, q the others, `v₁ = a_m e_p − a_p e_m` and
/// `v₂ = a_m e_q − a_q e_m` (`aᵀv = a_p a_m − a_m a_p = 0`). They span a's complement (|v| ≥ 1/√3) and
/// need not be unit or orthogonal to each other: the splines carry the amounts.
fn exact_complement(a: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    let m = (0..3)
        .max_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
        .unwrap_or(0);
    let (p, q) = ((m + 1) % 3, (m + 2) % 3);
    let mut v1 = [0.0; 3];
    v1[p] = a[m];
    v1[m] = -a[p];
    let mut v2 = [0.0; 3];
    v2[q] = a[m];
    v2[m] = -a[q];
    (v1, v2)
}

fn identity(n: usize) -> [f64; MAX_DIM * MAX_DIM] {
    let mut m = [0.0; MAX_DIM * MAX_DIM];
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

/// `m ← (I + w aᵀ) m`.
fn rank_one_left(n: usize, w: &Vec3, a: &Vec3, m: &mut [f64; MAX_DIM * MAX_DIM]) {
    let mut am = [0.0; MAX_DIM];
    for c in 0..n {
        am[c] = (0..n).map(|r| a[r] * m[r * n + c]).sum();
    }
    for r in 0..n {
        for c in 0..n {
            m[r * n + c] += w[r] * am[c];
        }
    }
}

fn mat_mul(n: usize, a: &[f64], b: &[f64]) -> [f64; MAX_DIM * MAX_DIM] {
    let mut out = [0.0; MAX_DIM * MAX_DIM];
    for r in 0..n {
        for c in 0..n {
            out[r * n + c] = (0..n).map(|k| a[r * n + k] * b[k * n + c]).sum();
        }
    }
    out
}

/// Solves `J x = rhs` by Gaussian elimination with partial pivoting.
fn solve(n: usize, jac: &[f64; MAX_DIM * MAX_DIM], mut rhs: Vec3) -> Vec3 {
    let mut m = *jac;
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| m[i * n + col].abs().total_cmp(&m[j * n + col].abs()))
            .unwrap_or(col);
        if pivot != col {
            for c in 0..n {
                m.swap(col * n + c, pivot * n + c);
            }
            rhs.swap(col, pivot);
        }
        for r in col + 1..n {
            let factor = m[r * n + col] / m[col * n + col];
            for c in col..n {
                m[r * n + c] -= factor * m[col * n + c];
            }
            rhs[r] -= factor * rhs[col];
        }
    }
    for col in (0..n).rev() {
        let acc: f64 = rhs[col] - (col + 1..n).map(|c| m[col * n + c] * rhs[c]).sum::<f64>();
        rhs[col] = acc / m[col * n + col];
    }
    rhs
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::test_support::central;

    /// A flow of `layers` layers on the default directions with seeded wavy profiles.
    pub(crate) fn example_flow(n: usize, layers: usize) -> ShearFlow {
        let knots = Knots::symmetric(1.2, 6);
        let c = knots.coefficients();
        let layers = ShearFlow::default_directions(n, layers)
            .into_iter()
            .enumerate()
            .map(|(k, (direction, shears))| ShearLayer {
                direction,
                profiles: (0..n - 1)
                    .map(|j| {
                        (0..c)
                            .map(|i| 0.15 * ((i * 7 + k * 3 + j * 5) as f64 * 0.9).sin())
                            .collect()
                    })
                    .collect(),
                shears,
            })
            .collect();
        ShearFlow::new(n, knots, layers).unwrap()
    }

    pub(crate) fn example_latent(n: usize) -> ContractingNet {
        let k = if n == 2 {
            vec![1.2, 0.4, -0.3, 0.9]
        } else {
            vec![1.2, 0.4, 0.0, -0.3, 0.9, 0.1, 0.0, -0.2, 1.1]
        };
        ContractingNet::linear(n, k).unwrap()
    }

    #[test]
    fn goal_is_an_equilibrium_exactly() {
        for n in [2, 3] {
            let (flow, g) = (example_flow(n, 5), example_latent(n));
            let mut f = [1.0; 3];
            flow.field(&g, &[0.0; 3][..n], &mut f[..n]);
            assert!(f[..n].iter().all(|&x| x == 0.0), "{f:?}");
        }
    }

    #[test]
    fn inverse_undoes_the_map() {
        for n in [2, 3] {
            let flow = example_flow(n, 7);
            for z in [[0.3, -0.7, 0.2], [2.5, 1.1, -3.0], [-0.01, 0.02, 0.5]] {
                let (mut y, mut back) = ([0.0; 3], [0.0; 3]);
                flow.map(&z[..n], &mut y[..n]);
                flow.unmap(&y[..n], &mut back[..n]);
                for c in 0..n {
                    assert!((back[c] - z[c]).abs() < 1e-13, "{back:?} vs {z:?}");
                }
            }
        }
    }

    #[test]
    fn jacobians_match_central_differences_inside_and_outside_the_grid() {
        for n in [2, 3] {
            let (flow, g) = (example_flow(n, 6), example_latent(n));
            for z in [[0.4, -0.8, 0.3], [-1.3, 0.2, 0.9], [4.5, 1.7, -2.2]] {
                let z = &z[..n];
                let (mut y, mut jphi) = ([0.0; 3], [0.0; 9]);
                flow.map_with_jacobian(z, &mut y[..n], &mut jphi[..n * n]);
                let fd = central(|z, out| flow.map(z, out), z, n);
                for k in 0..n * n {
                    assert!(
                        (fd[k] - jphi[k]).abs() < 1e-7,
                        "Jφ {k}: {} vs {}",
                        jphi[k],
                        fd[k]
                    );
                }
                let (mut f, mut df) = ([0.0; 3], [0.0; 9]);
                flow.field_with_jacobian(&g, z, &mut f[..n], &mut df[..n * n]);
                let mut plain = [0.0; 3];
                flow.field(&g, z, &mut plain[..n]);
                assert_eq!(f, plain);
                let fd = central(|z, out| flow.field(&g, z, out), z, n);
                for k in 0..n * n {
                    assert!(
                        (fd[k] - df[k]).abs() < 1e-6,
                        "Df {k}: {} vs {}",
                        df[k],
                        fd[k]
                    );
                }
            }
        }
    }

    #[test]
    fn field_solves_the_pulled_back_equation() {
        for n in [2, 3] {
            let (flow, g) = (example_flow(n, 6), example_latent(n));
            let z = [0.7, -0.3, 0.4];
            let (mut y, mut jphi, mut f, mut gy) = ([0.0; 3], [0.0; 9], [0.0; 3], [0.0; 3]);
            flow.map_with_jacobian(&z[..n], &mut y[..n], &mut jphi[..n * n]);
            flow.field(&g, &z[..n], &mut f[..n]);
            g.eval(&y[..n], &mut gy[..n]);
            for r in 0..n {
                let lhs: f64 = (0..n).map(|c| jphi[r * n + c] * f[c]).sum();
                assert!((lhs - gy[r]).abs() < 1e-13, "{lhs} vs {}", gy[r]);
            }
        }
    }

    #[test]
    fn directions_are_unit_and_orthogonal_to_independent_shears() {
        for n in [2, 3] {
            for (a, v) in ShearFlow::default_directions(n, 20) {
                let norm: f64 = a.iter().map(|x| x * x).sum();
                assert!((norm - 1.0).abs() < 1e-15);
                for vj in &v {
                    assert_eq!(a.iter().zip(vj).map(|(x, y)| x * y).sum::<f64>(), 0.0);
                    assert!(vj.iter().map(|x| x * x).sum::<f64>() >= 1.0 / 3.0 - 1e-15);
                }
                if n == 3 {
                    let c = [
                        v[0][1] * v[1][2] - v[0][2] * v[1][1],
                        v[0][2] * v[1][0] - v[0][0] * v[1][2],
                        v[0][0] * v[1][1] - v[0][1] * v[1][0],
                    ];
                    assert!(c.iter().map(|x| x * x).sum::<f64>() > 0.1, "independent");
                }
            }
        }
    }

    #[test]
    fn serde_round_trips_and_validates_shapes() {
        let flow = example_flow(3, 4);
        let json = serde_json::to_string(&flow).unwrap();
        assert!(
            !json.contains("origin") && !json.contains("coef\""),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<ShearFlow>(&json).unwrap(), flow);
        let mut layers = flow.layers().to_vec();
        layers[1].profiles[0].pop();
        assert!(matches!(
            ShearFlow::new(3, flow.knots(), layers).unwrap_err(),
            FlowError::Shape(_)
        ));
        let mut layers = flow.layers().to_vec();
        layers[2].shears[1][0] = f64::NAN;
        assert_eq!(
            ShearFlow::new(3, flow.knots(), layers).unwrap_err(),
            FlowError::NonFinite { layer: 2 }
        );
    }
}
