//! Contraction certificates (docs/learning.md, "Certificate of the network" and "What the flow's certificate proves") and their independent verification.
//!
//! A certificate claims `sym(M J(z)) ⪯ −λ M` for every `z`, where `J(z) = −K + Σ d_i(z) w_i u_iᵀ` and
//! `d_i ∈ (0, 1/4]`. The verifier never trusts a stored number: it recomputes every matrix from the network
//! parameters, the metric `M`, the rate `λ` and (for the polynomial certificate) the stored `P_i`, and takes
//! eigenvalues with nalgebra's `SymmetricEigen`.
//!
//! **Margin.** Both methods reduce to one number, the *margin*: the largest eigenvalue of a matrix that
//! must be negative definite. A certificate verifies only if `margin < −tolerance`, where the tolerance
//! bounds the floating-point error of forming those matrices and their eigenvalues:
//! `tolerance = ROUND_OFF_FACTOR · ε · (h + n + 2) · scale`, with `scale` the sum of the Frobenius norms of
//! every term that enters (`‖M‖‖K‖`, `¼‖M‖‖w_i‖‖u_i‖`, `λ‖M‖`, `‖P_i‖`). Backward-stable symmetric
//! eigenvalue solvers are accurate to a small multiple of `ε‖A‖`, and forming `A` from `h + n + 2` terms adds
//! at most that many roundings per entry; the factor 1024 leaves two orders of magnitude beyond that.

use crate::flow::ShearFlow;
use crate::net::ContractingNet;
use crate::warp::Warp;
use nalgebra::{DMatrix, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Multiple of machine epsilon in the verification tolerance (see the module documentation).
pub const ROUND_OFF_FACTOR: f64 = 1024.0;
/// The vertex check enumerates 2^h slope vectors; beyond this it is too slow to be a routine check.
pub const MAX_VERTEX_HIDDEN: usize = 16;
/// Upper end of the slope box: σ'(x) = σ(x)(1 − σ(x)) ≤ 1/4.
pub const MAX_SLOPE: f64 = 0.25;
/// A warp layer `z + Vᵀtanh(Az + c)` is certified only if `‖V‖₂‖A‖₂` (with round-off charged) is at most
/// this: below 1 the layer is a diffeomorphism; the gap keeps the bounds on `Jφ` and `M_z` finite and
/// meaningful (the fit keeps layers at ≤ 0.9 by construction).
pub const MAX_LAYER_LIPSCHITZ: f64 = 0.999;

/// A flow layer is certified a diffeomorphism only if its skew `Σ_j |aᵀv_j| γ_j` (round-off charged; 0 in
/// exact arithmetic for orthogonal shear directions) is at most this: then `s ↦ aᵀφ_k` has slope ≥ 1/2.
pub const MAX_FLOW_SKEW: f64 = 0.5;

/// How the certificate covers the slope box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum CertificateMethod {
    /// Check every vertex `d ∈ {0, 1/4}^h` (exact: the condition is affine in `d`, so convex in it).
    Vertex,
    /// Matrices `P_i ⪰ 0`, `P_i ⪰ ¼ sym(M w_i u_iᵀ)` with `sym(−MK) + Σ P_i ⪯ −λM` (row-major n×n each).
    Polynomial {
        /// `P_i` for each hidden unit `i`, row-major n×n, in scaled coordinates.
        p: Vec<Vec<f64>>,
    },
}

/// Which kind of [`CertificateMethod`] a report or an error is about (serialised and printed as `vertex` or
/// `polynomial`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MethodKind {
    /// Every vertex of the slope box checked.
    Vertex,
    /// Matrices `P_i` that bound each hidden unit's term.
    Polynomial,
}

impl std::fmt::Display for MethodKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MethodKind::Vertex => "vertex",
            MethodKind::Polynomial => "polynomial",
        })
    }
}

impl CertificateMethod {
    /// Which kind of method this is, without its data.
    pub fn kind(&self) -> MethodKind {
        match self {
            CertificateMethod::Vertex => MethodKind::Vertex,
            CertificateMethod::Polynomial { .. } => MethodKind::Polynomial,
        }
    }
}

/// What a model file stores: the metric, the rate and how the slope box is covered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// M, row-major n×n, symmetric positive definite (scaled coordinates).
    pub metric: Vec<f64>,
    /// λ in 1/s: `|z(t)|_M ≤ exp(−λ t) |z(0)|_M`.
    pub rate: f64,
    /// How the slope box is covered (`method` plus its data, flattened into this object).
    #[serde(flatten)]
    pub method: CertificateMethod,
}

/// The result of a successful verification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CertificateReport {
    /// λ in 1/s, as certified.
    pub rate: f64,
    /// Largest eigenvalue that had to be negative (negative: contracting with room to spare).
    pub margin: f64,
    /// The method that verified.
    pub method: MethodKind,
    /// M, row-major.
    pub metric: Vec<f64>,
    /// The recomputed bounds of the warp, for a warped model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warp: Option<WarpBounds>,
    /// The recomputed bounds of the flow, for a flow model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow: Option<FlowBounds>,
}

impl CertificateReport {
    /// Bounds of the singular values of the change of coordinates (`[1, 1]` without one).
    fn coordinate_bounds(&self) -> Option<[f64; 2]> {
        self.warp
            .as_ref()
            .map(|b| b.jacobian_singular_values)
            .or(self.flow.as_ref().map(|b| b.jacobian_singular_values))
    }

    /// A bound `κ` with `|z(t)| ≤ κ e^{−λt} |z(0)|` for every trajectory, in scaled goal-relative
    /// coordinates: `√cond(M)` in a constant metric, `√cond(M_z)` (its uniform bound) with a change of
    /// coordinates.
    pub fn overshoot(&self) -> f64 {
        let m = DMatrix::from_row_slice(
            (self.metric.len() as f64).sqrt() as usize,
            (self.metric.len() as f64).sqrt() as usize,
            &self.metric,
        );
        let eig = SymmetricEigen::new(m).eigenvalues;
        let cond_m = eig.max() / eig.min();
        let ratio = self.coordinate_bounds().map_or(1.0, |[lo, hi]| hi / lo);
        cond_m.sqrt() * ratio
    }

