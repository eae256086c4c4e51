//! Fitting the flow model (`docs/learning.md`, "Flow model"): the ridge-shear flow φ and the linear latent
//! field `ẏ = −K y` together, end to end, on the demonstrations' *trajectories*.
//!
//! With a linear latent field the model's rollout has a closed form: from the start `z₀` of a
//! demonstration, `ẑ(t) = φ⁻¹(φ(0) + e^{−Kt}(φ(z₀) − φ(0)))` — what an exact integrator of `ż = f(z)`
//! produces. The objective is the time-aligned distance between these rollouts and the demonstrations, so
//! the fit matches both the paths and the pace along them:
//!
//! `Φ = mean_{i,j} |ẑ_i(t_ij) − z_ij|² / mean |z|² + β Σ_splines ∫ t''(s)² ds`
//!
//! **Parameters.** The free spline coefficients (the two end coefficients of each spline follow from natural
//! end conditions, `t'' = 0` at both ends, so the linear extension is C²) and `K = k₀(I + BBᵀ) + Ω` with B
//! lower triangular and Ω skew: `sym K ⪰ k₀ I` for every parameter vector, so the latent field contracts
//! in the identity metric at a rate of at least k₀, chosen from the data: `k₀ = rate_floor · ln(50) / T`
//! with T the median demonstration duration (the latent distance falls to 2 % in about a demonstration's
//! time, so rollouts do not crawl into the goal).
//!
//! **Optimiser.** Levenberg–Marquardt (`learn::lm::minimise`) with the exact Gauss–Newton matrix of the
//! residuals, computed on a strided subset of the samples that shifts every iteration, while every accepted
//! step is judged on the objective over *all* samples. Three devices keep it fast and out of poor minima:
//! - *multiple shooting first*: on the coarsest grid, `φ(z(t + τ)) − φ(0)` is matched to
//!   `e^{−Kτ}(φ(z(t)) − φ(0))` for every sample, residuals that span only τ (a fifth of a demonstration),
//!   before the whole rollouts are;
//! - *coarse to fine*: the splines start with a quarter of the pieces and are refined twice by exact knot
//!   insertion (the function is unchanged, so each level starts where the last ended);
//! - *structure*: a residual touches four coefficients per spline along its own path; its dependence on its
//!   demonstration's start and on the goal is summed per demonstration (n×n blocks) before it is spread
//!   over the parameters, so a Gauss–Newton matrix costs O(samples · (4L)²).
//!
//! The derivative of `e^{−Kt}` in K is the Fréchet derivative, from the exponential of a block-triangular
//! matrix; for evenly spaced samples both follow by products from one time step.

use crate::cancel::Cancel;
use crate::lm::{minimise, GaussNewton, LeastSquares, Stopping};
use crate::training::Trajectory;
use model::flow::{LayerTrace, ShearFlow, ShearLayer};
use model::net::ContractingNet;
pub use model::settings::FlowSettings;
#[cfg(test)]
use model::settings::FlowSettingsError;
use model::spline::Knots;
use model::MAX_DIM;
use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Matrix4, Matrix6};
use std::cell::Cell;

/// A point of Rⁿ, n ≤ [`MAX_DIM`], zero beyond n (as the flow's own points).
type Vecn = [f64; MAX_DIM];
/// An n×n matrix, row-major in the first n² entries (`m[r·n + c]`), zero beyond.
type Matn = [f64; MAX_DIM * MAX_DIM];
const ZERO: Vecn = [0.0; MAX_DIM];
const ZERO_MAT: Matn = [0.0; MAX_DIM * MAX_DIM];

/// A fitted flow and latent field.
#[derive(Debug, Clone)]
pub struct FlowFit {
    pub flow: ShearFlow,
    /// `g(y) = −K y` as a network without hidden units.
    pub latent: ContractingNet,
    pub objective: f64,
    /// mean |ẑ − z|² over all samples (scaled units).
    pub trajectory_mse: f64,
    pub iterations: usize,
}

/// One accepted step of the fit, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowStep {
    /// `shooting`, or the spline pieces of the level.
    pub stage: Stage,
    /// Which start (direction set) the step belongs to; the finer levels continue the best one (0).
    pub start: usize,
    pub iteration: usize,
    pub objective: f64,
    /// Root mean squared residual (scaled units): rollout error, or shooting mismatch in y.
    pub rms: f64,
}

/// Which part of the fit a step belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Shooting,
    Rollout { segments: usize },
}

/// Where the parameters live: free spline coefficients layer by layer, then B (lower triangle, row by
/// row), then Ω (upper triangle, row by row), then each demonstration's clock (shift, σ).
#[derive(Debug, Clone, Copy)]
struct Layout {
    n: usize,
    layers: usize,
    /// Free coefficients per spline: `segments + 1` (the two ends follow from the natural end conditions).
    free: usize,
    /// Number of demonstrations with a clock.
    demos: usize,
}

impl Layout {
    fn splines(&self) -> usize {
        self.layers * (self.n - 1)
    }
    fn flow_len(&self) -> usize {
        self.splines() * self.free
    }
    fn latent(&self) -> std::ops::Range<usize> {
        self.flow_len()..self.flow_len() + self.n * self.n
    }
    fn shift(&self, demo: usize) -> usize {
        self.flow_len() + self.n * self.n + 2 * demo
    }
    fn pace(&self, demo: usize) -> usize {
        self.shift(demo) + 1
    }
    fn len(&self) -> usize {
        self.flow_len() + self.n * self.n + 2 * self.demos
    }
    fn spline(&self, k: usize, j: usize) -> usize {
        (k * (self.n - 1) + j) * self.free
    }
    /// The free parameters (index, weight) that coefficient `full` of spline (k, j) depends on:
    /// `c_0 = 2c_1 − c_2`, `c_{M+2} = 2c_{M+1} − c_M`, `c_i = free_{i−1}` otherwise.
    fn full_to_free(&self, k: usize, j: usize, full: usize) -> [(usize, f64); 2] {
        let base = self.spline(k, j);
        if full == 0 {
            [(base, 2.0), (base + 1, -1.0)]
        } else if full == self.free + 1 {
            [(base + self.free - 1, 2.0), (base + self.free - 2, -1.0)]
        } else {
            [(base + full - 1, 1.0), (base, 0.0)]
        }
    }
}

/// What the residuals compare.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
    /// The closed-form rollout from each demonstration's start against the demonstration, in z.
    Rollout,
    /// Multiple shooting in y: `φ(z(t + τ)) − φ(0)` against `e^{−Kτ}(φ(z(t)) − φ(0))` for every sample.
    Shooting { horizon: f64 },
}

/// The data and fixed choices shared by every level.
struct Data<'a> {
    paths: &'a [Trajectory],
    settings: &'a FlowSettings,
    k0: f64,
    /// mean |z|² over all samples: the objective's normaliser.
    norm: f64,
    total: usize,
    /// Median demonstration duration (seconds).
    duration: f64,
}

struct Problem<'a> {
    data: &'a Data<'a>,
    directions: Vec<(Vec<f64>, Vec<Vec<f64>>)>,
    target: Target,
    layout: Layout,
    knots: Knots,
    /// Shifts the Gauss–Newton subset at every call (deterministically).
    offset: Cell<usize>,
    /// The mean squared residual of the last evaluated parameters (for progress reports).
    last_mse: Cell<f64>,
}

/// A sparse derivative: (parameter, ∂point/∂parameter) pairs; an index may repeat.
type Sparse = Vec<(usize, Vecn)>;

/// The derivative of one point (n components) in the touched parameters, deduplicated.
struct Row {
    n: usize,
    values: Vec<Vecn>,
    mark: Vec<bool>,
    touched: Vec<usize>,
}

impl Row {
    fn new(n: usize, p: usize) -> Row {
        Row {
            n,
            values: vec![ZERO; p],
            mark: vec![false; p],
            touched: Vec::with_capacity(256),
        }
    }
    #[inline]
    fn add(&mut self, i: usize, v: &Vecn, weight: f64) {
        if weight == 0.0 {
            return;
        }
        if !self.mark[i] {
            self.mark[i] = true;
            self.touched.push(i);
        }
        let x = &mut self.values[i];
        for c in 0..self.n {
            x[c] += weight * v[c];
        }
    }
    fn clear(&mut self) {
        for &i in &self.touched {
            self.mark[i] = false;
            self.values[i] = ZERO;
        }
        self.touched.clear();
    }
}

