//! Certified steps: the convex subproblems of the sequential fit, solved by Clarabel's PSD cone.
//!
//! For the current parameters θ, metric M and rate λ, the subproblem in the step Δ and the matrices P_i is
//!
//! ```text
//! minimise   −2gᵀΔ + ΔᵀHΔ                                   (Gauss–Newton model of the objective)
//! subject to P_i ⪰ 0
//!            P_i ⪰ ¼ sym(M (w_i u_iᵀ + Δw_i u_iᵀ + w_i Δu_iᵀ)) + ¼ ‖M‖ n ρ² I
//!            sym(M (K + ΔK)) − Σ P_i − λM − δI ⪰ 0
//!            |Δ_j| ≤ ρ for the network parameters (W, U, b)
//! ```
//!
//! The bilinear term's remainder `¼ sym(M Δw_i Δu_iᵀ)` is bounded by `¼ ‖M‖ |Δw_i| |Δu_i| I ⪯ ¼ ‖M‖ n ρ² I`
//! inside the box trust region, so the true (nonlinear) certificate holds at θ + Δ for every feasible
//! point: **every iterate stays certified by construction** (the convex-bound option of docs/learning.md, "Fitting the network", with
//! the remainder bounded by the trust region instead of a Schur complement). The independent verifier
//! re-checks each iterate anyway. K enters linearly (in f and in the LMIs), so it has no trust region; with
//! the network fixed (no Δ for W, U, b) the subproblem is exact: the nearest certified K, always feasible
//! because a large enough K satisfies it.

use crate::lm::GaussNewton;
use crate::sdp::{Affine, Problem, SdpError, SymAffine, SymVar};
use model::certificate::{max_eigenvalue, MAX_SLOPE};
use model::net::ContractingNet;
use nalgebra::DMatrix;

/// Adds `P_i ⪰ 0`, `P_i ⪰ units[i]` and `lhs − Σ P_i ⪰ 0`; returns the P_i.
pub(crate) fn add_certificate_lmis(
    prob: &mut Problem,
    n: usize,
    units: Vec<SymAffine>,
    mut lhs: SymAffine,
) -> Vec<SymVar> {
    let mut ps = Vec::with_capacity(units.len());
    for mut unit in units {
        let p = prob.add_sym_var(n);
        let mut nonneg = SymAffine::zeros(n);
        p.add_to(&mut nonneg, 1.0);
        prob.psd(nonneg);
        // P_i − unit ⪰ 0: negate the unit expression and add P_i.
        negate(&mut unit);
        p.add_to(&mut unit, 1.0);
        prob.psd(unit);
        p.add_to(&mut lhs, -1.0);
        ps.push(p);
    }
    prob.psd(lhs);
    ps
}

fn negate(e: &mut SymAffine) {
    let n = e.dim();
    for c in 0..n {
        for r in 0..=c {
            let a = e.entry(r, c);
            a.constant = -a.constant;
            a.terms.iter_mut().for_each(|t| t.1 = -t.1);
        }
    }
}

/// A certified iterate: the parameters and the P_i that prove it.
#[derive(Debug, Clone)]
pub struct Step {
    pub net: ContractingNet,
    pub p: Vec<Vec<f64>>,
    /// Decrease of the Gauss–Newton model (≥ 0 up to solver accuracy).
    pub predicted_decrease: f64,
    /// Largest |Δ_j| over the network parameters.
    pub step_size: f64,
}

/// The parameters a step may change and where their variables start in the problem.
struct Free {
    first: usize,
    params: Vec<usize>,
}

impl Free {
    fn var(&self, param: usize) -> Option<usize> {
        self.params
            .iter()
            .position(|&f| f == param)
            .map(|i| self.first + i)
    }
}

/// Objective ½ΔᵀPΔ + qᵀΔ with P = 2H (+ a tiny ridge so that directions the data does not see stay put
/// instead of making the problem unbounded), q = −2g.
fn add_objective(prob: &mut Problem, free: &Free, gn: &GaussNewton, p_count: usize) {
    let ridge = 1e-9 * (1.0 + (0..p_count).map(|i| gn.h[(i, i)]).fold(0.0, f64::max));
    for (a, &pa) in free.params.iter().enumerate() {
        for (b, &pb) in free.params.iter().enumerate().skip(a) {
            let mut v = 2.0 * gn.h[(pa, pb)];
            if a == b {
                v += 2.0 * ridge;
            }
            if v != 0.0 {
                prob.add_hessian(free.first + a, free.first + b, v);
            }
        }
        prob.add_linear(free.first + a, -2.0 * gn.g[pa]);
    }
}