    /// What the verified certificate proves, one statement per line, and nothing more.
    pub fn statements(&self) -> Vec<String> {
        let mut out = Vec::new();
        let latent = match (&self.warp, &self.flow) {
            (None, None) => {
                out.push(format!(
                    "f contracts at rate {:.6} 1/s in the constant metric M: |δz(t)|_M ≤ e^(−λt)|δz(0)|_M for any two trajectories",
                    self.rate
                ));
                false
            }
            (Some(b), _) => {
                out.push(format!(
                    "φ is a global C¹ diffeomorphism of Rⁿ: {} residual layers, each with Lipschitz bound ≤ {MAX_LAYER_LIPSCHITZ} (Banach fixed point)",
                    b.layer_lipschitz.len()
                ));
                true
            }
            (None, Some(b)) => {
                out.push(format!(
                    "φ is a global C¹ diffeomorphism of Rⁿ: {} ridge shears, each inverted exactly (skew ≤ {:.1e})",
                    b.layer_slopes.len(),
                    b.layer_skew.iter().copied().fold(0.0, f64::max)
                ));
                true
            }
        };
        if latent {
            out.push(format!(
                "the latent field g contracts at rate {:.6} 1/s in the constant metric M",
                self.rate
            ));
            if let Some([lo, hi]) = self.coordinate_bounds() {
                let [m_lo, m_hi] = self
                    .warp
                    .as_ref()
                    .map(|b| b.metric_eigenvalues)
                    .or(self.flow.as_ref().map(|b| b.metric_eigenvalues))
                    .unwrap_or([1.0, 1.0]);
                out.push(format!(
                    "f contracts at the same rate in the metric M_z = Jφ(z)ᵀ M Jφ(z), uniformly bounded: singular values of Jφ in [{lo:.3e}, {hi:.3e}], eigenvalues of M_z in [{m_lo:.3e}, {m_hi:.3e}] for every z (condition ≤ {:.3e})",
                    m_hi / m_lo
                ));
            }
        }
        out.push(format!(
            "f(goal) = 0 and every trajectory converges to the goal: |x(t) − goal| ≤ {:.3e} · e^(−{:.6} t) |x(0) − goal|",
            self.overshoot(),
            self.rate
        ));
        out
    }
}

/// What the certificate of a warp states, recomputed by [`warp_bounds`]: with `L_k` the Lipschitz bound of
/// layer `k`'s residual, the singular values of `Jφ(z)` lie in `[Π(1 − L_k), Π(1 + L_k)]` for every z,
/// so the state-dependent metric `M_z = Jφ(z)ᵀ M Jφ(z)` has eigenvalues in
/// `[λ_min(M) Π(1 − L_k)², λ_max(M) Π(1 + L_k)²]` everywhere: uniformly bounded and positive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarpBounds {
    /// Per layer: an upper bound of `‖V_k‖₂ ‖A_k‖₂` that includes the round-off of the SVD.
    pub layer_lipschitz: Vec<f64>,
    /// `[Π(1 − L_k), Π(1 + L_k)]`: bounds of the singular values of `Jφ` over Rⁿ.
    pub jacobian_singular_values: [f64; 2],
    /// Bounds of the eigenvalues of `M_z` over Rⁿ.
    pub metric_eigenvalues: [f64; 2],
    /// Their ratio: a bound of the condition number of `M_z` over Rⁿ.
    pub metric_condition: f64,
}

/// What the certificate of a flow states, recomputed by [`flow_bounds`]. Layer k's Jacobian is
/// `I + w aᵀ` with `|w| ≤ Σ_j |v_j| γ_j` (γ_j: the spline slope bound) and its inverse
/// `I − w aᵀ/(1 + aᵀw)` with `|aᵀw| ≤ skew_k`, so the singular values of `Jφ(z)` lie in
/// `[Π 1/(1 + σ_k/(1 − skew_k)), Π (1 + σ_k)]` for every z, `σ_k = |a_k| Σ_j |v_j| γ_j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlowBounds {
    /// Per layer: an upper bound of `|w| |a|` over Rⁿ.
    pub layer_slopes: Vec<f64>,
    /// Per layer: an upper bound of `Σ_j |aᵀv_j| γ_j` (must be ≤ [`MAX_FLOW_SKEW`]).
    pub layer_skew: Vec<f64>,
    /// Bounds of the singular values of `Jφ` over Rⁿ.
    pub jacobian_singular_values: [f64; 2],
    /// Bounds of the eigenvalues of `M_z = JφᵀMJφ` over Rⁿ.
    pub metric_eigenvalues: [f64; 2],
    /// Their ratio: a bound of the condition number of `M_z` over Rⁿ.
    pub metric_condition: f64,
}

/// The change of coordinates in front of the certified field `g`, with the bounds a model file stores
/// for it (which [`verify_model`] recomputes and compares).
#[derive(Debug, Clone, Copy)]
pub enum Coordinates<'a> {
    /// `f = g` (the paper's model).
    Identity,
    /// Invertible residual layers.
    Residual {
        /// The warp.
        warp: &'a Warp,
        /// The bounds the model file stores for it (`None` if it stores none).
        stored: Option<&'a WarpBounds>,
    },
    /// Ridge shears.
    Shear {
        /// The flow.
        flow: &'a ShearFlow,
        /// The bounds the model file stores for it (`None` if it stores none).
        stored: Option<&'a FlowBounds>,
    },
}

/// Whether a stored bound may be larger or smaller than the recomputed one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    /// An upper bound: the stored value must not be smaller.
    Upper,
    /// A lower bound: the stored value must not be larger.
    Lower,
}

/// One number a model file claims about its change of coordinates, beside the recomputed one.
#[derive(Debug, Clone, PartialEq)]
struct Claim {
    name: String,
    stored: f64,
    recomputed: f64,
    side: Side,
}

impl Claim {
    fn new(name: impl Into<String>, stored: f64, recomputed: f64, side: Side) -> Claim {
        Claim {
            name: name.into(),
            stored,
            recomputed,
            side,
        }
    }