/// Gauss–Newton sums `Σ GᵀG` (upper triangle, row-major p×p) and `Σ Gᵀr`.
struct Accumulator {
    p: usize,
    h: Vec<f64>,
    grad: Vec<f64>,
    /// Samples visited: the objective divides by the number of samples, residual or not.
    samples: usize,
}

impl Accumulator {
    fn new(p: usize) -> Accumulator {
        Accumulator {
            p,
            h: vec![0.0; p * p],
            grad: vec![0.0; p],
            samples: 0,
        }
    }

    /// Adds `x (e_a e_bᵀ + e_b e_aᵀ)`.
    #[inline(always)]
    fn add_pair(&mut self, a: usize, b: usize, x: f64) {
        if a == b {
            self.h[a * self.p + a] += 2.0 * x;
        } else {
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            self.h[lo * self.p + hi] += x;
        }
    }

    /// Adds `GᵀG` and `Gᵀr` of one residual whose whole derivative is `row`, and clears the row.
    fn add_row(&mut self, row: &mut Row, residual: &Vecn) {
        // The pairs of touched parameters are the fit's hot loop: a dot product of fixed length.
        match row.n {
            2 => self.add_row_n::<2>(row, residual),
            3 => self.add_row_n::<3>(row, residual),
            4 => self.add_row_n::<4>(row, residual),
            5 => self.add_row_n::<5>(row, residual),
            6 => self.add_row_n::<6>(row, residual),
            7 => self.add_row_n::<7>(row, residual),
            _ => self.add_row_n::<MAX_DIM>(row, residual),
        }
        row.clear();
    }

    fn add_row_n<const N: usize>(&mut self, row: &Row, residual: &Vecn) {
        let p = self.p;
        for (x, &a) in row.touched.iter().enumerate() {
            let va = row.values[a];
            self.grad[a] += dot_n::<N>(&va, residual);
            for &b in &row.touched[x..] {
                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                self.h[lo * p + hi] += dot_n::<N>(&va, &row.values[b]);
            }
        }
    }

    /// Adds `D₁ᵀ S D₂ + (D₁ᵀ S D₂)ᵀ` (halved when `D₁` and `D₂` are the same term of a symmetric S).
    fn add_bilinear(&mut self, n: usize, d1: &Sparse, s: &Matn, d2: &Sparse, weight: f64) {
        for (a, u) in d1 {
            let su = mat_t_vec(n, s, u);
            for (b, v) in d2 {
                self.add_pair(*a, *b, weight * dot(&su, v));
            }
        }
    }

    /// `(H, g)` of the data term, scaled as the objective `mean |r|² / norm`.
    fn into_matrices(self, norm: f64) -> (DMatrix<f64>, DVector<f64>) {
        let p = self.p;
        let scale = 1.0 / (self.samples.max(1) as f64 * norm);
        let mut h = DMatrix::<f64>::zeros(p, p);
        for a in 0..p {
            for b in a..p {
                let v = self.h[a * p + b] * scale;
                h[(a, b)] = v;
                h[(b, a)] = v;
            }
        }
        let g = DVector::from_iterator(p, self.grad.iter().map(|x| x * scale));
        (h, g)
    }
}

/// Per-demonstration sums of the residuals' dependence on the demonstration's start (through `A`) and on
/// the goal (through `B`): `Σ_j own_jᵀ A_j`, `Σ A_jᵀA_j`, … so the sparse start and goal derivatives are
/// spread over the parameters once per demonstration.
struct Coupling {
    /// Row a: `Σ_j own_j[a]ᵀ A_j` (and the same for B), for the parameters in `touched`.
    own_a: Vec<Vecn>,
    own_b: Vec<Vecn>,
    mark: Vec<bool>,
    touched: Vec<usize>,
    aa: Matn,
    ab: Matn,
    bb: Matn,
    ga: Vecn,
    gb: Vecn,
}

impl Coupling {
    fn new(p: usize) -> Coupling {
        Coupling {
            own_a: vec![ZERO; p],
            own_b: vec![ZERO; p],
            mark: vec![false; p],
            touched: Vec::new(),
            aa: ZERO_MAT,
            ab: ZERO_MAT,
            bb: ZERO_MAT,
            ga: ZERO,
            gb: ZERO,
        }
    }

    /// Records one residual with own derivative `row`, couplings `A` and `B` and residual `r`.
    fn add(&mut self, n: usize, row: &Row, a: &Matn, b: &Matn, r: &Vecn) {
        for &i in &row.touched {
            if !self.mark[i] {
                self.mark[i] = true;
                self.touched.push(i);
            }
            let ua = mat_t_vec(n, a, &row.values[i]);
            let ub = mat_t_vec(n, b, &row.values[i]);
            for c in 0..n {
                self.own_a[i][c] += ua[c];
                self.own_b[i][c] += ub[c];
            }
        }
        add_into(n, &mut self.aa, &mat_t_mul(n, a, a));
        add_into(n, &mut self.ab, &mat_t_mul(n, a, b));
        add_into(n, &mut self.bb, &mat_t_mul(n, b, b));
        let (ra, rb) = (mat_t_vec(n, a, r), mat_t_vec(n, b, r));
        for c in 0..n {
            self.ga[c] += ra[c];
            self.gb[c] += rb[c];
        }
    }

    /// Spreads the sums over the parameters through the start's derivative `ds` and the goal's `dg`,
    /// and resets.
    fn flush(&mut self, n: usize, acc: &mut Accumulator, ds: &Sparse, dg: &Sparse) {
        for &i in &self.touched {
            for (j, v) in ds {
                acc.add_pair(i, *j, dot(&self.own_a[i], v));
            }
            for (j, v) in dg {
                acc.add_pair(i, *j, dot(&self.own_b[i], v));
            }
            self.own_a[i] = ZERO;
            self.own_b[i] = ZERO;
            self.mark[i] = false;
        }
        self.touched.clear();
        acc.add_bilinear(n, ds, &self.aa, ds, 0.5);
        acc.add_bilinear(n, ds, &self.ab, dg, 1.0);
        acc.add_bilinear(n, dg, &self.bb, dg, 0.5);
        for (i, v) in ds {
            acc.grad[*i] += dot(&self.ga, v);
        }
        for (i, v) in dg {
            acc.grad[*i] += dot(&self.gb, v);
        }
        self.aa = ZERO_MAT;
        self.ab = ZERO_MAT;
        self.bb = ZERO_MAT;
        self.ga = ZERO;
        self.gb = ZERO;
    }
}

/// `e^{−K t_j}` for every sample time (and, with `dk`, the derivatives in each latent parameter): for
/// evenly spaced samples by products from one step, otherwise by one exponential per sample.
fn propagators(n: usize, k: &Matn, dk: &[Matn], times: &[f64]) -> (Vec<Matn>, Vec<Vec<Matn>>) {
    let len = times.len();
    let mut es = Vec::with_capacity(len);
    let mut des: Vec<Vec<Matn>> = Vec::with_capacity(if dk.is_empty() { 0 } else { len });
    if let Some(step) = even_step(times) {
        let e1 = expm(n, &scaled(n, k, -step));
        let de1: Vec<Matn> = dk
            .iter()
            .map(|d| expm_derivative(n, &scaled(n, k, -step), &scaled(n, d, -step)))
            .collect();
        let mut e = identity(n);
        let mut de = vec![ZERO_MAT; dk.len()];
        for j in 0..len {
            if j > 0 {
                // d(E_{j−1} E₁) = dE_{j−1} E₁ + E_{j−1} dE₁.
                for (m, d) in de.iter_mut().enumerate() {
                    let mut next = mat_mul(n, d, &e1);
                    add_into(n, &mut next, &mat_mul(n, &e, &de1[m]));
                    *d = next;
                }
                e = mat_mul(n, &e, &e1);
            }
            es.push(e);
            if !dk.is_empty() {
                des.push(de.clone());
            }
        }
    } else {
        for &t in times {
            let a = scaled(n, k, -t);
            es.push(expm(n, &a));
            if !dk.is_empty() {
                des.push(
                    dk.iter()
                        .map(|d| expm_derivative(n, &a, &scaled(n, d, -t)))
                        .collect(),
                );
            }
        }
    }
    (es, des)
}

