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
//! one pass through the layers (a dot product and n − 1 spline pieces each) and a solve: Cramer's rule on
//! the accumulated Jacobian in 2-D and 3-D, one Sherman–Morrison step per layer on the way back from 4-D
//! on (n = 2 ..= [`MAX_DIM`]): no transcendental functions and no allocation.

use crate::net::ContractingNet;
use crate::spline::{Knots, Local, Pieces};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use formats::MAX_DIM;
/// Largest number of layers.
pub const MAX_LAYERS: usize = 32;

/// A point on the stack: the first n coordinates are used, the rest are 0.
type Padded = [f64; MAX_DIM];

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
    /// The directions and shear vectors zero-padded, for [`ShearFlow::direction`] and
    /// [`ShearFlow::shear`] (shear j of layer k at `k·(n−1) + j`).
    dirs: Vec<Padded>,
    vecs: Vec<Padded>,
    /// The hot loop's copy, n² numbers per layer and nothing padded: `a_k / step` (the ridge coordinate
    /// in knot units, `q = (a_k/step)ᵀp − lo/step`), then the n − 1 shear vectors.
    packed: Vec<f64>,
    /// From 4-D on, when every layer's shears are in the form `exact_complement` makes: the few
    /// non-zero entries, which move a point in O(n) per layer instead of O(n²).
    pivots: Option<Vec<Pivot>>,
    /// Spline `k·(n−1) + j` is profile j of layer k: coefficients and the same splines in power form.
    coef: Vec<f64>,
    pieces: Pieces,
    origin: Padded,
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

/// A layer whose every shear `v_j` is zero outside a common coordinate m and one other, `q_j`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pivot {
    m: usize,
    q: [usize; MAX_DIM - 1],
    /// `v_j[q_j]` and `v_j[m]`.
    at_q: [f64; MAX_DIM - 1],
    at_m: [f64; MAX_DIM - 1],
}

impl Pivot {
    /// The pivot form of `shears`, if they have one.
    fn of(shears: &[Vec<f64>]) -> Option<Pivot> {
        let n = shears.first()?.len();
        (0..n).find_map(|m| {
            let mut pivot = Pivot {
                m,
                q: [0; MAX_DIM - 1],
                at_q: [0.0; MAX_DIM - 1],
                at_m: [0.0; MAX_DIM - 1],
            };
            for (j, v) in shears.iter().enumerate() {
                let mut others = (0..n).filter(|&c| c != m && v[c] != 0.0);
                // A shear along e_m alone gets any other coordinate, with entry 0.
                let q = others.next().unwrap_or((m + 1) % n);
                if others.next().is_some() {
                    return None;
                }
                pivot.q[j] = q;
                pivot.at_q[j] = v[q];
                pivot.at_m[j] = v[m];
            }
            Some(pivot)
        })
    }
}

/// What one layer did to a point: the spline pieces and the Jacobian's rank-one part `w`.
#[derive(Debug, Clone, Copy)]
pub struct LayerTrace {
    /// The four B-splines at the point's ridge coordinate.
    pub local: Local,
    /// `w = Σ_j v_j t_j'(s)`: the layer's Jacobian is `I + w aᵀ`.
    pub w: Padded,
}