/// Each hidden unit's term `¼ sym(M (w + Δw)(u + Δu)ᵀ)`, linearised, plus the bound on the remainder in a
/// trust region of radius `rho`.
fn unit_terms(net: &ContractingNet, m: &DMatrix<f64>, free: &Free, rho: f64) -> Vec<SymAffine> {
    let (n, h) = (net.dim(), net.hidden());
    let layout = ContractingNet::layout(n, h);
    let m_norm = max_eigenvalue(m);
    let mut units = Vec::with_capacity(h);
    for i in 0..h {
        let (w, u) = (net.w_row(i), net.u_col(i));
        let mut e = SymAffine::zeros(n);
        // ¼ sym(M w uᵀ)
        let mw = m * DMatrix::from_column_slice(n, 1, w);
        let outer: Vec<f64> = (0..n * n)
            .map(|k| MAX_SLOPE * mw[k / n] * u[k % n])
            .collect();
        e.add_constant(&outer, 1.0);
        for d in 0..n {
            // ¼ sym(M e_d uᵀ) Δw_i[d] and ¼ sym(M w e_dᵀ) Δu_i[d]
            if let Some(var) = free.var(layout.w(i, d)) {
                let a: Vec<f64> = (0..n * n)
                    .map(|k| MAX_SLOPE * m[(k / n, d)] * u[k % n])
                    .collect();
                e.add_var_matrix(var, &a, 1.0);
            }
            if let Some(var) = free.var(layout.u(i, d)) {
                let a: Vec<f64> = (0..n * n)
                    .map(|k| {
                        if k % n == d {
                            MAX_SLOPE * mw[k / n]
                        } else {
                            0.0
                        }
                    })
                    .collect();
                e.add_var_matrix(var, &a, 1.0);
            }
        }
        let remainder = MAX_SLOPE * m_norm * n as f64 * rho * rho;
        for d in 0..n {
            e.entry(d, d).constant += remainder;
        }
        units.push(e);
    }
    units
}

/// `sym(M(K + ΔK)) − λM − δI`.
fn linear_term(
    net: &ContractingNet,
    m: &DMatrix<f64>,
    metric: &[f64],
    rate: f64,
    margin: f64,
    free: &Free,
) -> SymAffine {
    let n = net.dim();
    let layout = ContractingNet::layout(n, net.hidden());
    let mut lhs = SymAffine::zeros(n);
    let mk = m * DMatrix::from_row_slice(n, n, net.k());
    lhs.add_constant(mk.transpose().as_slice(), 1.0);
    lhs.add_constant(metric, -rate);
    for d in 0..n {
        lhs.entry(d, d).constant -= margin;
    }
    for r in 0..n {
        for c in 0..n {
            if let Some(var) = free.var(layout.k(r, c)) {
                let a: Vec<f64> = (0..n * n)
                    .map(|k| if k % n == c { m[(k / n, r)] } else { 0.0 })
                    .collect();
                lhs.add_var_matrix(var, &a, 1.0);
            }
        }
    }
    lhs
}

/// `|Δθ_j| ≤ ρ` for the parameters of W, U, b.
fn add_trust_region(prob: &mut Problem, free: &Free, network_start: usize, rho: f64) {
    let mut bounds = Vec::new();
    for (a, &pa) in free.params.iter().enumerate() {
        if pa >= network_start {
            let mut up = Affine::constant(rho);
            up.add(free.first + a, -1.0);
            let mut down = Affine::constant(rho);
            down.add(free.first + a, 1.0);
            bounds.push(up);
            bounds.push(down);
        }
    }
    prob.nonneg(bounds);
}

/// Solves the certified subproblem. `trust = None` keeps W, U, b fixed (the feasibility problem).
pub fn certified_step(
    net: &ContractingNet,
    gn: &GaussNewton,
    metric: &[f64],
    rate: f64,
    margin: f64,
    trust: Option<f64>,
    name: &str,
) -> Result<Step, SdpError> {
    let (n, h) = (net.dim(), net.hidden());
    let layout = ContractingNet::layout(n, h);
    let p_count = net.param_count();
    let mut prob = Problem::new(name);
    let params: Vec<usize> = match trust {
        Some(_) => (0..p_count).collect(),
        None => (0..layout.network_start()).collect(),
    };
    let free = Free {
        first: prob.add_vars(params.len()),
        params,
    };
    add_objective(&mut prob, &free, gn, p_count);
    let m = DMatrix::from_row_slice(n, n, metric);
    let rho = trust.unwrap_or(0.0);
    let units = unit_terms(net, &m, &free, rho);
    let lhs = linear_term(net, &m, metric, rate, margin, &free);
    let ps = add_certificate_lmis(&mut prob, n, units, lhs);
    if trust.is_some() {
        add_trust_region(&mut prob, &free, layout.network_start(), rho);
    }

    let x = prob.solve()?;
    let mut theta = net.params();
    let mut delta = vec![0.0; p_count];
    for (a, &pa) in free.params.iter().enumerate() {
        delta[pa] = x[free.first + a];
        theta[pa] += x[free.first + a];
    }
    let dv = nalgebra::DVector::from_vec(delta.clone());
    let predicted_decrease = 2.0 * gn.g.dot(&dv) - (dv.transpose() * &gn.h * &dv)[(0, 0)];
    let step_size = (delta[layout.network_start()..].iter()).fold(0.0f64, |a, d| a.max(d.abs()));
    let net = ContractingNet::from_params(n, h, &theta).map_err(|e| SdpError::Unusable {
        problem: name.into(),
        detail: e.to_string(),
    })?;
    let p = ps.iter().map(|p| symmetric(p.value(&x), n)).collect();
    Ok(Step {
        net,
        p,
        predicted_decrease,
        step_size,
    })
}

/// Makes a solver-returned matrix exactly symmetric (the verifier insists on exact symmetry).
pub(crate) fn symmetric(mut a: Vec<f64>, n: usize) -> Vec<f64> {
    for r in 0..n {
        for c in 0..r {
            let v = 0.5 * (a[r * n + c] + a[c * n + r]);
            a[r * n + c] = v;
            a[c * n + r] = v;
        }
    }
    a
}