/// The step of `times` if they are evenly spaced from 0 (to 1e-9 of their span): their exponentials then
/// follow by products from one step's.
fn even_step(times: &[f64]) -> Option<f64> {
    let t0 = times.first().copied().unwrap_or(0.0);
    let span = times.last().copied().unwrap_or(0.0) - t0;
    let step = if times.len() > 1 {
        span / (times.len() - 1) as f64
    } else {
        0.0
    };
    let even = (times.iter().enumerate())
        .all(|(j, &t)| (t - t0 - j as f64 * step).abs() <= 1e-9 * span.max(1e-9));
    (even && t0 == 0.0).then_some(step)
}

/// A demonstration's clock: the rollout at `τ = rate · max(0, t − shift)` is compared with the sample at t.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Clock {
    shift: f64,
    rate: f64,
}

impl Clock {
    const IDENTITY: Clock = Clock {
        shift: 0.0,
        rate: 1.0,
    };

    fn tau(&self, t: f64) -> f64 {
        self.rate * (t - self.shift).max(0.0)
    }
}

/// `e^{−Kτ_j}` at the clock's times (and derivatives in the latent parameters), from the propagators at
/// `rate · t_j` (evenly spaced if the samples are): `e^{−K rate (t − shift)} = e^{−K rate t} e^{K rate shift}`.
fn clocked_propagators(
    n: usize,
    k: &Matn,
    dk: &[Matn],
    times: &[f64],
    clock: Clock,
) -> (Vec<Matn>, Vec<Vec<Matn>>) {
    let scaled_times: Vec<f64> = times.iter().map(|t| clock.rate * t).collect();
    let (mut es, mut des) = propagators(n, k, dk, &scaled_times);
    if clock.shift == 0.0 {
        return (es, des);
    }
    let back = clock.rate * clock.shift;
    let a = scaled(n, k, back);
    let e_shift = expm(n, &a);
    let de_shift: Vec<Matn> = dk
        .iter()
        .map(|d| expm_derivative(n, &a, &scaled(n, d, back)))
        .collect();
    for (j, &t) in times.iter().enumerate() {
        if t <= clock.shift {
            es[j] = identity(n);
            if let Some(d) = des.get_mut(j) {
                d.iter_mut().for_each(|m| *m = ZERO_MAT);
            }
            continue;
        }
        if let Some(d) = des.get_mut(j) {
            for (m, dm) in d.iter_mut().enumerate() {
                let mut next = mat_mul(n, dm, &e_shift);
                add_into(n, &mut next, &mat_mul(n, &es[j], &de_shift[m]));
                *dm = next;
            }
        }
        es[j] = mat_mul(n, &es[j], &e_shift);
    }
    (es, des)
}

/// For evenly spaced samples from time 0: the propagators `E_j = e^{−Kτ_j}` of [`clocked_propagators`] and
/// the derivatives of `E_j y₀` in each latent parameter, by `u_j = E₁u_{j−1}`,
/// `∂u_j = ∂E₁ u_{j−1} + E₁ ∂u_{j−1}` from `u_0 = e^{K·rate·shift} y₀` (powers of E₁ commute); none otherwise.
fn clocked_vector_derivatives(
    n: usize,
    k: &Matn,
    dk: &[Matn],
    times: &[f64],
    clock: Clock,
    y0: &Vecn,
) -> Option<(Vec<Matn>, Vec<Vec<Vecn>>)> {
    let len = times.len();
    let scaled_times: Vec<f64> = times.iter().map(|t| clock.rate * t).collect();
    let step = even_step(&scaled_times)?;
    let a1 = scaled(n, k, -step);
    let e1 = expm(n, &a1);
    let de1: Vec<Matn> = (dk.iter())
        .map(|d| expm_derivative(n, &a1, &scaled(n, d, -step)))
        .collect();
    let (e_shift, mut u, mut du) = if clock.shift == 0.0 {
        (identity(n), *y0, vec![ZERO; dk.len()])
    } else {
        let back = clock.rate * clock.shift;
        let a = scaled(n, k, back);
        let e_shift = expm(n, &a);
        let du = (dk.iter())
            .map(|d| mat_vec(n, &expm_derivative(n, &a, &scaled(n, d, back)), y0))
            .collect();
        (e_shift, mat_vec(n, &e_shift, y0), du)
    };
    let mut power = identity(n);
    let (mut es, mut dys) = (Vec::with_capacity(len), Vec::with_capacity(len));
    for (j, &t) in times.iter().enumerate() {
        if j > 0 {
            for (m, d) in du.iter_mut().enumerate() {
                *d = add(&mat_vec(n, &de1[m], &u), &mat_vec(n, &e1, d));
            }
            u = mat_vec(n, &e1, &u);
            power = mat_mul(n, &power, &e1);
        }
        if clock.shift != 0.0 && t <= clock.shift {
            es.push(identity(n));
            dys.push(vec![ZERO; dk.len()]);
        } else {
            es.push(if clock.shift == 0.0 {
                power
            } else {
                mat_mul(n, &power, &e_shift)
            });
            dys.push(du.clone());
        }
    }
    Some((es, dys))
}