impl ShearFlow {
    /// A flow of `layers` on the knot grid `knots` in dimension `n` (2 to [`MAX_DIM`]), checked for shape
    /// and finite parameters.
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
        let mut vecs = Vec::with_capacity(layers.len() * (n - 1));
        let mut packed = Vec::with_capacity(layers.len() * n * n);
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
            dirs.push(padded(&l.direction));
            packed.extend(l.direction.iter().map(|x| x / knots.step));
            for s in &l.shears {
                vecs.push(padded(s));
                packed.extend_from_slice(s);
            }
            for p in &l.profiles {
                coef.extend_from_slice(p);
            }
        }
        let pieces = Pieces::new(&knots, coef.chunks_exact(c));
        let pivots = if n >= 4 {
            layers.iter().map(|l| Pivot::of(&l.shears)).collect()
        } else {
            None
        };
        let mut flow = ShearFlow {
            n,
            knots,
            layers,
            dirs,
            vecs,
            packed,
            pivots,
            coef,
            pieces,
            origin: [0.0; MAX_DIM],
        };
        flow.origin = flow.forward(&[0.0; MAX_DIM]);
        Ok(flow)
    }

    /// Deterministic, well-spread ridge directions and shear directions exactly orthogonal to them for
    /// `layers` layers: golden-angle steps of the direction's angle in 2-D, a Fibonacci lattice on the half
    /// sphere in 3-D, and from 4-D on a minimum of the repulsion energy `Σ 1/(1 − (a_iᵀa_j)²)` on the
    /// (n−1)-sphere (docs/learning.md, "Flow model").
    pub fn default_directions(n: usize, layers: usize) -> Vec<(Vec<f64>, Vec<Vec<f64>>)> {
        Self::directions(n, layers, 0.0)
    }

    /// A flow of `layers` layers on [`ShearFlow::default_directions`] whose profile `j` of layer `k` has the
    /// coefficients `coefficient(k, j, i)`, i over the knot grid's coefficients (examples, tests and
    /// benchmarks build flows so).
    pub fn on_default_directions(
        n: usize,
        layers: usize,
        knots: Knots,
        coefficient: impl Fn(usize, usize, usize) -> f64,
    ) -> Result<Self, FlowError> {
        let layers = Self::default_directions(n, layers)
            .into_iter()
            .enumerate()
            .map(|(k, (direction, shears))| ShearLayer {
                direction,
                profiles: (0..n.saturating_sub(1))
                    .map(|j| {
                        (0..knots.coefficients())
                            .map(|i| coefficient(k, j, i))
                            .collect()
                    })
                    .collect(),
                shears,
            })
            .collect();
        Self::new(n, knots, layers)
    }

    /// [`ShearFlow::default_directions`] turned by `offset` radians about the vertical (3-D), the origin
    /// (2-D) or in each of the coordinate planes (x₀, x₁), (x₂, x₃), … (n ≥ 4): another set as well
    /// spread.
    pub fn directions(n: usize, layers: usize, offset: f64) -> Vec<(Vec<f64>, Vec<Vec<f64>>)> {
        if n >= 4 {
            return spread_lines(n, layers)
                .into_iter()
                .map(|a| {
                    let a = if offset == 0.0 { a } else { turned(a, offset) };
                    let v = exact_complement(&a);
                    (a, v)
                })
                .collect();
        }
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
                    let a = vec![r * c, r * s, h];
                    let v = exact_complement(&a);
                    (a, v)
                }
            })
            .collect()
    }

    /// [`ShearFlow::directions`] of the subspace spanned by `basis` (r orthonormal vectors of Rⁿ, 2 ≤ r ≤
    /// n): the r-D set `b_k` laid into Rⁿ as `a_k = Σ_i b_k,i basis_i` (renormalised), with shear vectors
    /// exactly orthogonal to `a_k` in all n coordinates. Data that varies along few directions of a large
    /// space (a reach of a 7-joint arm) then gets every layer's resolution along them; the shears still
    /// move the other coordinates. With r = n the set is `directions(n, …)` itself.
    pub fn directions_in(
        basis: &[Vec<f64>],
        n: usize,
        layers: usize,
        offset: f64,
    ) -> Vec<(Vec<f64>, Vec<Vec<f64>>)> {
        let r = basis.len();
        if r >= n || r < 2 {
            return Self::directions(n, layers, offset);
        }
        Self::directions(r, layers, offset)
            .into_iter()
            .map(|(b, _)| {
                let mut a = vec![0.0; n];
                for (bi, u) in b.iter().zip(basis) {
                    a.iter_mut().zip(u).for_each(|(x, ui)| *x += bi * ui);
                }
                let norm = a.iter().map(|x| x * x).sum::<f64>().sqrt();
                a.iter_mut().for_each(|x| *x /= norm);
                let v = exact_complement(&a);
                (a, v)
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
    pub fn direction(&self, k: usize) -> &Padded {
        &self.dirs[k]
    }
    /// Shear direction `v_j` of layer `k` (unused coordinates 0).
    pub fn shear(&self, k: usize, j: usize) -> &Padded {
        &self.vecs[k * (self.n - 1) + j]
    }

    /// Layer k's n² packed numbers: `a_k/step`, then the shear vectors.
    #[inline(always)]
    fn packed_layer<const N: usize>(&self, k: usize) -> &[f64] {
        &self.packed[k * N * N..(k + 1) * N * N]
    }

    /// `φ(z)` (not shifted).
    pub fn forward(&self, z: &[f64]) -> Padded {
        let mut p = [0.0; MAX_DIM];
        p[..self.n].copy_from_slice(&z[..self.n]);
        with_dim!(self.n, self, shift_n(p, 1.0))
    }

    /// Applies the layers forwards (`sign` 1) or, in reverse order, their inverses (`sign` −1).
    #[inline(always)]
    fn shift_n<const N: usize>(&self, mut p: Padded, sign: f64) -> Padded {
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
    /// and `dt_j/dq` (entry N − 1 unused). Every evaluation of φ and of f goes through here, so the same
    /// point is always mapped with the same rounding (and `φ(0) − φ(0)` is exactly 0 in `f`).
    #[inline(always)]
    fn profiles_at<const N: usize>(&self, k: usize, p: &[f64]) -> (f64, [(f64, f64); N]) {
        let (a, p) = (&self.packed_layer::<N>(k)[..N], &p[..N]);
        let q = if N <= 3 {
            let mut q = -self.pieces.offset();
            for c in 0..N {
                q += a[c] * p[c];
            }
            q
        } else {
            dot::<N>(a, p) - self.pieces.offset()
        };
        let mut out = [(0.0, 0.0); N];
        for (j, o) in out.iter_mut().enumerate().take(N - 1) {
            *o = self.pieces.value_and_slope_in_knots(k * (N - 1) + j, q);
        }
        (q, out)
    }

    /// `p ← p + sign · V_k t_k(a_kᵀp)`: layer k (sign 1) or its inverse (sign −1).
    #[inline(always)]
    fn shear_step<const N: usize>(&self, k: usize, p: &mut Padded, sign: f64) {
        let (_, profiles) = self.profiles_at::<N>(k, p);
        if N > 3 {
            return self.move_along::<N>(k, p, sign, &profiles);
        }
        let layer = self.packed_layer::<N>(k);
        for (j, &(t, _)) in profiles.iter().enumerate().take(N - 1) {
            let v = &layer[N * (j + 1)..N * (j + 2)];
            for c in 0..N {
                p[c] += sign * v[c] * t;
            }
        }
    }

    /// `p ← p + sign Σ_j v_j t_j` for n ≥ 4, with the profiles `(t_j, ·)` of layer k at p. Every move of
    /// a point from 4-D on goes through here (so φ, φ⁻¹ and f round alike).
    #[inline(always)]
    fn move_along<const N: usize>(
        &self,
        k: usize,
        p: &mut Padded,
        sign: f64,
        profiles: &[(f64, f64); N],
    ) {
        if let Some(pivots) = &self.pivots {
            let pv = &pivots[k];
            let mut along_m = [0.0; 2];
            for (j, &(t, _)) in profiles.iter().enumerate().take(N - 1) {
                p[pv.q[j]] += sign * pv.at_q[j] * t;
                along_m[j % 2] += pv.at_m[j] * t;
            }
            p[pv.m] += sign * (along_m[0] + along_m[1]);
        } else {
            let layer = self.packed_layer::<N>(k);
            for (j, &(t, _)) in profiles.iter().enumerate().take(N - 1) {
                let v = &layer[N * (j + 1)..N * (j + 2)];
                for c in 0..N {
                    p[c] += sign * v[c] * t;
                }
            }
        }
    }

    /// `w = Σ_j v_j d_j` for n ≥ 4 from the slopes `(·, d_j)` of layer k's profiles.
    #[inline(always)]
    fn slopes_along<const N: usize>(&self, k: usize, profiles: &[(f64, f64); N]) -> [f64; N] {
        let mut w = [0.0; N];
        if let Some(pivots) = &self.pivots {
            let pv = &pivots[k];
            let mut along_m = [0.0; 2];
            for (j, &(_, d)) in profiles.iter().enumerate().take(N - 1) {
                w[pv.q[j]] += pv.at_q[j] * d;
                along_m[j % 2] += pv.at_m[j] * d;
            }
            w[pv.m] += along_m[0] + along_m[1];
        } else {
            let layer = self.packed_layer::<N>(k);
            for (j, &(_, d)) in profiles.iter().enumerate().take(N - 1) {
                let v = &layer[N * (j + 1)..N * (j + 2)];
                for c in 0..N {
                    w[c] += v[c] * d;
                }
            }
        }
        w
    }

    /// `φ(p)` (sign 1) or `φ⁻¹(p)` (sign −1) of many unshifted points in place, four at a time: each
    /// point is a chain of dependent steps, and four independent chains keep the core busy.
    pub fn shift_many(&self, points: &mut [Padded], sign: f64) {
        with_dim!(self.n, self, shift_many_n(points, sign))
    }

    fn shift_many_n<const N: usize>(&self, points: &mut [Padded], sign: f64) {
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
    fn apply(&self, k: usize, p: &mut Padded, sign: f64) -> (Local, Padded) {
        with_dim!(self.n, self, apply_n(k, p, sign))
    }

    fn apply_n<const N: usize>(&self, k: usize, p: &mut Padded, sign: f64) -> (Local, Padded) {
        let step = self.knots.step;
        let (q, profiles) = self.profiles_at::<N>(k, p);
        let local = self.knots.locate(self.knots.lo + q * step);
        let mut w = [0.0; MAX_DIM];
        if N > 3 {
            self.move_along::<N>(k, p, sign, &profiles);
            let slopes = self.slopes_along::<N>(k, &profiles);
            for c in 0..N {
                w[c] = slopes[c] / step;
            }
            return (local, w);
        }
        let layer = self.packed_layer::<N>(k);
        for (j, &(t, dq)) in profiles.iter().enumerate().take(N - 1) {
            let v = &layer[N * (j + 1)..N * (j + 2)];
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
    pub fn inverse_abs(&self, q: Padded) -> Padded {
        with_dim!(self.n, self, shift_n(q, -1.0))
    }

    /// `φ(z)` (unshifted) with what each layer did, for the fit's derivatives.
    pub fn forward_trace(&self, z: &Padded, trace: &mut Vec<LayerTrace>) -> Padded {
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
    pub fn inverse_trace(&self, q: &Padded, trace: &mut Vec<LayerTrace>) -> Padded {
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
        with_dim!(self.n, self, field_n(g, z, out))
    }

    fn field_n<const N: usize>(&self, g: &ContractingNet, z: &[f64], out: &mut [f64]) {
        if N > 3 {
            return self.field_by_layers::<N>(g, z, out);
        }
        // One pass forward: the point and Jφ = Π (I + w aᵀ) (rank-one updates, no storage per layer),
        // then one n×n solve; Jφ's determinant is 1 for orthogonal shears, and never small (certified).
        // In 2-D and 3-D the 2n² operations per layer cost about what storing w would, and this is the
        // arithmetic every model of those dimensions has been evaluated with.
        let mut p = [0.0; MAX_DIM];
        p[..N].copy_from_slice(&z[..N]);
        let mut jac = [[0.0; N]; N];
        for (r, row) in jac.iter_mut().enumerate() {
            row[r] = 1.0;
        }
        for k in 0..self.layers.len() {
            // In knot units: q = (a/step)ᵀp − lo/step and w = V t'(q) per unit of q, so that the rank-one
            // update uses a/step as well (Jφ gains w (a/step)ᵀ, the same as (V t'(s)) aᵀ).
            let (_, profiles) = self.profiles_at::<N>(k, &p);
            let layer = self.packed_layer::<N>(k);
            let a = &layer[..N];
            let mut w = [0.0; N];
            for (j, &(t, d)) in profiles.iter().enumerate().take(N - 1) {
                let v = &layer[N * (j + 1)..N * (j + 2)];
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

    /// [`ShearFlow::field`] for n ≥ 4, where the Jacobian's n² entries per layer would dominate: the
    /// forward pass keeps each layer's `w` (on the stack, [`MAX_LAYERS`] of them) and the way back solves
    /// `Jφ f = u` one layer at a time, `(I + w aᵀ)⁻¹x = x − w (aᵀx)/(1 + aᵀw)` (Sherman–Morrison), in O(n)
    /// per layer. `1 + aᵀw` is exactly 1 for exactly orthogonal shears and at least `1 − skew` ≥ 1/2 for
    /// any certified flow (`certificate::flow_bounds`).
    fn field_by_layers<const N: usize>(&self, g: &ContractingNet, z: &[f64], out: &mut [f64]) {
        let mut p = [0.0; MAX_DIM];
        p[..N].copy_from_slice(&z[..N]);
        let layers = self.layers.len();
        // Per layer: w and 1/(1 + aᵀw), computed off the chain of dependent steps that φ(z) is.
        let mut ws = [([0.0; N], 0.0); MAX_LAYERS];
        for (k, (w, inv)) in ws.iter_mut().enumerate().take(layers) {
            // In knot units, as in the 2-D/3-D path: layer k's Jacobian is I + w (a/step)ᵀ.
            let (_, profiles) = self.profiles_at::<N>(k, &p);
            self.move_along::<N>(k, &mut p, 1.0, &profiles);
            *w = self.slopes_along::<N>(k, &profiles);
            *inv = 1.0 / (1.0 + dot::<N>(&self.packed_layer::<N>(k)[..N], w));
        }
        let mut y = [0.0; N];
        for c in 0..N {
            y[c] = p[c] - self.origin[c];
        }
        let mut x = [0.0; N];
        g.eval(&y, &mut x);
        for (k, (w, inv)) in ws.iter().enumerate().take(layers).rev() {
            let s = dot::<N>(&self.packed_layer::<N>(k)[..N], &x) * inv;
            for c in 0..N {
                x[c] -= w[c] * s;
            }
        }
        out[..N].copy_from_slice(&x);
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
                let v = self.shear(k, j);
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

/// `aᵀb` over the first N entries in four partial sums: a quarter of the latency of one running sum
/// (evaluating φ is a chain of such products), for n ≥ 4.
#[inline(always)]
fn dot<const N: usize>(a: &[f64], b: &[f64]) -> f64 {
    let (a, b) = (&a[..N], &b[..N]);
    let mut acc = [0.0; 4];
    for c in 0..N {
        acc[c % 4] += a[c] * b[c];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

fn padded(x: &[f64]) -> Padded {
    let mut out = [0.0; MAX_DIM];
    out[..x.len()].copy_from_slice(x);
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

/// n − 1 shear directions orthogonal to the unit vector `a` *exactly*, in floating point on the stored
/// numbers: with m the largest coordinate of a, `v_q = a_m e_q − a_q e_m` for q = m + 1, m + 2, … (mod n),
/// whose only non-zero products with a are `a_q a_m` and `−a_m a_q`, equal floats, so `aᵀv_q` is exactly
/// 0. They span a's complement: `V Vᵀ = a_m² I + a₋ₘa₋ₘᵀ`, so their smallest singular value is
/// `|a_m| ≥ 1/√n`; they need not be unit or orthogonal to each other: the splines carry the amounts.
pub(crate) fn exact_complement(a: &[f64]) -> Vec<Vec<f64>> {
    let n = a.len();
    let m = (0..n)
        .max_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
        .unwrap_or(0);
    (1..n)
        .map(|i| {
            let q = (m + i) % n;
            let mut v = vec![0.0; n];
            v[q] = a[m];
            v[m] = -a[q];
            v
        })
        .collect()
}

/// Iterations of the descent in [`spread_lines`]: with its shrinking step, enough for n lines or fewer to
/// end orthogonal to 1e-3 and for more to come within a few tenths of the Welch bound of the largest
/// `|a_iᵀa_j|` (a few milliseconds for 32 lines).
const SPREAD_ITERATIONS: usize = 1000;

/// `count` unit vectors in Rⁿ spread out as lines (a ridge direction and its negative make the same
/// layer): a minimum of the energy `Σ_{i<j} 1/(1 − (a_iᵀa_j)²)`, which grows without bound as two lines
/// meet, by projected gradient descent from a Weyl sequence on the cube. Only +, −, ×, / and √ enter, so
/// the result is the same on every IEEE machine; each vector's last coordinate is made non-negative.
fn spread_lines(n: usize, count: usize) -> Vec<Vec<f64>> {
    const ROOTS: [f64; 8] = [2.0, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0, 19.0];
    let normalised = |mut v: Vec<f64>| {
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.iter_mut().for_each(|x| *x /= norm);
        v
    };
    let mut lines: Vec<Vec<f64>> = (0..count)
        .map(|k| {
            let v = (0..n)
                .map(|c| {
                    let x = (k + 1) as f64 * ROOTS[c].sqrt();
                    2.0 * (x - x.floor()) - 1.0
                })
                .collect();
            normalised(v)
        })
        .collect();
    let mut grads = vec![vec![0.0; n]; count];
    for it in 0..SPREAD_ITERATIONS {
        let mut largest = 0.0f64;
        for (i, g) in grads.iter_mut().enumerate() {
            g.iter_mut().for_each(|x| *x = 0.0);
            for (j, b) in lines.iter().enumerate() {
                if j != i {
                    let c: f64 = lines[i].iter().zip(b).map(|(x, y)| x * y).sum();
                    let d = 1.0 - c * c;
                    let weight = 2.0 * c / (d * d).max(1e-300);
                    g.iter_mut().zip(b).for_each(|(x, y)| *x += weight * y);
                }
            }
            // Only the part tangent to the sphere moves the line.
            let radial: f64 = g.iter().zip(&lines[i]).map(|(x, y)| x * y).sum();
            g.iter_mut()
                .zip(&lines[i])
                .for_each(|(x, y)| *x -= radial * y);
            largest = largest.max(g.iter().map(|x| x * x).sum::<f64>().sqrt());
        }
        if largest == 0.0 {
            break;
        }
        // The line that is pushed hardest moves by `step` radians at most; the step shrinks like 1/t.
        let step = 0.3 / (1.0 + it as f64 / 25.0) / largest;
        for (a, g) in lines.iter_mut().zip(&grads) {
            let moved = a.iter().zip(g).map(|(x, y)| x - step * y).collect();
            *a = normalised(moved);
        }
    }
    lines
        .into_iter()
        .map(|mut a| {
            if a[n - 1] < 0.0 {
                a.iter_mut().for_each(|x| *x = -*x);
            }
            a
        })
        .collect()
}

/// `a` turned by `angle` in each of the coordinate planes (x₀, x₁), (x₂, x₃), …: a rotation, so a set of
/// lines keeps its spread.
fn turned(mut a: Vec<f64>, angle: f64) -> Vec<f64> {
    let (s, c) = angle.sin_cos();
    for pair in a.chunks_exact_mut(2) {
        let (x, y) = (pair[0], pair[1]);
        pair[0] = c * x - s * y;
        pair[1] = s * x + c * y;
    }
    a
}

fn identity(n: usize) -> [f64; MAX_DIM * MAX_DIM] {
    let mut m = [0.0; MAX_DIM * MAX_DIM];
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

/// `m ← (I + w aᵀ) m`.
fn rank_one_left(n: usize, w: &Padded, a: &Padded, m: &mut [f64; MAX_DIM * MAX_DIM]) {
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
fn solve(n: usize, jac: &[f64; MAX_DIM * MAX_DIM], mut rhs: Padded) -> Padded {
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
    use nalgebra::DMatrix;

    /// A flow of `layers` layers on the default directions with seeded wavy profiles.
    pub(crate) fn example_flow(n: usize, layers: usize) -> ShearFlow {
        ShearFlow::on_default_directions(n, layers, Knots::symmetric(1.2, 6), |k, j, i| {
            0.15 * ((i * 7 + k * 3 + j * 5) as f64 * 0.9).sin()
        })
        .unwrap()
    }

    /// [`example_flow`] with every layer's shears mixed into dense vectors (still orthogonal to the
    /// direction up to rounding): the hot loop's general path from 4-D on.
    pub(crate) fn dense_flow(n: usize, layers: usize) -> ShearFlow {
        let flow = example_flow(n, layers);
        let layers = flow
            .layers()
            .iter()
            .map(|l| {
                let shears = (0..n - 1)
                    .map(|j| {
                        (0..n)
                            .map(|c| {
                                (0..n - 1)
                                    .map(|i| l.shears[i][c] * if i == j { 1.0 } else { 0.2 })
                                    .sum()
                            })
                            .collect()
                    })
                    .collect();
                ShearLayer {
                    shears,
                    ..l.clone()
                }
            })
            .collect();
        let dense = ShearFlow::new(n, flow.knots(), layers).unwrap();
        assert!(dense.pivots.is_none());
        dense
    }

    /// Both forms of every flow beyond 3-D (the pivoted form `exact_complement` makes, and dense shears).
    fn flows(n: usize, layers: usize) -> Vec<ShearFlow> {
        let flow = example_flow(n, layers);
        assert_eq!(flow.pivots.is_some(), n >= 4);
        if n >= 4 {
            vec![flow, dense_flow(n, layers)]
        } else {
            vec![flow]
        }
    }

    /// `g(y) = −K y` with sym(K) positive definite (diagonally dominant beyond 3-D).
    pub(crate) fn example_latent(n: usize) -> ContractingNet {
        let k = match n {
            2 => vec![1.2, 0.4, -0.3, 0.9],
            3 => vec![1.2, 0.4, 0.0, -0.3, 0.9, 0.1, 0.0, -0.2, 1.1],
            _ => (0..n * n)
                .map(|i| match (i / n, i % n) {
                    (r, c) if r == c => 1.0 + 0.1 * r as f64,
                    (r, c) if c == r + 1 => 0.3,
                    (r, c) if r == c + 1 => -0.2,
                    _ => 0.0,
                })
                .collect(),
        };
        ContractingNet::linear(n, k).unwrap()
    }

    /// Test points in n-D: a few inside the knot grid's reach and one far outside.
    fn points(n: usize) -> Vec<Vec<f64>> {
        let base: [[f64; 8]; 3] = [
            [0.4, -0.8, 0.3, 0.1, -0.5, 0.6, -0.2, 0.7],
            [-1.3, 0.2, 0.9, -0.4, 0.8, -0.1, 1.1, -0.6],
            [4.5, 1.7, -2.2, 3.1, -1.9, 2.6, -3.3, 1.2],
        ];
        base.iter().map(|p| p[..n].to_vec()).collect()
    }

    #[test]
    fn goal_is_an_equilibrium_exactly() {
        for n in 2..=MAX_DIM {
            for flow in flows(n, 5) {
                let g = example_latent(n);
                let mut f = [1.0; MAX_DIM];
                flow.field(&g, &[0.0; MAX_DIM][..n], &mut f[..n]);
                assert!(f[..n].iter().all(|&x| x == 0.0), "{n}-D: {f:?}");
            }
        }
    }

    #[test]
    fn inverse_undoes_the_map() {
        for flow in (2..=MAX_DIM).flat_map(|n| flows(n, 7)) {
            let n = flow.dim();
            for z in points(n) {
                let (mut y, mut back) = ([0.0; MAX_DIM], [0.0; MAX_DIM]);
                flow.map(&z, &mut y[..n]);
                flow.unmap(&y[..n], &mut back[..n]);
                for c in 0..n {
                    assert!((back[c] - z[c]).abs() < 1e-13, "{n}-D: {back:?} vs {z:?}");
                }
            }
        }
    }

    #[test]
    fn jacobians_match_central_differences_inside_and_outside_the_grid() {
        // 2-D and 3-D as always; 4-D, 7-D (a 7-DoF arm) and 8-D (the largest) beyond.
        for (n, layers) in [(2, 6), (3, 6), (4, 8), (7, 12), (8, 16)] {
            for (flow, z) in flows(n, layers)
                .iter()
                .flat_map(|f| points(n).into_iter().map(move |z| (f, z)))
            {
                let g = example_latent(n);
                let z = &z[..];
                let (mut y, mut jphi) = ([0.0; MAX_DIM], [0.0; MAX_DIM * MAX_DIM]);
                flow.map_with_jacobian(z, &mut y[..n], &mut jphi[..n * n]);
                let fd = central(|z, out| flow.map(z, out), z, n);
                for k in 0..n * n {
                    assert!(
                        (fd[k] - jphi[k]).abs() < 1e-7,
                        "{n}-D Jφ {k}: {} vs {}",
                        jphi[k],
                        fd[k]
                    );
                }
                let (mut f, mut df) = ([0.0; MAX_DIM], [0.0; MAX_DIM * MAX_DIM]);
                flow.field_with_jacobian(&g, z, &mut f[..n], &mut df[..n * n]);
                let mut plain = [0.0; MAX_DIM];
                flow.field(&g, z, &mut plain[..n]);
                assert_eq!(f, plain);
                let fd = central(|z, out| flow.field(&g, z, out), z, n);
                for k in 0..n * n {
                    assert!(
                        (fd[k] - df[k]).abs() < 1e-6,
                        "{n}-D Df {k}: {} vs {}",
                        df[k],
                        fd[k]
                    );
                }
            }
        }
    }

    #[test]
    fn the_pivoted_and_the_dense_loop_are_the_same_map() {
        for n in 4..=MAX_DIM {
            let (flow, g) = (example_flow(n, 9), example_latent(n));
            let mut dense = flow.clone();
            dense.pivots = None;
            for z in points(n) {
                let (mut a, mut b) = ([0.0; MAX_DIM], [0.0; MAX_DIM]);
                flow.field(&g, &z, &mut a[..n]);
                dense.field(&g, &z, &mut b[..n]);
                let (pa, pb) = (flow.forward(&z), dense.forward(&z));
                for c in 0..n {
                    assert!((a[c] - b[c]).abs() < 1e-13, "{n}-D f: {a:?} vs {b:?}");
                    assert!((pa[c] - pb[c]).abs() < 1e-13, "{n}-D φ: {pa:?} vs {pb:?}");
                }
            }
        }
    }

    #[test]
    fn field_solves_the_pulled_back_equation() {
        for flow in (2..=MAX_DIM).flat_map(|n| flows(n, 6)) {
            let (n, g) = (flow.dim(), example_latent(flow.dim()));
            let z = &points(n)[0];
            let (mut y, mut jphi, mut f, mut gy) = (
                [0.0; MAX_DIM],
                [0.0; MAX_DIM * MAX_DIM],
                [0.0; MAX_DIM],
                [0.0; MAX_DIM],
            );
            flow.map_with_jacobian(z, &mut y[..n], &mut jphi[..n * n]);
            flow.field(&g, z, &mut f[..n]);
            g.eval(&y[..n], &mut gy[..n]);
            for r in 0..n {
                let lhs: f64 = (0..n).map(|c| jphi[r * n + c] * f[c]).sum();
                assert!((lhs - gy[r]).abs() < 1e-13, "{n}-D: {lhs} vs {}", gy[r]);
            }
        }
    }

    #[test]
    fn directions_in_a_subspace_lie_in_it_with_exact_shears_over_all_coordinates() {
        // An orthonormal pair of 7-D vectors (a rotated plane), and a 3-D subspace.
        let s = 0.5f64.sqrt();
        let plane = vec![
            vec![s, 0.0, s, 0.0, 0.0, 0.0, 0.0],
            vec![0.0, 0.6, 0.0, 0.0, 0.8, 0.0, 0.0],
        ];
        let mut space = plane.clone();
        space.push(vec![-s, 0.0, s, 0.0, 0.0, 0.0, 0.0]);
        for basis in [plane, space] {
            let r = basis.len();
            let set = ShearFlow::directions_in(&basis, 7, 12, 0.3);
            let planar = ShearFlow::directions(r, 12, 0.3);
            for ((a, v), (b, _)) in set.iter().zip(&planar) {
                let norm: f64 = a.iter().map(|x| x * x).sum();
                assert!((norm - 1.0).abs() < 1e-15);
                // a = Σ b_i basis_i: its coordinates along the basis are the r-D direction's.
                for (bi, u) in b.iter().zip(&basis) {
                    let along: f64 = a.iter().zip(u).map(|(x, y)| x * y).sum();
                    assert!((along - bi).abs() < 1e-14, "{along} vs {bi}");
                }
                assert_eq!(v.len(), 6);
                for vj in v {
                    assert_eq!(a.iter().zip(vj).map(|(x, y)| x * y).sum::<f64>(), 0.0);
                }
            }
        }
        // The whole space, or a basis too small to spread lines in, gives the n-D set itself.
        let identity: Vec<Vec<f64>> = (0..4)
            .map(|i| (0..4).map(|j| f64::from(u8::from(i == j))).collect())
            .collect();
        assert_eq!(
            ShearFlow::directions_in(&identity, 4, 8, 0.0),
            ShearFlow::directions(4, 8, 0.0)
        );
        assert_eq!(
            ShearFlow::directions_in(&identity[..1], 4, 8, 0.0),
            ShearFlow::directions(4, 8, 0.0)
        );
    }

    #[test]
    fn directions_are_unit_and_orthogonal_to_independent_shears() {
        for n in 2..=MAX_DIM {
            for offset in [0.0, 0.7] {
                for (a, v) in ShearFlow::directions(n, 20, offset) {
                    let norm: f64 = a.iter().map(|x| x * x).sum();
                    assert!((norm - 1.0).abs() < 1e-15, "{n}-D: |a|² = {norm}");
                    assert_eq!(v.len(), n - 1);
                    for vj in &v {
                        // Exactly 0 in floating point, not merely small.
                        assert_eq!(a.iter().zip(vj).map(|(x, y)| x * y).sum::<f64>(), 0.0);
                    }
                    // They span a's complement: the (n−1)×n matrix V has full rank, with its smallest
                    // singular value |a_m| ≥ 1/√n (module documentation of `exact_complement`).
                    let rows = DMatrix::from_fn(n - 1, n, |r, c| v[r][c]);
                    let smallest = rows.singular_values().min();
                    let floor = (1.0 / n as f64).sqrt() * (1.0 - 1e-12);
                    assert!(smallest >= floor, "{n}-D: σ_min {smallest} < {floor}");
                }
            }
        }
    }

    #[test]
    fn ridge_directions_beyond_three_d_are_well_spread_and_reproducible() {
        for n in 4..=MAX_DIM {
            for layers in [1, 8, 12, 16, 32] {
                let set = ShearFlow::default_directions(n, layers);
                assert_eq!(set, ShearFlow::default_directions(n, layers));
                let lines: Vec<&Vec<f64>> = set.iter().map(|(a, _)| a).collect();
                let worst = largest_cosine(&lines);
                // n lines or fewer: orthogonal; beyond, near the Welch bound √((L − n)/(n(L − 1))) that
                // no set of L lines beats (16 random unit vectors in 7-D come within 0.87 of each other;
                // these within 0.39, the bound being 0.29).
                let welch =
                    ((layers as f64 - n as f64).max(0.0) / (n * (layers.max(2) - 1)) as f64).sqrt();
                let bound = if layers <= n { 1e-3 } else { welch + 0.35 };
                assert!(
                    worst <= bound,
                    "{n}-D, {layers} lines: largest |cos| {worst}"
                );
                assert!(lines.iter().all(|a| a[n - 1] >= 0.0));
                // A turned set is as well spread and different.
                let turned = ShearFlow::directions(n, layers, 1.1);
                let other: Vec<&Vec<f64>> = turned.iter().map(|(a, _)| a).collect();
                assert!((largest_cosine(&other) - worst).abs() < 1e-12);
                assert_ne!(other, lines);
            }
        }
    }

    fn largest_cosine(lines: &[&Vec<f64>]) -> f64 {
        let mut worst = 0.0f64;
        for i in 0..lines.len() {
            for j in 0..i {
                let c: f64 = lines[i].iter().zip(lines[j]).map(|(x, y)| x * y).sum();
                worst = worst.max(c.abs());
            }
        }
        worst
    }

    #[test]
    fn serde_round_trips_and_validates_shapes() {
        for n in [3, 7] {
            let flow = example_flow(n, 4);
            let json = serde_json::to_string(&flow).unwrap();
            assert!(
                !json.contains("origin") && !json.contains("coef\"") && !json.contains("packed"),
                "{json}"
            );
            assert_eq!(serde_json::from_str::<ShearFlow>(&json).unwrap(), flow);
            let mut layers = flow.layers().to_vec();
            layers[1].profiles[0].pop();
            assert!(matches!(
                ShearFlow::new(n, flow.knots(), layers).unwrap_err(),
                FlowError::Shape(_)
            ));
            let mut layers = flow.layers().to_vec();
            layers[2].shears[1][0] = f64::NAN;
            assert_eq!(
                ShearFlow::new(n, flow.knots(), layers).unwrap_err(),
                FlowError::NonFinite { layer: 2 }
            );
        }
        assert!(ShearFlow::new(MAX_DIM + 1, Knots::symmetric(1.0, 4), vec![]).is_err());
    }
}