    /// A stored bound may be looser than the recomputed one, never tighter (beyond the last digits a
    /// decomposition on another machine may differ in).
    fn check(&self) -> Result<(), CertificateError> {
        let slack = 1e-9;
        let ok = match self.side {
            Side::Upper => self.stored >= self.recomputed * (1.0 - slack),
            Side::Lower => self.stored <= self.recomputed * (1.0 + slack),
        };
        if ok {
            Ok(())
        } else {
            Err(CertificateError::WarpBoundsMismatch {
                name: self.name.clone(),
                stored: self.stored,
                recomputed: self.recomputed,
            })
        }
    }
}

/// The bounds both kinds of change of coordinates state over Rⁿ: the singular values of `Jφ`, the eigenvalues
/// of `M_z` and its condition number.
trait MetricRange {
    fn ranges(&self) -> ([f64; 2], [f64; 2], f64);
}

impl MetricRange for WarpBounds {
    fn ranges(&self) -> ([f64; 2], [f64; 2], f64) {
        let b = self;
        (
            b.jacobian_singular_values,
            b.metric_eigenvalues,
            b.metric_condition,
        )
    }
}

impl MetricRange for FlowBounds {
    fn ranges(&self) -> ([f64; 2], [f64; 2], f64) {
        let b = self;
        (
            b.jacobian_singular_values,
            b.metric_eigenvalues,
            b.metric_condition,
        )
    }
}

/// The claims shared by both kinds of change of coordinates.
fn range_claims<B: MetricRange>(stored: &B, recomputed: &B) -> Vec<Claim> {
    let ((s_j, s_m, s_c), (r_j, r_m, r_c)) = (stored.ranges(), recomputed.ranges());
    vec![
        Claim::new("jacobian_singular_values[0]", s_j[0], r_j[0], Side::Lower),
        Claim::new("jacobian_singular_values[1]", s_j[1], r_j[1], Side::Upper),
        Claim::new("metric_eigenvalues[0]", s_m[0], r_m[0], Side::Lower),
        Claim::new("metric_eigenvalues[1]", s_m[1], r_m[1], Side::Upper),
        Claim::new("metric_condition", s_c, r_c, Side::Upper),
    ]
}

/// Why a certificate does not verify; the model then has no guarantee of convergence.
#[derive(Debug, Error, PartialEq)]
pub enum CertificateError {
    /// The model was fitted without the constraint and carries no certificate.
    #[error("the model carries no contraction certificate (it was fitted without the contraction constraints)")]
    Missing,
    /// A matrix has the wrong size, a non-finite or asymmetric entry, the rate is not positive and finite, or
    /// the stored bounds do not match the model's layers.
    #[error("malformed certificate: {0}")]
    Malformed(String),
    /// The metric `M` is not positive definite beyond round-off.
    #[error("the metric M is not positive definite (smallest eigenvalue {min_eigenvalue:e}, tolerance {tolerance:e})")]
    MetricNotPositiveDefinite {
        /// The smallest eigenvalue of `M`.
        min_eigenvalue: f64,
        /// Round-off tolerance it had to exceed.
        tolerance: f64,
    },
    /// The certified condition fails: its margin is not below `−tolerance`.
    #[error("the {method} certificate does not hold: margin {margin:e} is not below −{tolerance:e} (rate {rate})")]
    NotContracting {
        /// The method checked.
        method: MethodKind,
        /// Largest eigenvalue of the matrix that had to be negative definite.
        margin: f64,
        /// Round-off tolerance the margin had to clear.
        tolerance: f64,
        /// λ in 1/s, as claimed.
        rate: f64,
    },
    /// A warp layer is not certified invertible: its Lipschitz bound exceeds [`MAX_LAYER_LIPSCHITZ`].
    #[error("warp layer {layer} is not certified invertible: ‖V‖₂‖A‖₂ ≤ {lipschitz} is not at most {MAX_LAYER_LIPSCHITZ}")]
    WarpNotInvertible {
        /// Index of the layer.
        layer: usize,
        /// Its bound `‖V‖₂‖A‖₂`, round-off charged.
        lipschitz: f64,
    },
    /// A change of coordinates without stored bounds, or stored bounds without a change of coordinates.
    #[error("the model has a change of coordinates (warp or flow) but no stored bounds for it, or bounds without one")]
    WarpBoundsMissing,
    /// A flow layer is not certified invertible: its skew exceeds [`MAX_FLOW_SKEW`].
    #[error("flow layer {layer} is not certified invertible: its skew {skew} is not at most {MAX_FLOW_SKEW}")]
    FlowNotInvertible {
        /// Index of the layer.
        layer: usize,
        /// Its skew `Σ_j |aᵀv_j| γ_j`, round-off charged.
        skew: f64,
    },
    /// A stored bound is tighter than the one recomputed from the parameters (beyond a relative 1e-9).
    #[error("stored bound {name} = {stored} is better than the recomputed {recomputed}")]
    WarpBoundsMismatch {
        /// Name of the bound, e.g. `metric_condition`.
        name: String,
        /// The value in the model file.
        stored: f64,
        /// The value recomputed from the parameters.
        recomputed: f64,
    },
    /// The vertex method was asked for a network with more than [`MAX_VERTEX_HIDDEN`] hidden units.
    #[error("the vertex check enumerates 2^h vertices and is limited to h ≤ {MAX_VERTEX_HIDDEN}; this network has h = {hidden}")]
    TooManyVertices {
        /// Hidden units of the network.
        hidden: usize,
    },
}

fn mat(n: usize, data: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(n, n, data)
}

fn sym(a: &DMatrix<f64>) -> DMatrix<f64> {
    (a + a.transpose()) * 0.5
}

/// Largest eigenvalue of the symmetric matrix `a`.
pub fn max_eigenvalue(a: &DMatrix<f64>) -> f64 {
    SymmetricEigen::new(a.clone()).eigenvalues.max()
}

/// Smallest eigenvalue of the symmetric matrix `a`.
pub fn min_eigenvalue(a: &DMatrix<f64>) -> f64 {
    SymmetricEigen::new(a.clone()).eigenvalues.min()
}