impl Problem<'_> {
    fn decode(&self, theta: &[f64]) -> Option<(ShearFlow, Matn)> {
        let Layout { n, free, .. } = self.layout;
        let layers = self
            .directions
            .iter()
            .enumerate()
            .map(|(k, (direction, shears))| ShearLayer {
                direction: direction.clone(),
                shears: shears.clone(),
                profiles: (0..n - 1)
                    .map(|j| {
                        let at = self.layout.spline(k, j);
                        full_coefficients(&theta[at..at + free])
                    })
                    .collect(),
            })
            .collect();
        let flow = ShearFlow::new(n, self.knots, layers).ok()?;
        let k = latent_matrix(n, self.data.k0, &theta[self.layout.latent()]);
        k.iter().all(|x| x.is_finite()).then_some((flow, k))
    }

    /// The penalties on each spline's free coefficients as (difference stencil, weight): `β ∫ t''²` and
    /// `β₁ ∫ t'²` on the grid, `Σ (Δ²c)²/step³` and `Σ (Δc)²/step`.
    fn penalties(&self) -> [(&'static [f64], f64); 2] {
        let step = self.knots.step;
        let settings = self.data.settings;
        [
            (&[1.0, -2.0, 1.0], settings.smoothing / step.powi(3)),
            (&[-1.0, 1.0], settings.shear / step),
        ]
    }

    /// Demonstration i's clock (the identity without clocks).
    fn clock(&self, theta: &[f64], i: usize) -> Clock {
        if i >= self.layout.demos {
            return Clock::IDENTITY;
        }
        Clock {
            shift: theta[self.layout.shift(i)],
            rate: theta[self.layout.pace(i)].exp(),
        }
    }

    /// Weights of the clocks' penalties `w_s Σ shift² + w_σ Σ σ²`: mild, they only keep the clocks to what
    /// the data asks for (`shift_penalty / T²`, `pace_penalty`).
    fn clock_weights(&self) -> (f64, f64) {
        let settings = self.data.settings;
        (
            settings.shift_penalty / (self.data.duration * self.data.duration),
            settings.pace_penalty,
        )
    }

    fn clock_penalty(&self, theta: &[f64]) -> f64 {
        let (ws, wp) = self.clock_weights();
        (0..self.layout.demos)
            .map(|i| {
                ws * theta[self.layout.shift(i)].powi(2) + wp * theta[self.layout.pace(i)].powi(2)
            })
            .sum()
    }

    fn roughness(&self, theta: &[f64]) -> f64 {
        let free = self.layout.free;
        let mut sum = 0.0;
        for (stencil, weight) in self.penalties() {
            for s in 0..self.layout.splines() {
                let x = &theta[s * free..(s + 1) * free];
                sum += weight
                    * x.windows(stencil.len())
                        .map(|w| {
                            w.iter()
                                .zip(stencil)
                                .map(|(a, b)| a * b)
                                .sum::<f64>()
                                .powi(2)
                        })
                        .sum::<f64>();
            }
        }
        sum
    }

    /// `(Φ, mean squared residual)` over every sample.
    fn evaluate(&self, theta: &[f64]) -> Option<(f64, f64)> {
        let (flow, k) = self.decode(theta)?;
        let n = self.layout.n;
        let origin = point(flow.origin());
        let mut sse = 0.0;
        let mut points = Vec::new();
        for (i, path) in self.data.paths.iter().enumerate() {
            match self.target {
                Target::Rollout => {
                    let start = sub(&flow.forward(&path.z[..n]), &origin);
                    let clock = self.clock(theta, i);
                    let (es, _) = clocked_propagators(n, &k, &[], &path.times, clock);
                    points.clear();
                    points.extend(es.iter().map(|e| add(&origin, &mat_vec(n, e, &start))));
                    flow.shift_many(&mut points, -1.0);
                    for (j, z) in points.iter().enumerate() {
                        sse += norm2(&sub(z, &point(&path.z[j * n..(j + 1) * n])));
                    }
                }
                Target::Shooting { horizon } => {
                    points.clear();
                    points.extend((0..path.len()).map(|j| point(&path.z[j * n..(j + 1) * n])));
                    flow.shift_many(&mut points, 1.0);
                    let mut cache = ExpCache::default();
                    for j in 0..path.len() {
                        let Some(to) = shooting_partner(path, j, horizon) else {
                            continue;
                        };
                        let e = cache.get(n, &k, path.times[to] - path.times[j]);
                        let (from, arrive) = (sub(&points[j], &origin), sub(&points[to], &origin));
                        sse += norm2(&sub(&mat_vec(n, &e, &from), &arrive));
                    }
                }
            }
        }
        let mse = sse / self.data.total.max(1) as f64;
        let total = mse / self.data.norm + self.roughness(theta) + self.clock_penalty(theta);
        self.last_mse.set(mse);
        total.is_finite().then_some((total, mse))
    }

    /// `∂φ(z)/∂θ` (flow parameters only): layer k's output moves by `v_j B_i(s_k)` per coefficient, carried
    /// to the end by `G_k = J_{L−1} ⋯ J_{k+1}`.
    fn point_derivative(&self, flow: &ShearFlow, z: &Vecn, trace: &mut Vec<LayerTrace>) -> Sparse {
        let n = self.layout.n;
        flow.forward_trace(z, trace);
        let mut out = Vec::with_capacity(trace.len() * (n - 1) * 5);
        let mut g = identity(n);
        for k in (0..trace.len()).rev() {
            let tr = &trace[k];
            for j in 0..n - 1 {
                let gv = mat_vec(n, &g, flow.shear(k, j));
                for q in 0..4 {
                    let weight = tr.local.value_weight(q);
                    for (i, wf) in self.layout.full_to_free(k, j, tr.local.first + q) {
                        if wf != 0.0 {
                            out.push((i, scale(&gv, weight * wf)));
                        }
                    }
                }
            }
            // G ← G (I + w aᵀ).
            let gw = mat_vec(n, &g, &tr.w);
            let a = flow.direction(k);
            for r in 0..n {
                for c in 0..n {
                    g[r * n + c] += gw[r] * a[c];
                }
            }
        }
        out
    }

    /// Adds `∂φ⁻¹(q)/∂θ` at fixed q (the direct dependence of a rollout point on the coefficients along its
    /// inverse path, in `trace` from [`ShearFlow::inverse_trace`]) to `row`; returns `Dφ⁻¹(q)`.
    fn inverse_derivative(&self, flow: &ShearFlow, trace: &[LayerTrace], row: &mut Row) -> Matn {
        let n = self.layout.n;
        // H_k = D(ψ_0 ∘ … ∘ ψ_{k−1}), ψ_k = φ_k⁻¹.
        let mut hk = identity(n);
        for (k, tr) in trace.iter().enumerate() {
            for j in 0..n - 1 {
                let hv = mat_vec(n, &hk, flow.shear(k, j));
                for q in 0..4 {
                    let weight = -tr.local.value_weight(q);
                    for (i, wf) in self.layout.full_to_free(k, j, tr.local.first + q) {
                        row.add(i, &hv, weight * wf);
                    }
                }
            }
            let hw = mat_vec(n, &hk, &tr.w);
            let a = flow.direction(k);
            for r in 0..n {
                for c in 0..n {
                    hk[r * n + c] -= hw[r] * a[c];
                }
            }
        }
        hk
    }

    /// The samples of a demonstration of `len` samples this call's Gauss–Newton matrix uses: every
    /// `stride`-th from a shifting offset, and the end point.
    fn picks(&self, len: usize, offset: usize) -> Vec<usize> {
        let stride = self
            .data
            .total
            .div_ceil(self.data.settings.gn_samples.max(1))
            .max(1);
        let mut out: Vec<usize> = (offset % stride..len).step_by(stride).collect();
        if out.last() != Some(&(len - 1)) {
            out.push(len - 1);
        }
        out
    }

    fn rollout_terms(
        &self,
        flow: &ShearFlow,
        k: &Matn,
        dk: &[Matn],
        theta: &[f64],
        offset: usize,
    ) -> Accumulator {
        let n = self.layout.n;
        let p = self.layout.len();
        let flow_len = self.layout.flow_len();
        let origin = point(flow.origin());
        let mut trace = Vec::new();
        let d_origin = self.point_derivative(flow, &ZERO, &mut trace);
        let mut acc = Accumulator::new(p);
        let mut row = Row::new(n, p);
        let mut coupling = Coupling::new(p);
        for (i, path) in self.data.paths.iter().enumerate() {
            let d_start = self.point_derivative(flow, &point(&path.z[..n]), &mut trace);
            let start = sub(&flow.forward(&path.z[..n]), &origin);
            let clock = self.clock(theta, i);
            // From n = 4 on, the derivatives of the rollout's latent points rather than of the matrices
            // (the same values up to rounding, n times cheaper); 2-D/3-D keep the matrices, bit for bit.
            let vectors = (n >= THIN_FROM_DIM)
                .then(|| clocked_vector_derivatives(n, k, dk, &path.times, clock, &start))
                .flatten();
            let (es, des, dys) = match vectors {
                Some((es, dys)) => (es, Vec::new(), dys),
                None => {
                    let (es, des) = clocked_propagators(n, k, dk, &path.times, clock);
                    (es, des, Vec::new())
                }
            };
            for j in self.picks(path.len(), offset) {
                acc.samples += 1;
                let e = &es[j];
                let y = mat_vec(n, e, &start);
                let z = flow.inverse_trace(&add(&origin, &y), &mut trace);
                let h = self.inverse_derivative(flow, &trace, &mut row);
                if dys.is_empty() {
                    for (m, de) in des[j].iter().enumerate() {
                        row.add(flow_len + m, &mat_vec(n, &h, &mat_vec(n, de, &start)), 1.0);
                    }
                } else {
                    for (m, dy) in dys[j].iter().enumerate() {
                        row.add(flow_len + m, &mat_vec(n, &h, dy), 1.0);
                    }
                }
                // ∂q/∂τ = −K e^{−Kτ} y₀ with ∂τ/∂shift = −rate and ∂τ/∂σ = τ after the shift.
                if i < self.layout.demos && path.times[j] > clock.shift {
                    let dq = mat_vec(n, &h, &mat_vec(n, k, &y));
                    row.add(self.layout.shift(i), &dq, clock.rate);
                    row.add(self.layout.pace(i), &dq, -clock.tau(path.times[j]));
                }
                // ∂q = E ∂φ(z₀) + (I − E) ∂φ(0): couplings A = H E, B = H − A.
                let a = mat_mul(n, &h, e);
                let b = sub_mat(n, &h, &a);
                let r = sub(&point(&path.z[j * n..(j + 1) * n]), &z);
                coupling.add(n, &row, &a, &b, &r);
                acc.add_row(&mut row, &r);
            }
            coupling.flush(n, &mut acc, &d_start, &d_origin);
        }
        acc
    }

    fn shooting_terms(
        &self,
        flow: &ShearFlow,
        k: &Matn,
        dk: &[Matn],
        horizon: f64,
        offset: usize,
    ) -> Accumulator {
        let n = self.layout.n;
        let p = self.layout.len();
        let flow_len = self.layout.flow_len();
        let origin = point(flow.origin());
        let mut trace = Vec::new();
        let d_origin = self.point_derivative(flow, &ZERO, &mut trace);
        let mut acc = Accumulator::new(p);
        let mut row = Row::new(n, p);
        let mut coupling = Coupling::new(p);
        let zero = ZERO_MAT;
        // `e^{−Kτ}` and its derivatives for the last τ: evenly spaced samples repeat it, and in n-D the
        // n² derivatives (each a 2n×2n exponential) would otherwise dominate the fit.
        let mut cached: Option<(f64, Matn, Vec<Matn>)> = None;
        for path in self.data.paths {
            for j in self.picks(path.len(), offset) {
                acc.samples += 1;
                let Some(to) = shooting_partner(path, j, horizon) else {
                    continue;
                };
                let dt = path.times[to] - path.times[j];
                let (from_z, to_z) = (
                    point(&path.z[j * n..(j + 1) * n]),
                    point(&path.z[to * n..(to + 1) * n]),
                );
                if cached.as_ref().is_none_or(|(t, _, _)| *t != dt) {
                    let minus_kt = scaled(n, k, -dt);
                    let des = (dk.iter())
                        .map(|dkm| expm_derivative(n, &minus_kt, &scaled(n, dkm, -dt)))
                        .collect();
                    cached = Some((dt, expm(n, &minus_kt), des));
                }
                let (_, e, des) = cached.as_ref().expect("just computed");
                let e = *e;
                let from = sub(&flow.forward(&from_z[..n]), &origin);
                let arrive = sub(&flow.forward(&to_z[..n]), &origin);
                // Prediction e^{−Kτ}(φ(z_from) − φ(0)) against φ(z_to) − φ(0).
                for (i, v) in self.point_derivative(flow, &from_z, &mut trace) {
                    row.add(i, &mat_vec(n, &e, &v), 1.0);
                }
                for (i, v) in self.point_derivative(flow, &to_z, &mut trace) {
                    row.add(i, &v, -1.0);
                }
                for (m, de) in des.iter().enumerate() {
                    row.add(flow_len + m, &mat_vec(n, de, &from), 1.0);
                }
                // Through the goal: (I − E)·∂φ(0) enters the prediction minus the arrival, i.e. −(E − I)
                // from the prediction and +I from the arrival: B = I − E.
                let b = sub_mat(n, &identity(n), &e);
                let r = sub(&arrive, &mat_vec(n, &e, &from));
                coupling.add(n, &row, &zero, &b, &r);
                acc.add_row(&mut row, &r);
            }
            coupling.flush(n, &mut acc, &Vec::new(), &d_origin);
        }
        acc
    }

    /// The Gauss–Newton matrix on this call's subset of samples.
    fn gauss_newton_on_subset(&self, theta: &[f64]) -> GaussNewton {
        let (flow, k) = self.decode(theta).expect("iterates decode");
        let n = self.layout.n;
        let dk = latent_derivatives(n, self.data.k0, &theta[self.layout.latent()]);
        let offset = self.offset.get();
        self.offset.set(offset + 1);
        let acc = match self.target {
            Target::Rollout => self.rollout_terms(&flow, &k, &dk, theta, offset),
            Target::Shooting { horizon } => self.shooting_terms(&flow, &k, &dk, horizon, offset),
        };
        let (mut h, mut g) = acc.into_matrices(self.data.norm);
        self.add_roughness(theta, &mut h, &mut g);
        let (ws, wp) = self.clock_weights();
        for i in 0..self.layout.demos {
            for (at, w) in [(self.layout.shift(i), ws), (self.layout.pace(i), wp)] {
                h[(at, at)] += w;
                g[at] -= w * theta[at];
            }
        }
        GaussNewton { h, g }
    }

    /// The penalties are quadratic forms `w |Dθ|²` (D: differences along each spline): their exact
    /// Gauss–Newton terms.
    fn add_roughness(&self, theta: &[f64], h: &mut DMatrix<f64>, g: &mut DVector<f64>) {
        let free = self.layout.free;
        for (stencil, w) in self.penalties() {
            let width = stencil.len();
            for s in 0..self.layout.splines() {
                for i in 0..(free + 1).saturating_sub(width) {
                    let at = s * free + i;
                    let d: f64 = (0..width).map(|q| stencil[q] * theta[at + q]).sum();
                    for a in 0..width {
                        g[at + a] -= w * stencil[a] * d;
                        for b in 0..width {
                            h[(at + a, at + b)] += w * stencil[a] * stencil[b];
                        }
                    }
                }
            }
        }
    }
}

impl LeastSquares for Problem<'_> {
    fn objective(&self, theta: &[f64]) -> Option<f64> {
        self.evaluate(theta).map(|(total, _)| total)
    }
    fn gauss_newton(&self, theta: &[f64]) -> GaussNewton {
        self.gauss_newton_on_subset(theta)
    }
}

/// `e^{−Kτ}` for repeated τ (the shooting horizon spans the same number of evenly spaced samples).
#[derive(Default)]
struct ExpCache {
    last: Option<(f64, Matn)>,
}

impl ExpCache {
    fn get(&mut self, n: usize, k: &Matn, tau: f64) -> Matn {
        match self.last {
            Some((t, e)) if t == tau => e,
            _ => {
                let e = expm(n, &scaled(n, k, -tau));
                self.last = Some((tau, e));
                e
            }
        }
    }
}

/// A spline's full coefficients from its free ones (natural ends).
fn full_coefficients(free: &[f64]) -> Vec<f64> {
    let m = free.len();
    let mut c = Vec::with_capacity(m + 2);
    c.push(2.0 * free[0] - free[1]);
    c.extend_from_slice(free);
    c.push(2.0 * free[m - 1] - free[m - 2]);
    c
}

/// The free coefficients of the same spline on a grid with twice the pieces (exact knot insertion: the
/// cubic B-spline of the coarse grid is `(B'_{m−2} + 4B'_{m−1} + 6B'_m + 4B'_{m+1} + B'_{m+2})/8` on the
/// fine one, centred at `m = 2i − 1`).
fn refine(free: &[f64]) -> Vec<f64> {
    let c = full_coefficients(free);
    let last = c.len() - 1;
    let mut fine = Vec::with_capacity(2 * last + 1);
    for m in 0..=2 * last - 2 {
        let v = if m % 2 == 0 {
            let i = m / 2;
            0.5 * (c[i] + c[i + 1])
        } else {
            let i = m.div_ceil(2);
            (c[i - 1] + 6.0 * c[i] + c[i + 1]) / 8.0
        };
        fine.push(v);
    }
    // `fine` holds c'_0 … c'_{2M+2}; the free ones are c'_1 … c'_{2M+1}.
    fine[1..fine.len() - 1].to_vec()
}

/// `K = k₀(I + BBᵀ) + Ω` from `[B (lower, row by row), Ω (upper, row by row)]`.
fn latent_matrix(n: usize, k0: f64, p: &[f64]) -> Matn {
    let (b, omega) = split_latent(n, p);
    let mut k = ZERO_MAT;
    for r in 0..n {
        for c in 0..n {
            let bb: f64 = (0..n).map(|m| b[r * n + m] * b[c * n + m]).sum();
            let eye = if r == c { 1.0 } else { 0.0 };
            k[r * n + c] = k0 * (eye + bb) + omega[r * n + c];
        }
    }
    k
}

/// `∂K/∂p_m` for each latent parameter m.
fn latent_derivatives(n: usize, k0: f64, p: &[f64]) -> Vec<Matn> {
    let (b, _) = split_latent(n, p);
    let mut out = Vec::with_capacity(n * n);
    for r in 0..n {
        for c in 0..=r {
            // d(BBᵀ)/dB_rc = E_rc Bᵀ + B E_cr.
            let mut d = ZERO_MAT;
            for x in 0..n {
                d[r * n + x] += k0 * b[x * n + c];
                d[x * n + r] += k0 * b[x * n + c];
            }
            out.push(d);
        }
    }
    for r in 0..n {
        for c in r + 1..n {
            let mut d = ZERO_MAT;
            d[r * n + c] = 1.0;
            d[c * n + r] = -1.0;
            out.push(d);
        }
    }
    out
}

fn split_latent(n: usize, p: &[f64]) -> (Matn, Matn) {
    let mut b = ZERO_MAT;
    let mut omega = ZERO_MAT;
    let mut idx = 0;
    for r in 0..n {
        for c in 0..=r {
            b[r * n + c] = p[idx];
            idx += 1;
        }
    }
    for r in 0..n {
        for c in r + 1..n {
            omega[r * n + c] = p[idx];
            omega[c * n + r] = -p[idx];
            idx += 1;
        }
    }
    (b, omega)
}

/// The sample `horizon` seconds after sample `j` (the last one if the demonstration ends before), or
/// none at the end.
fn shooting_partner(path: &Trajectory, j: usize, horizon: f64) -> Option<usize> {
    let target = path.times[j] + horizon;
    let to = (j + path.times[j..].partition_point(|&t| t < target)).min(path.len() - 1);
    (to > j).then_some(to)
}

/// The median duration of the demonstrations (seconds).
fn median_duration(paths: &[Trajectory]) -> f64 {
    let mut d: Vec<f64> = paths.iter().map(Trajectory::duration).collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(0.0)
}