/// `¼ sym(M w_i u_iᵀ)`: the largest contribution hidden unit `i` can make to `sym(M J)`.
pub(crate) fn unit_term(net: &ContractingNet, m: &DMatrix<f64>, i: usize) -> DMatrix<f64> {
    let n = net.dim();
    let w = DMatrix::from_column_slice(n, 1, net.w_row(i));
    let u = DMatrix::from_row_slice(1, n, net.u_col(i));
    sym(&(m * w * u)) * MAX_SLOPE
}

fn frob(data: &[f64]) -> f64 {
    data.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The verification tolerance for a network, metric and rate (module documentation).
pub fn tolerance(net: &ContractingNet, metric: &[f64], rate: f64, p: &[Vec<f64>]) -> f64 {
    let m = frob(metric);
    let mut scale = m * frob(net.k()) + rate.abs() * m;
    for i in 0..net.hidden() {
        scale += MAX_SLOPE * m * frob(net.w_row(i)) * frob(net.u_col(i));
    }
    scale += p.iter().map(|pi| frob(pi)).sum::<f64>();
    ROUND_OFF_FACTOR * f64::EPSILON * (net.hidden() + net.dim() + 2) as f64 * scale
}

fn check_matrix(name: &str, data: &[f64], n: usize) -> Result<(), CertificateError> {
    if data.len() != n * n {
        return Err(CertificateError::Malformed(format!(
            "{name} has {} entries, expected {}",
            data.len(),
            n * n
        )));
    }
    if data.iter().any(|v| !v.is_finite()) {
        return Err(CertificateError::Malformed(format!(
            "{name} has a non-finite entry"
        )));
    }
    for r in 0..n {
        for c in 0..r {
            if data[r * n + c] != data[c * n + r] {
                return Err(CertificateError::Malformed(format!(
                    "{name} is not symmetric (entry {r},{c})"
                )));
            }
        }
    }
    Ok(())
}

/// Recomputes the certificate from the parameters alone; `Ok` only when it holds beyond round-off.
pub fn verify(
    net: &ContractingNet,
    cert: &Certificate,
) -> Result<CertificateReport, CertificateError> {
    let n = net.dim();
    check_matrix("metric M", &cert.metric, n)?;
    if !(cert.rate.is_finite() && cert.rate > 0.0) {
        return Err(CertificateError::Malformed(format!(
            "rate must be positive and finite, got {}",
            cert.rate
        )));
    }
    let m = mat(n, &cert.metric);
    let no_p = Vec::new();
    let p = match &cert.method {
        CertificateMethod::Polynomial { p } => p,
        CertificateMethod::Vertex => &no_p,
    };
    let tol = tolerance(net, &cert.metric, cert.rate, p);
    let min_m = min_eigenvalue(&m);
    if min_m <= tol {
        return Err(CertificateError::MetricNotPositiveDefinite {
            min_eigenvalue: min_m,
            tolerance: tol,
        });
    }
    let margin = match &cert.method {
        CertificateMethod::Vertex => vertex_margin(net, &m, cert.rate)?,
        CertificateMethod::Polynomial { p } => polynomial_margin(net, &m, cert.rate, p)?,
    };
    if margin < -tol {
        Ok(CertificateReport {
            rate: cert.rate,
            margin,
            method: cert.method.kind(),
            metric: cert.metric.clone(),
            warp: None,
            flow: None,
        })
    } else {
        Err(CertificateError::NotContracting {
            method: cert.method.kind(),
            margin,
            tolerance: tol,
            rate: cert.rate,
        })
    }
}

/// `‖X‖₂` of a rows×n matrix plus the round-off bound of its SVD (module documentation).
fn spectral_norm_bound(rows: usize, n: usize, data: &[f64]) -> f64 {
    if rows == 0 {
        return 0.0;
    }
    let sigma = DMatrix::from_row_slice(rows, n, data)
        .singular_values()
        .max();
    sigma + ROUND_OFF_FACTOR * f64::EPSILON * (rows + n) as f64 * frob(data)
}

/// Recomputes the warp's bounds from its parameters and the metric `M` of `g`'s certificate; an error if
/// a layer is not certified invertible.
pub fn warp_bounds(warp: &Warp, metric: &[f64]) -> Result<WarpBounds, CertificateError> {
    let n = warp.dim();
    check_matrix("metric M", metric, n)?;
    let mut layer_lipschitz = Vec::with_capacity(warp.layers().len());
    let (mut lo, mut hi) = (1.0f64, 1.0f64);
    for (k, l) in warp.layers().iter().enumerate() {
        let lip = spectral_norm_bound(l.hidden, n, &l.v) * spectral_norm_bound(l.hidden, n, &l.a);
        if lip.is_nan() || lip > MAX_LAYER_LIPSCHITZ {
            return Err(CertificateError::WarpNotInvertible {
                layer: k,
                lipschitz: lip,
            });
        }
        lo *= 1.0 - lip;
        hi *= 1.0 + lip;
        layer_lipschitz.push(lip);
    }
    let (metric_eigenvalues, metric_condition) = metric_range(metric, n, lo, hi);
    Ok(WarpBounds {
        layer_lipschitz,
        jacobian_singular_values: [lo, hi],
        metric_condition,
        metric_eigenvalues,
    })
}

/// Eigenvalue bounds of `JφᵀMJφ` from the singular-value bounds of `Jφ` and the metric M.
fn metric_range(metric: &[f64], n: usize, lo: f64, hi: f64) -> ([f64; 2], f64) {
    let eig = SymmetricEigen::new(mat(n, metric)).eigenvalues;
    let range = [eig.min() * lo * lo, eig.max() * hi * hi];
    (range, range[1] / range[0])
}

/// Recomputes the flow's bounds from its parameters and the metric `M` of `g`'s certificate; an error if a
/// layer is not certified invertible. Every product is charged its rounding (a relative 1e-12 per bound,
/// far above the few ulps of error the sums can have).
pub fn flow_bounds(flow: &ShearFlow, metric: &[f64]) -> Result<FlowBounds, CertificateError> {
    let n = flow.dim();
    check_matrix("metric M", metric, n)?;
    let knots = flow.knots();
    let charge = 1.0 + 1e-12;
    let (mut lo, mut hi) = (1.0f64, 1.0f64);
    let mut layer_slopes = Vec::with_capacity(flow.layers().len());
    let mut layer_skew = Vec::with_capacity(flow.layers().len());
    for (k, layer) in flow.layers().iter().enumerate() {
        let a = &layer.direction;
        let (mut w, mut skew) = (0.0, 0.0);
        for (v, c) in layer.shears.iter().zip(&layer.profiles) {
            let gamma = knots.slope_bound(c);
            w += frob(v) * gamma;
            let dot: f64 = a.iter().zip(v).map(|(x, y)| x * y).sum();
            let rounding: f64 = a.iter().zip(v).map(|(x, y)| (x * y).abs()).sum::<f64>()
                * 4.0
                * n as f64
                * f64::EPSILON;
            skew += (dot.abs() + rounding) * gamma;
        }
        let slope = w * frob(a) * charge;
        let skew = skew * charge;
        if skew.is_nan() || skew > MAX_FLOW_SKEW {
            return Err(CertificateError::FlowNotInvertible { layer: k, skew });
        }
        hi *= 1.0 + slope;
        lo /= 1.0 + slope / (1.0 - skew);
        layer_slopes.push(slope);
        layer_skew.push(skew);
    }
    let (metric_eigenvalues, metric_condition) = metric_range(metric, n, lo, hi);
    Ok(FlowBounds {
        layer_slopes,
        layer_skew,
        jacobian_singular_values: [lo, hi],
        metric_eigenvalues,
        metric_condition,
    })
}

/// Recomputes the certificate of a model: `g`'s certificate by [`verify`] and, with a change of
/// coordinates, its bounds, which the stored bounds must not improve on.
pub fn verify_model(
    net: &ContractingNet,
    coordinates: Coordinates<'_>,
    cert: &Certificate,
) -> Result<CertificateReport, CertificateError> {
    let mut report = verify(net, cert)?;
    match coordinates {
        Coordinates::Identity => {}
        Coordinates::Residual {
            warp,
            stored: Some(stored),
        } => {
            let bounds = warp_bounds(warp, &cert.metric)?;
            if stored.layer_lipschitz.len() != bounds.layer_lipschitz.len() {
                return Err(CertificateError::Malformed(format!(
                    "{} stored layer bounds for {} warp layers",
                    stored.layer_lipschitz.len(),
                    bounds.layer_lipschitz.len()
                )));
            }
            let mut claims: Vec<Claim> = stored
                .layer_lipschitz
                .iter()
                .zip(&bounds.layer_lipschitz)
                .enumerate()
                .map(|(k, (&s, &r))| Claim::new(format!("layer_lipschitz[{k}]"), s, r, Side::Upper))
                .collect();
            claims.extend(range_claims(stored, &bounds));
            claims.iter().try_for_each(Claim::check)?;
            report.warp = Some(bounds);
        }
        Coordinates::Shear {
            flow,
            stored: Some(stored),
        } => {
            let bounds = flow_bounds(flow, &cert.metric)?;
            if stored.layer_slopes.len() != bounds.layer_slopes.len()
                || stored.layer_skew.len() != bounds.layer_skew.len()
            {
                return Err(CertificateError::Malformed(format!(
                    "{} stored layer bounds for {} flow layers",
                    stored.layer_slopes.len(),
                    bounds.layer_slopes.len()
                )));
            }
            let mut claims = Vec::new();
            for k in 0..bounds.layer_slopes.len() {
                claims.push(Claim::new(
                    format!("layer_slopes[{k}]"),
                    stored.layer_slopes[k],
                    bounds.layer_slopes[k],
                    Side::Upper,
                ));
                claims.push(Claim::new(
                    format!("layer_skew[{k}]"),
                    stored.layer_skew[k],
                    bounds.layer_skew[k],
                    Side::Upper,
                ));
            }
            claims.extend(range_claims(stored, &bounds));
            claims.iter().try_for_each(Claim::check)?;
            report.flow = Some(bounds);
        }
        Coordinates::Residual { stored: None, .. } | Coordinates::Shear { stored: None, .. } => {
            return Err(CertificateError::WarpBoundsMissing)
        }
    }
    Ok(report)
}

/// The sampled witness of a model with coordinates φ (a warp or a flow): [`sampled_witness`] of `g` at the
/// images `φ(z) − φ(0)` of the points, which `map` computes. Contraction of `f` in `M_z` at rate λ is
/// equivalent to that of `g` in `M`, so this is the same test, at the points where `g` is actually evaluated.
pub fn sampled_witness_mapped(
    net: &ContractingNet,
    map: impl Fn(&[f64], &mut [f64]),
    metric: &[f64],
    rate: f64,
    points: &[Vec<f64>],
) -> f64 {
    let images: Vec<Vec<f64>> = points
        .iter()
        .map(|z| {
            let mut y = vec![0.0; net.dim()];
            map(z, &mut y);
            y
        })
        .collect();
    sampled_witness(net, metric, rate, &images)
}

/// `max over d ∈ {0, 1/4}^h of λ_max(sym(M J(d)) + λM)`.
pub fn vertex_margin(
    net: &ContractingNet,
    m: &DMatrix<f64>,
    rate: f64,
) -> Result<f64, CertificateError> {
    let (n, h) = (net.dim(), net.hidden());
    if h > MAX_VERTEX_HIDDEN {
        return Err(CertificateError::TooManyVertices { hidden: h });
    }
    let mut d = vec![0.0; h];
    let mut jac = vec![0.0; n * n];
    let mut worst = f64::NEG_INFINITY;
    for mask in 0u32..(1u32 << h) {
        for (i, di) in d.iter_mut().enumerate() {
            *di = if mask & (1 << i) != 0 { MAX_SLOPE } else { 0.0 };
        }
        net.jacobian_at_slopes(&d, &mut jac);
        let a = sym(&(m * mat(n, &jac))) + m * rate;
        worst = worst.max(max_eigenvalue(&a));
    }
    Ok(worst)
}

/// The polynomial certificate's margin, sound even when the `P_i` conditions hold only up to round-off:
/// if `P_i ⪰ 0` and `P_i ⪰ ¼S_i` hold with shortfall `e_i ≥ 0` (their most negative eigenvalue), then
/// `P_i + e_i I` satisfies both exactly, so the margin is `λ_max(sym(−MK) + Σ P_i + λM) + Σ e_i`.
pub fn polynomial_margin(
    net: &ContractingNet,
    m: &DMatrix<f64>,
    rate: f64,
    p: &[Vec<f64>],
) -> Result<f64, CertificateError> {
    let (n, h) = (net.dim(), net.hidden());
    if p.len() != h {
        return Err(CertificateError::Malformed(format!(
            "{} P matrices for {h} hidden units",
            p.len()
        )));
    }
    let k = mat(n, net.k());
    let mut total = -sym(&(m * k)) + m * rate;
    let mut shortfall = 0.0;
    for (i, pi) in p.iter().enumerate() {
        check_matrix(&format!("P_{i}"), pi, n)?;
        let pm = mat(n, pi);
        let worst = min_eigenvalue(&pm).min(min_eigenvalue(&(&pm - unit_term(net, m, i))));
        shortfall += (-worst).max(0.0);
        total += pm;
    }
    Ok(max_eigenvalue(&total) + shortfall)
}

/// The sampled witness: `max over the points of λ_max(sym(M J(z)) + λM)`. A valid certificate implies a
/// negative witness; a positive witness refutes contraction in `M` at rate `λ`.
pub fn sampled_witness(
    net: &ContractingNet,
    metric: &[f64],
    rate: f64,
    points: &[Vec<f64>],
) -> f64 {
    let n = net.dim();
    let m = mat(n, metric);
    let (mut f, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
    let mut worst = f64::NEG_INFINITY;
    for z in points {
        net.eval_with_jacobian(z, &mut f, &mut jac);
        let a = sym(&(&m * mat(n, &jac))) + &m * rate;
        worst = worst.max(max_eigenvalue(&a));
    }
    worst
}

/// Seeded witness points in scaled coordinates: `per_radius` random directions at each radius
/// 10^-3, 10^-2.5, ..., 10^3 (near the goal, on the data, and far beyond it where the sigmoids saturate).
pub fn witness_points(n: usize, per_radius: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = Vec::new();
    for step in 0..=12 {
        let radius = 10f64.powf(-3.0 + 0.5 * step as f64);
        for _ in 0..per_radius {
            let dir: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let norm = frob(&dir).max(1e-12);
            points.push(dir.iter().map(|v| v * radius / norm).collect());
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity(n: usize) -> Vec<f64> {
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            m[i * n + i] = 1.0;
        }
        m
    }

    /// K = 2I, one unit with w = (1, 0), u = (4, 0): the slope term adds at most 1 to J₁₁, so
    /// sym(J) ⪯ −I: contracting at rate 0.5 in M = I.
    fn contracting() -> ContractingNet {
        ContractingNet::new(
            2,
            1,
            vec![2.0, 0.0, 0.0, 2.0],
            vec![1.0, 0.0],
            vec![4.0, 0.0],
            vec![0.5],
        )
        .unwrap()
    }

    /// The same but u = (12, 0): at the steepest point J₁₁ = −2 + 3 = +1, expanding.
    fn expanding() -> ContractingNet {
        ContractingNet::new(
            2,
            1,
            vec![2.0, 0.0, 0.0, 2.0],
            vec![1.0, 0.0],
            vec![12.0, 0.0],
            vec![0.0],
        )
        .unwrap()
    }

    #[test]
    fn vertex_check_accepts_contracting_and_rejects_expanding() {
        let cert = Certificate {
            metric: identity(2),
            rate: 0.5,
            method: CertificateMethod::Vertex,
        };
        let report = verify(&contracting(), &cert).unwrap();
        assert!((report.margin - (-0.5)).abs() < 1e-12, "{report:?}");
        assert_eq!(report.method, MethodKind::Vertex);
        let err = verify(&expanding(), &cert).unwrap_err();
        assert!(
            matches!(err, CertificateError::NotContracting { margin, .. } if margin > 1.0),
            "{err}"
        );
        // Exactly at the limit: rate 1 makes the worst eigenvalue 0, which must not verify.
        let tight = Certificate {
            metric: identity(2),
            rate: 1.0,
            method: CertificateMethod::Vertex,
        };
        assert!(verify(&contracting(), &tight).is_err());
    }

    #[test]
    fn polynomial_check_uses_the_stored_p_and_catches_bad_ones() {
        // ¼ sym(M w uᵀ) = diag(1, 0); P = diag(1, 0) is tight and gives sym(−K) + P = diag(−1, −2).
        let good = Certificate {
            metric: identity(2),
            rate: 0.5,
            method: CertificateMethod::Polynomial {
                p: vec![vec![1.0, 0.0, 0.0, 0.0]],
            },
        };
        let report = verify(&contracting(), &good).unwrap();
        assert!((report.margin + 0.5).abs() < 1e-12);
        // A P that is too small must be charged its shortfall: P = diag(0.5, 0) falls short of ¼S by 0.5,
        // so the margin is −1 + 0.5 = −0.5 (the exact worst case), not the −1 the bare sum would claim.
        let small = Certificate {
            metric: identity(2),
            rate: 0.5,
            method: CertificateMethod::Polynomial {
                p: vec![vec![0.5, 0.0, 0.0, 0.0]],
            },
        };
        let report = verify(&contracting(), &small).unwrap();
        assert!((report.margin + 0.5).abs() < 1e-12, "{report:?}");
        // The expanding net has no valid P at all; the natural candidate fails.
        let bad = Certificate {
            metric: identity(2),
            rate: 0.1,
            method: CertificateMethod::Polynomial {
                p: vec![vec![3.0, 0.0, 0.0, 0.0]],
            },
        };
        assert!(verify(&expanding(), &bad).is_err());
    }

    #[test]
    fn malformed_certificates_are_refused() {
        let asym = Certificate {
            metric: vec![1.0, 0.1, 0.0, 1.0],
            rate: 0.5,
            method: CertificateMethod::Vertex,
        };
        assert!(matches!(
            verify(&contracting(), &asym),
            Err(CertificateError::Malformed(_))
        ));
        let indefinite = Certificate {
            metric: vec![1.0, 0.0, 0.0, -1.0],
            rate: 0.5,
            method: CertificateMethod::Vertex,
        };
        assert!(matches!(
            verify(&contracting(), &indefinite),
            Err(CertificateError::MetricNotPositiveDefinite { .. })
        ));
        let zero_rate = Certificate {
            metric: identity(2),
            rate: 0.0,
            method: CertificateMethod::Vertex,
        };
        assert!(matches!(
            verify(&contracting(), &zero_rate),
            Err(CertificateError::Malformed(_))
        ));
    }

    #[test]
    fn sampled_witness_agrees_with_the_certificate() {
        let points = witness_points(2, 200, 7);
        let m = identity(2);
        // Certified: every sampled point is at least as good as the certified margin.
        assert!(sampled_witness(&contracting(), &m, 0.5, &points) <= -0.5 + 1e-12);
        // Rejected: the sampled witness finds expanding points too (near z₁ = 0, where σ' = 1/4).
        assert!(sampled_witness(&expanding(), &m, 0.1, &points) > 0.0);
    }

    /// A flow in n-D from seeded random parameters, built without the fitter or the default directions:
    /// random unit ridge directions; shears exactly orthogonal to them (`exact_complement`) or dense
    /// random vectors with a small part along the direction (a skew the bounds must charge); profiles
    /// with random coefficients.
    fn random_flow(n: usize, layers: usize, seed: u64, orthogonal: bool) -> ShearFlow {
        use crate::flow::{exact_complement, ShearLayer};
        use crate::spline::Knots;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let knots = Knots::symmetric(1.3, 8);
        let layers = (0..layers)
            .map(|_| {
                let raw: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let direction: Vec<f64> = raw.iter().map(|x| x / frob(&raw)).collect();
                let shears = if orthogonal {
                    exact_complement(&direction)
                } else {
                    (0..n - 1)
                        .map(|_| {
                            let along = rng.random_range(-0.05..0.05);
                            let r: Vec<f64> = (0..n).map(|_| rng.random_range(-0.6..0.6)).collect();
                            let ar: f64 = r.iter().zip(&direction).map(|(x, a)| x * a).sum();
                            (0..n).map(|c| r[c] + (along - ar) * direction[c]).collect()
                        })
                        .collect()
                };
                let profiles = (0..n - 1)
                    .map(|_| {
                        (0..knots.coefficients())
                            .map(|_| rng.random_range(-0.08..0.08))
                            .collect()
                    })
                    .collect();
                ShearLayer {
                    direction,
                    shears,
                    profiles,
                }
            })
            .collect();
        ShearFlow::new(n, knots, layers).unwrap()
    }

    /// A random symmetric positive definite metric `B Bᵀ + I/2`.
    fn random_metric(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let b = DMatrix::from_fn(n, n, |_, _| rng.random_range(-0.5..0.5));
        let m = &b * b.transpose() + DMatrix::identity(n, n) * 0.5;
        let mut out = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                // Exactly symmetric, as a stored metric must be.
                out[r * n + c] = 0.5 * (m[(r, c)] + m[(c, r)]);
            }
        }
        out
    }

    #[test]
    fn flow_bounds_in_4_to_8_d_are_recomputed_and_hold_everywhere_sampled() {
        for n in 4..=8 {
            for orthogonal in [true, false] {
                let flow = random_flow(n, 10, 40 + n as u64, orthogonal);
                let metric = random_metric(n, n as u64);
                let bounds = flow_bounds(&flow, &metric).unwrap();
                // The per-layer slope bound, recomputed here from the stored numbers alone:
                // |a| Σ_j |v_j| max_i |c_{i+1} − c_i| / step.
                let step = flow.knots().step;
                for (k, layer) in flow.layers().iter().enumerate() {
                    let slope: f64 = layer
                        .shears
                        .iter()
                        .zip(&layer.profiles)
                        .map(|(v, c)| {
                            let steepest = c
                                .windows(2)
                                .map(|w| (w[1] - w[0]).abs())
                                .fold(0.0, f64::max);
                            frob(v) * steepest / step
                        })
                        .sum::<f64>()
                        * frob(&layer.direction);
                    let stored = bounds.layer_slopes[k];
                    assert!(
                        stored >= slope && stored <= slope * (1.0 + 1e-9),
                        "{n}-D layer {k}: {stored} vs {slope}"
                    );
                    let skew = bounds.layer_skew[k];
                    if orthogonal {
                        assert!(skew < 1e-12, "{n}-D layer {k}: skew {skew}");
                    } else {
                        assert!(skew > 1e-6 && skew <= MAX_FLOW_SKEW, "{skew}");
                    }
                }
                // The statements hold at points near the goal, on the grid and far beyond it.
                let [lo, hi] = bounds.jacobian_singular_values;
                let [m_lo, m_hi] = bounds.metric_eigenvalues;
                let m = mat(n, &metric);
                for z in witness_points(n, 20, 3) {
                    let (mut y, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
                    flow.map_with_jacobian(&z, &mut y, &mut jac);
                    let j = mat(n, &jac);
                    let sv = j.clone().singular_values();
                    assert!(
                        sv.min() >= lo && sv.max() <= hi,
                        "{n}-D at {z:?}: {sv} vs [{lo}, {hi}]"
                    );
                    let mz = j.transpose() * &m * &j;
                    let eig = SymmetricEigen::new(sym(&mz)).eigenvalues;
                    assert!(eig.min() >= m_lo * (1.0 - 1e-12) && eig.max() <= m_hi * (1.0 + 1e-12));
                }
                assert!(
                    (bounds.metric_condition - m_hi / m_lo).abs()
                        <= 1e-12 * bounds.metric_condition
                );
            }
        }
    }

    #[test]
    fn the_paper_network_certifies_in_4_to_8_d_by_both_methods() {
        for n in 4..=8 {
            // K = 2I and three units whose slope terms add at most ¼|w||u| ≤ 0.3 each to sym(J).
            let h = 3;
            let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
            let mut unit = |scale: f64| -> Vec<f64> {
                let v: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                v.iter().map(|x| x * scale / frob(&v)).collect()
            };
            let (w, u): (Vec<f64>, Vec<f64>) = (
                (0..h).flat_map(|_| unit(1.0)).collect(),
                (0..h).flat_map(|_| unit(1.2)).collect(),
            );
            let k: Vec<f64> = identity(n).iter().map(|x| 2.0 * x).collect();
            let b = (0..h).map(|i| 0.3 * i as f64).collect();
            let net = ContractingNet::new(n, h, k, w, u, b).unwrap();
            let vertex = Certificate {
                metric: identity(n),
                rate: 0.5,
                method: CertificateMethod::Vertex,
            };
            let report = verify(&net, &vertex).unwrap();
            // A sampled witness never beats the exact vertex margin.
            let points = witness_points(n, 50, 1);
            assert!(sampled_witness(&net, &vertex.metric, 0.5, &points) <= report.margin + 1e-12);
            // P_i = ¼|w_i||u_i| I dominates ¼ sym(w_i u_iᵀ) and leaves sym(−K) + Σ P_i ⪯ −1.1 I.
            let p = (0..h)
                .map(|i| {
                    let s = MAX_SLOPE * frob(net.w_row(i)) * frob(net.u_col(i));
                    identity(n).iter().map(|x| x * s).collect()
                })
                .collect();
            let polynomial = Certificate {
                method: CertificateMethod::Polynomial { p },
                ..vertex.clone()
            };
            // Sound but conservative: λ_max(−2I + 0.9I + 0.5I) = −0.6, never better than the vertices.
            let margin = verify(&net, &polynomial).unwrap().margin;
            assert!((margin + 0.6).abs() < 1e-12 && margin >= report.margin - 1e-12);
            let greedy = Certificate {
                rate: 1.9,
                ..polynomial
            };
            assert!(matches!(
                verify(&net, &greedy),
                Err(CertificateError::NotContracting { .. })
            ));
        }
    }

    #[test]
    fn tampered_flows_and_bounds_in_4_to_8_d_are_refused() {
        for n in 4..=8 {
            let flow = random_flow(n, 8, 7 * n as u64, true);
            let k: Vec<f64> = (0..n * n)
                .map(|i| if i % (n + 1) == 0 { 1.0 } else { 0.0 })
                .collect();
            let net = ContractingNet::linear(n, k).unwrap();
            let cert = Certificate {
                metric: random_metric(n, 1)
                    .iter()
                    .map(|x| x * 0.0)
                    .collect::<Vec<_>>(),
                rate: 0.5,
                method: CertificateMethod::Vertex,
            };
            // A metric of zeros is not positive definite: refused before anything else.
            let refused = verify_model(
                &net,
                Coordinates::Shear {
                    flow: &flow,
                    stored: None,
                },
                &cert,
            );
            assert!(matches!(
                refused,
                Err(CertificateError::MetricNotPositiveDefinite { .. })
            ));
            let cert = Certificate {
                metric: identity(n),
                ..cert
            };
            let stored = flow_bounds(&flow, &cert.metric).unwrap();
            let ok = |flow: &ShearFlow, stored: &FlowBounds| {
                verify_model(
                    &net,
                    Coordinates::Shear {
                        flow,
                        stored: Some(stored),
                    },
                    &cert,
                )
            };
            let report = ok(&flow, &stored).unwrap();
            assert_eq!(report.flow.as_ref(), Some(&stored));
            assert!(report
                .statements()
                .iter()
                .any(|s| s.contains("ridge shears")));

            // Stored bounds better than the parameters give.
            let mut tight = stored.clone();
            tight.jacobian_singular_values[0] *= 1.01;
            assert!(matches!(
                ok(&flow, &tight),
                Err(CertificateError::WarpBoundsMismatch { .. })
            ));
            let mut tight = stored.clone();
            tight.layer_slopes[3] *= 0.9;
            assert!(matches!(
                ok(&flow, &tight),
                Err(CertificateError::WarpBoundsMismatch { .. })
            ));
            let mut tight = stored.clone();
            tight.metric_condition *= 0.99;
            assert!(matches!(
                ok(&flow, &tight),
                Err(CertificateError::WarpBoundsMismatch { .. })
            ));
            let mut short = stored.clone();
            short.layer_skew.pop();
            assert!(matches!(
                ok(&flow, &short),
                Err(CertificateError::Malformed(_))
            ));

            // Parameters changed after the bounds were stored: a steeper profile.
            let mut layers = flow.layers().to_vec();
            layers[2].profiles[n - 2].iter_mut().for_each(|c| *c *= 4.0);
            let steep = ShearFlow::new(n, flow.knots(), layers).unwrap();
            assert!(matches!(
                ok(&steep, &stored),
                Err(CertificateError::WarpBoundsMismatch { .. })
            ));

            // A shear turned towards its ridge direction: not certified invertible.
            let mut layers = flow.layers().to_vec();
            layers[1].shears[0] = layers[1].direction.iter().map(|x| 5.0 * x).collect();
            let skewed = ShearFlow::new(n, flow.knots(), layers).unwrap();
            assert!(matches!(
                ok(&skewed, &stored),
                Err(CertificateError::FlowNotInvertible { layer: 1, .. })
            ));

            // The latent field slower than the claimed rate.
            let slow =
                ContractingNet::linear(n, identity(n).iter().map(|x| x * 0.4).collect()).unwrap();
            assert!(matches!(
                verify_model(
                    &slow,
                    Coordinates::Shear {
                        flow: &flow,
                        stored: Some(&stored)
                    },
                    &cert
                ),
                Err(CertificateError::NotContracting { .. })
            ));
        }
    }
}