impl<'a> Data<'a> {
    /// The trajectories with their scale: the median duration (which sets k₀) and the mean |z|².
    fn new(paths: &'a [Trajectory], settings: &'a FlowSettings) -> Self {
        let duration = median_duration(paths).max(1e-3);
        let total: usize = paths.iter().map(Trajectory::len).sum();
        let norm = (paths.iter().flat_map(|p| p.z.iter()))
            .map(|x| x * x)
            .sum::<f64>()
            / total.max(1) as f64;
        Data {
            paths,
            settings,
            k0: settings.rate_floor * 50f64.ln() / duration,
            norm: norm.max(f64::MIN_POSITIVE),
            total,
            duration,
        }
    }
}

/// From this dimension on the fit uses at most [`THIN_SAMPLES`] samples of each demonstration, evenly spaced
/// in time: the Gauss–Newton matrices' exponential derivatives are n² matrices per sample (by products from
/// one step's only for evenly spaced samples), and joint-space demonstrations are smooth at that spacing.
const THIN_FROM_DIM: usize = 4;
const THIN_SAMPLES: usize = 200;

/// Every k-th sample of `path` (at most [`THIN_SAMPLES`]); samples that are not evenly spaced in time (a
/// recording's stamps jitter) are first interpolated linearly onto as many evenly spaced times over the
/// same duration.
fn thin(path: &Trajectory) -> Trajectory {
    let len = path.len();
    let stride = len.div_ceil(THIN_SAMPLES).max(1);
    let n = path.z.len() / len.max(1);
    if len > 1 && even_step(&path.times).is_none() {
        return evenly_resampled(path, n, (len - 1) / stride + 1);
    }
    // Evenly spaced picks keep evenly spaced samples (their exponentials follow by products from one
    // step); the last stride − 1 samples, at rest at the goal, may be left out.
    let picks: Vec<usize> = (0..len).step_by(stride).collect();
    Trajectory {
        times: picks.iter().map(|&j| path.times[j]).collect(),
        z: picks
            .iter()
            .flat_map(|&j| path.z[j * n..(j + 1) * n].iter().copied())
            .collect(),
    }
}

/// `path` (at least 2 samples, times increasing from 0) linearly interpolated at `count` evenly spaced
/// times from 0 to its last sample's.
fn evenly_resampled(path: &Trajectory, n: usize, count: usize) -> Trajectory {
    let count = count.max(2);
    let step = path.times[path.len() - 1] / (count - 1) as f64;
    let mut z = Vec::with_capacity(count * n);
    let mut i = 0;
    let times: Vec<f64> = (0..count).map(|j| j as f64 * step).collect();
    for &t in &times {
        while i + 2 < path.len() && path.times[i + 1] <= t {
            i += 1;
        }
        let (t0, t1) = (path.times[i], path.times[i + 1]);
        let w = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let (a, b) = (
            &path.z[i * n..(i + 1) * n],
            &path.z[(i + 1) * n..(i + 2) * n],
        );
        z.extend(a.iter().zip(b).map(|(a, b)| a + w * (b - a)));
    }
    Trajectory { times, z }
}

/// A coordinate of the principal basis below this share of the largest second moment (a tenth of its
/// spread) gets no ridge directions of its own (the shears still move it).
const SUBSPACE_SHARE: f64 = 1e-2;

/// From 4-D on, the orthonormal directions along which the samples spread (eigenvectors of `mean z zᵀ`
/// with at least [`SUBSPACE_SHARE`] of the largest eigenvalue, at least two, largest first, each signed so
/// that its largest coordinate is positive): the ridge directions are spread in their span
/// ([`ShearFlow::directions_in`]). Below 4-D, or when the samples fill the space, the standard basis.
fn principal_basis(paths: &[Trajectory], n: usize) -> Vec<Vec<f64>> {
    let standard = || {
        (0..n)
            .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
            .collect()
    };
    if n < THIN_FROM_DIM {
        return standard();
    }
    let mut moment = DMatrix::<f64>::zeros(n, n);
    for z in paths.iter().flat_map(|p| p.z.chunks_exact(n)) {
        let z = DVector::from_column_slice(z);
        moment += &z * z.transpose();
    }
    let eigen = moment.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eigen.eigenvalues[j].total_cmp(&eigen.eigenvalues[i]));
    let largest = eigen.eigenvalues[order[0]];
    let kept: Vec<usize> = order
        .iter()
        .enumerate()
        .take_while(|&(rank, &i)| rank < 2 || eigen.eigenvalues[i] >= SUBSPACE_SHARE * largest)
        .map(|(_, &i)| i)
        .collect();
    tracing::debug!(
        "ridge directions in a {}-D principal subspace of {n}-D data",
        kept.len()
    );
    if kept.len() == n || !largest.is_finite() || largest <= 0.0 {
        return standard();
    }
    kept.iter()
        .map(|&i| {
            let u = eigen.eigenvectors.column(i);
            let m = u.iamax();
            let sign = if u[m] < 0.0 { -1.0 } else { 1.0 };
            u.iter().map(|x| sign * x).collect()
        })
        .collect()
}

/// Fits the flow model to the trajectories (scaled coordinates), deterministically; `on_step` sees every
/// accepted step. A cancelled fit returns where it stopped.
pub fn fit_flow(
    paths: &[Trajectory],
    n: usize,
    settings: &FlowSettings,
    cancel: &Cancel,
    on_step: &mut dyn FnMut(FlowStep),
) -> FlowFit {
    let thinned;
    let paths = if n >= THIN_FROM_DIM {
        thinned = paths.iter().map(thin).collect::<Vec<_>>();
        &thinned[..]
    } else {
        paths
    };
    let data = Data::new(paths, settings);
    let basis = principal_basis(paths, n);
    let duration = data.duration;
    let levels = settings.level_segments();
    let problem_for = |target: Target, segments: usize, turn: f64| Problem {
        data: &data,
        directions: ShearFlow::directions_in(&basis, n, settings.layers, turn),
        target,
        layout: Layout {
            n,
            layers: settings.layers,
            free: segments + 1,
            demos: if settings.clocks { paths.len() } else { 0 },
        },
        knots: Knots::symmetric(settings.radius, segments),
        offset: Cell::new(0),
        last_mse: Cell::new(f64::NAN),
    };
    let stopping = |max_iter: usize| Stopping {
        max_iter,
        tolerance: settings.tolerance,
    };
    let mut iterations = 0;
    let mut run =
        |problem: &Problem<'_>, theta: Vec<f64>, max_iter: usize, stage: Stage, start: usize| {
            let m = minimise(
                problem,
                theta,
                stopping(max_iter),
                cancel,
                &mut |iteration, objective| {
                    on_step(FlowStep {
                        stage,
                        start,
                        iteration,
                        objective,
                        rms: problem.last_mse.get().sqrt(),
                    })
                },
            );
            iterations += m.iterations;
            m
        };
    // The coarsest level from each start (directions turned by half a radian each); the best goes on.
    let mut best: Option<(f64, f64, Vec<f64>)> = None;
    for start in 0..settings.starts.max(1) {
        let turn = 0.5 * start as f64;
        let mut theta = vec![0.0; problem_for(Target::Rollout, levels[0], turn).layout.len()];
        if settings.shooting > 0.0 && settings.shooting_iterations > 0 {
            let horizon = settings.shooting * duration;
            let problem = problem_for(Target::Shooting { horizon }, levels[0], turn);
            theta = run(
                &problem,
                theta,
                settings.shooting_iterations,
                Stage::Shooting,
                start,
            )
            .theta;
        }
        let problem = problem_for(Target::Rollout, levels[0], turn);
        let segments = levels[0];
        let m = run(
            &problem,
            theta,
            settings.iterations,
            Stage::Rollout { segments },
            start,
        );
        if best
            .as_ref()
            .is_none_or(|(objective, _, _)| m.objective < *objective)
        {
            best = Some((m.objective, turn, m.theta));
        }
    }
    let (_, turn, mut theta) = best.expect("at least one start");
    let mut last = problem_for(Target::Rollout, levels[0], turn);
    for level in 1..levels.len() {
        theta = refine_all(&theta, n, settings.layers, levels[level - 1]);
        let segments = levels[level];
        let problem = problem_for(Target::Rollout, segments, turn);
        theta = run(
            &problem,
            theta,
            settings.iterations,
            Stage::Rollout { segments },
            0,
        )
        .theta;
        last = problem;
    }
    let problem = last;
    let (flow, k) = problem.decode(&theta).expect("accepted iterates decode");
    let (objective, mse) = problem
        .evaluate(&theta)
        .expect("accepted iterates evaluate");
    FlowFit {
        flow,
        latent: ContractingNet::linear(n, k[..n * n].to_vec()).expect("finite K"),
        objective,
        trajectory_mse: mse,
        iterations,
    }
}

/// The exact rollout of `ż = Jφ(z)⁻¹ (−K(φ(z) − φ(0)))` from `z₀` at `times` (seconds from the start):
/// `φ⁻¹(φ(0) + e^{−Kt}(φ(z₀) − φ(0)))`. `latent` must be linear (`−Kz`, no hidden units), as every
/// flow fit's is.
pub fn closed_form_rollout(
    flow: &ShearFlow,
    latent: &ContractingNet,
    z0: &[f64],
    times: &[f64],
) -> Vec<Vecn> {
    let n = flow.dim();
    let k = matrix(latent.k());
    let origin = point(flow.origin());
    let start = sub(&flow.forward(z0), &origin);
    let (es, _) = propagators(n, &k, &[], times);
    let mut points: Vec<Vecn> = es
        .iter()
        .map(|e| add(&origin, &mat_vec(n, e, &start)))
        .collect();
    flow.shift_many(&mut points, -1.0);
    points
}

fn matrix(m: &[f64]) -> Matn {
    let mut out = ZERO_MAT;
    out[..m.len()].copy_from_slice(m);
    out
}

/// Every spline of θ refined to twice its pieces; the latent parameters are kept.
fn refine_all(theta: &[f64], n: usize, layers: usize, segments: usize) -> Vec<f64> {
    let free = segments + 1;
    let splines = layers * (n - 1);
    let mut out = Vec::with_capacity(splines * (2 * segments + 1) + n * n);
    for s in 0..splines {
        out.extend(refine(&theta[s * free..(s + 1) * free]));
    }
    out.extend_from_slice(&theta[splines * free..]);
    out
}

fn point(x: &[f64]) -> Vecn {
    let mut p = ZERO;
    p[..x.len()].copy_from_slice(x);
    p
}

fn identity(n: usize) -> Matn {
    let mut m = ZERO_MAT;
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

fn scaled(n: usize, m: &Matn, s: f64) -> Matn {
    let mut out = ZERO_MAT;
    for i in 0..n * n {
        out[i] = m[i] * s;
    }
    out
}

// Element-wise operations keep the padding beyond n at zero (0·s, 0 ± 0).
fn scale(v: &Vecn, s: f64) -> Vecn {
    v.map(|x| x * s)
}

fn add(a: &Vecn, b: &Vecn) -> Vecn {
    std::array::from_fn(|c| a[c] + b[c])
}

fn sub(a: &Vecn, b: &Vecn) -> Vecn {
    std::array::from_fn(|c| a[c] - b[c])
}

/// `aᵀb` over every coordinate: the padding adds exact zeros, so the sum is that of the first n terms in
/// order (as for n = 2 in the 3-slot arrays this replaced).
fn dot(a: &Vecn, b: &Vecn) -> f64 {
    dot_n::<MAX_DIM>(a, b)
}

/// `aᵀb` over the first N coordinates, left to right.
#[inline(always)]
fn dot_n<const N: usize>(a: &Vecn, b: &Vecn) -> f64 {
    let mut s = a[0] * b[0];
    for c in 1..N {
        s += a[c] * b[c];
    }
    s
}

fn norm2(a: &Vecn) -> f64 {
    dot(a, a)
}

fn add_into(n: usize, a: &mut Matn, b: &Matn) {
    for i in 0..n * n {
        a[i] += b[i];
    }
}

fn sub_mat(n: usize, a: &Matn, b: &Matn) -> Matn {
    let mut out = ZERO_MAT;
    for i in 0..n * n {
        out[i] = a[i] - b[i];
    }
    out
}

fn mat_vec(n: usize, m: &Matn, v: &Vecn) -> Vecn {
    let mut out = ZERO;
    for r in 0..n {
        out[r] = (0..n).map(|c| m[r * n + c] * v[c]).sum();
    }
    out
}

/// `mᵀ v`.
fn mat_t_vec(n: usize, m: &Matn, v: &Vecn) -> Vecn {
    let mut out = ZERO;
    for c in 0..n {
        out[c] = (0..n).map(|r| m[r * n + c] * v[r]).sum();
    }
    out
}

fn mat_mul(n: usize, a: &Matn, b: &Matn) -> Matn {
    let mut out = ZERO_MAT;
    for r in 0..n {
        for c in 0..n {
            out[r * n + c] = (0..n).map(|k| a[r * n + k] * b[k * n + c]).sum();
        }
    }
    out
}

/// `aᵀ b`.
fn mat_t_mul(n: usize, a: &Matn, b: &Matn) -> Matn {
    let mut out = ZERO_MAT;
    for r in 0..n {
        for c in 0..n {
            out[r * n + c] = (0..n).map(|k| a[k * n + r] * b[k * n + c]).sum();
        }
    }
    out
}

/// `e^A` of an n×n matrix (row-major), by nalgebra's Padé approximant with scaling and squaring (fixed-size
/// matrices in 2-D and 3-D, as these results were first computed; dynamic ones beyond).
pub(crate) fn expm(n: usize, a: &Matn) -> Matn {
    let mut out = ZERO_MAT;
    if n == 2 {
        let e = Matrix2::from_row_slice(&a[..4]).exp();
        for r in 0..2 {
            for c in 0..2 {
                out[r * 2 + c] = e[(r, c)];
            }
        }
    } else if n == 3 {
        let e = Matrix3::from_row_slice(&a[..9]).exp();
        for r in 0..3 {
            for c in 0..3 {
                out[r * 3 + c] = e[(r, c)];
            }
        }
    } else {
        let e = DMatrix::from_row_slice(n, n, &a[..n * n]).exp();
        for r in 0..n {
            for c in 0..n {
                out[r * n + c] = e[(r, c)];
            }
        }
    }
    out
}

/// The Fréchet derivative `d/dε e^{A + εD}` at ε = 0: the upper-right block of `exp([[A, D], [0, A]])`.
fn expm_derivative(n: usize, a: &Matn, d: &Matn) -> Matn {
    let mut out = ZERO_MAT;
    if n == 2 {
        let mut big = Matrix4::zeros();
        for r in 0..2 {
            for c in 0..2 {
                big[(r, c)] = a[r * 2 + c];
                big[(r + 2, c + 2)] = a[r * 2 + c];
                big[(r, c + 2)] = d[r * 2 + c];
            }
        }
        let e = big.exp();
        for r in 0..2 {
            for c in 0..2 {
                out[r * 2 + c] = e[(r, c + 2)];
            }
        }
    } else if n == 3 {
        let mut big = Matrix6::zeros();
        for r in 0..3 {
            for c in 0..3 {
                big[(r, c)] = a[r * 3 + c];
                big[(r + 3, c + 3)] = a[r * 3 + c];
                big[(r, c + 3)] = d[r * 3 + c];
            }
        }
        let e = big.exp();
        for r in 0..3 {
            for c in 0..3 {
                out[r * 3 + c] = e[(r, c + 3)];
            }
        }
    } else {
        let mut big = DMatrix::zeros(2 * n, 2 * n);
        for r in 0..n {
            for c in 0..n {
                big[(r, c)] = a[r * n + c];
                big[(r + n, c + n)] = a[r * n + c];
                big[(r, c + n)] = d[r * n + c];
            }
        }
        let e = big.exp();
        for r in 0..n {
            for c in 0..n {
                out[r * n + c] = e[(r, c + n)];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two demonstrations in `n` dimensions that bulge away from the straight line to the goal.
    fn arcs(n: usize) -> Vec<Trajectory> {
        (0..2)
            .map(|k| {
                let (mut times, mut z) = (Vec::new(), Vec::new());
                for j in 0..200 {
                    let tau = j as f64 / 199.0;
                    let s = 1.0 - tau * tau * (3.0 - 2.0 * tau);
                    let bulge = 0.4 * (std::f64::consts::PI * tau).sin();
                    let start = [0.9, 0.1 + 0.2 * k as f64];
                    times.push(2.0 * tau);
                    z.extend([s * start[0] - bulge * 0.3, s * start[1] + bulge]);
                    for c in 2..n {
                        z.push(0.3 / (c - 1) as f64 * s + 0.2 * bulge);
                    }
                }
                Trajectory { times, z }
            })
            .collect()
    }

    fn small() -> FlowSettings {
        FlowSettings {
            layers: 4,
            segments: 8,
            levels: 2,
            iterations: 15,
            shooting_iterations: 5,
            gn_samples: 150,
            ..FlowSettings::default()
        }
    }

    /// The Gauss–Newton gradient over all samples is the objective's gradient (−½ ∂Φ/∂θ), for both
    /// targets, in 2-D, 3-D and 4-D (the latent points' derivatives), and for unevenly spaced samples.
    #[test]
    fn gauss_newton_gradient_matches_the_objective() {
        for n in [2, 3, 4] {
            let mut paths = arcs(n);
            // Uneven times in the second demonstration: the per-sample exponential path.
            for (j, t) in paths[1].times.iter_mut().enumerate() {
                *t += 0.001 * (j as f64).sin().abs() * (j > 0) as u8 as f64;
            }
            let settings = FlowSettings {
                gn_samples: 10_000,
                shear: 1e-3,
                ..small()
            };
            let total = paths.iter().map(Trajectory::len).sum();
            let data = Data {
                paths: &paths,
                settings: &settings,
                k0: 1.5,
                norm: 0.3,
                total,
                duration: 2.0,
            };
            for target in [Target::Rollout, Target::Shooting { horizon: 0.3 }] {
                let layout = Layout {
                    n,
                    layers: settings.layers,
                    free: settings.segments + 1,
                    demos: paths.len(),
                };
                let problem = Problem {
                    data: &data,
                    directions: ShearFlow::default_directions(n, settings.layers),
                    target,
                    layout,
                    knots: Knots::symmetric(settings.radius, settings.segments),
                    offset: Cell::new(0),
                    last_mse: Cell::new(f64::NAN),
                };
                let theta: Vec<f64> = (0..layout.len())
                    .map(|i| 0.05 * ((i * 13) as f64 * 0.7).sin())
                    .collect();
                let gn = problem.gauss_newton(&theta);
                for k in (0..layout.len()).step_by(5).chain([layout.len() - 1]) {
                    let eps = 1e-6;
                    let (mut tp, mut tm) = (theta.clone(), theta.clone());
                    tp[k] += eps;
                    tm[k] -= eps;
                    let fd = (problem.objective(&tp).unwrap() - problem.objective(&tm).unwrap())
                        / (2.0 * eps);
                    assert!(
                        (fd + 2.0 * gn.g[k]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "n = {n}, {target:?}, parameter {k}: {fd} vs {}",
                        -2.0 * gn.g[k]
                    );
                }
                // The matrix is symmetric positive semidefinite by construction.
                let eig = gn.h.clone().symmetric_eigen().eigenvalues;
                assert!(eig.min() > -1e-9 * eig.max(), "{target:?}: {}", eig.min());
            }
        }
    }

    #[test]
    fn refinement_keeps_the_spline() {
        let coarse = Knots::symmetric(1.3, 4);
        let fine = Knots::symmetric(1.3, 8);
        let free = [0.3, -0.2, 0.5, 0.1, -0.4];
        let (c, f) = (full_coefficients(&free), full_coefficients(&refine(&free)));
        assert_eq!(f.len(), fine.coefficients());
        for k in -40..=40 {
            let s = k as f64 * 0.05;
            let (a, da, _) = coarse.locate(s).eval(&c);
            let (b, db, _) = fine.locate(s).eval(&f);
            assert!(
                (a - b).abs() < 1e-14 && (da - db).abs() < 1e-12,
                "at {s}: {a} vs {b}"
            );
        }
    }

    #[test]
    fn the_principal_basis_spans_the_plane_of_planar_data_in_seven_dimensions() {
        // A curve in the plane of u = (1, 1, 0, …)/√2 and w = e₄, with a small wobble along e₆ (2 % of the
        // spread: below the 10 % that earns directions of its own).
        let n = 7;
        let s = 0.5f64.sqrt();
        let z: Vec<f64> = (0..300)
            .flat_map(|j| {
                let t = j as f64 / 299.0;
                let (a, b) = (
                    0.8 * (1.0 - t) * (3.0 * t).cos(),
                    0.5 * (1.0 - t) * (5.0 * t).sin(),
                );
                [s * a, s * a, 0.0, 0.0, b, 0.012 * (9.0 * t).sin(), 0.0]
            })
            .collect();
        let path = Trajectory {
            times: (0..300).map(|j| 0.01 * j as f64).collect(),
            z,
        };
        let basis = principal_basis(std::slice::from_ref(&path), n);
        assert_eq!(basis.len(), 2);
        for u in &basis {
            let norm: f64 = u.iter().map(|x| x * x).sum();
            assert!((norm - 1.0).abs() < 1e-12);
            // Inside the plane: no component along e₂, e₃, e₅, e₆ (e₅ only by the wobble's correlation).
            assert!(u[2].abs() + u[3].abs() + u[6].abs() < 1e-12, "{u:?}");
            assert!((u[0] - u[1]).abs() < 1e-9, "{u:?}");
        }
        // Data that fills the space, and 3-D data, keep the standard basis (the n-D direction sets).
        let full = Trajectory {
            times: (0..50).map(|j| 0.01 * j as f64).collect(),
            z: (0..50 * n)
                .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
                .collect(),
        };
        assert_eq!(principal_basis(std::slice::from_ref(&full), n).len(), n);
        assert_eq!(principal_basis(std::slice::from_ref(&path), 3).len(), 3);
    }

    #[test]
    fn jittered_joint_space_samples_are_thinned_onto_an_even_grid() {
        let n = 4;
        // 450 samples at about 100 Hz with ±3 ms of jitter, moving linearly in time.
        let times: Vec<f64> = (0..450)
            .map(|j| (0.01 * j as f64 + 0.003 * ((j * 7919 % 13) as f64 / 6.0 - 1.0)).max(0.0))
            .collect();
        let along = |t: f64| [0.5 - 0.2 * t, 0.1 * t, -0.3 + 0.05 * t, 0.7 * t];
        let path = Trajectory {
            z: times.iter().flat_map(|&t| along(t)).collect(),
            times: times.clone(),
        };
        assert!(even_step(&path.times).is_none());
        let thinned = thin(&path);
        let step = even_step(&thinned.times).expect("evenly spaced");
        assert_eq!(thinned.len(), 150);
        assert!((step * 149.0 - times[449]).abs() < 1e-12);
        for (t, z) in thinned.times.iter().zip(thinned.z.chunks_exact(n)) {
            let want = along(*t);
            assert!(
                z.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12),
                "{z:?} vs {want:?}"
            );
        }
        // Evenly spaced samples are picked, not interpolated.
        let even = Trajectory {
            times: (0..450).map(|j| 0.01 * j as f64).collect(),
            z: path.z.clone(),
        };
        let picked = thin(&even);
        assert_eq!(picked.z[n..2 * n], path.z[3 * n..4 * n]);
    }

    #[test]
    fn fit_is_deterministic_and_follows_the_arcs() {
        for n in [2, 3] {
            let paths = arcs(n);
            let a = fit_flow(&paths, n, &small(), Cancel::never(), &mut |_| {});
            let b = fit_flow(&paths, n, &small(), Cancel::never(), &mut |_| {});
            assert_eq!(a.flow, b.flow);
            assert_eq!(a.latent, b.latent);
            let untrained = fit_flow(
                &paths,
                n,
                &FlowSettings {
                    iterations: 0,
                    shooting_iterations: 0,
                    ..small()
                },
                Cancel::never(),
                &mut |_| {},
            );
            assert!(
                a.trajectory_mse < 0.2 * untrained.trajectory_mse,
                "{n}-D: {} vs {}",
                a.trajectory_mse,
                untrained.trajectory_mse
            );
        }
    }

    #[test]
    fn settings_are_validated() {
        assert!(FlowSettings::default().validate().is_ok());
        let odd = FlowSettings {
            segments: 30,
            levels: 3,
            ..FlowSettings::default()
        };
        assert!(matches!(
            odd.validate(),
            Err(FlowSettingsError::Segments { .. })
        ));
        let none = FlowSettings {
            layers: 0,
            ..FlowSettings::default()
        };
        assert!(matches!(
            none.validate(),
            Err(FlowSettingsError::Layers { .. })
        ));
        assert_eq!(FlowSettings::default().level_segments(), vec![8, 16, 32]);
    }
}
