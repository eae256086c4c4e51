//! Metric learning (`--metric learn`): with the network fixed the certificate is linear in M, so M is
//! chosen by an SDP between network steps.
//!
//! The M-step keeps the current iterate certified (with margin δ) and, among such metrics, maximises the
//! margin `t` with which the *unconstrained* optimum θ* would be certified: the next network steps can then
//! move towards θ* as far as possible. M is normalised by `tr M = n` and kept well conditioned with
//! `M ⪰ I / MAX_CONDITION`, because a degenerate metric makes the bound `|z(t)|_M ≤ e^{−λt}|z(0)|_M` say
//! little in Euclidean terms.

use crate::scp::{add_certificate_lmis, symmetric};
use crate::sdp::{Affine, Problem, SdpError, SymAffine, SymVar};
use model::certificate::MAX_SLOPE;
use model::net::ContractingNet;

/// Bound on the conditioning of a learned metric (smallest eigenvalue ≥ 1/MAX_CONDITION with tr M = n).
pub const MAX_CONDITION: f64 = 100.0;

/// `sym(E_ab X)` where `E_ab` is the symmetric basis matrix of the M-variable (a, b).
fn basis_times(n: usize, a: usize, b: usize, x: &[f64]) -> Vec<f64> {
    // E_ab = e_a e_bᵀ + e_b e_aᵀ (a ≠ b) or e_a e_aᵀ; (E_ab X)[r][c] = [r = a] X[b][c] + [r = b ≠ a] X[a][c].
    let mut out = vec![0.0; n * n];
    for c in 0..n {
        out[a * n + c] += x[b * n + c];
        if a != b {
            out[b * n + c] += x[a * n + c];
        }
    }
    out
}

/// Adds the certificate LMIs of `net` in the variable metric `m`, with `lhs` extra terms
/// (`−δI` as a constant, or `−t I` with a variable).
fn add_net(
    prob: &mut Problem,
    net: &ContractingNet,
    m: SymVar,
    rate: f64,
    mut lhs: SymAffine,
) -> Vec<SymVar> {
    let n = net.dim();
    let mut units = Vec::with_capacity(net.hidden());
    for i in 0..net.hidden() {
        let (w, u) = (net.w_row(i), net.u_col(i));
        let wu: Vec<f64> = (0..n * n)
            .map(|k| MAX_SLOPE * w[k / n] * u[k % n])
            .collect();
        let mut e = SymAffine::zeros(n);
        for c in 0..n {
            for r in 0..=c {
                e.add_var_matrix(m.var(r, c), &basis_times(n, r, c, &wu), 1.0);
            }
        }
        units.push(e);
    }
    for c in 0..n {
        for r in 0..=c {
            lhs.add_var_matrix(m.var(r, c), &basis_times(n, r, c, net.k()), 1.0);
        }
    }
    m.add_to(&mut lhs, -rate);
    add_certificate_lmis(prob, n, units, lhs)
}

/// The outcome of an M-step.
#[derive(Debug, Clone)]
pub struct MetricStep {
    pub metric: Vec<f64>,
    /// The P_i certifying `current` in the new metric (empty when there is no current iterate).
    pub p: Vec<Vec<f64>>,
}

/// Chooses M. `current` (if any) must stay certified with margin δ; `target` is what M should favour.
pub fn metric_step(
    current: Option<&ContractingNet>,
    target: &ContractingNet,
    rate: f64,
    margin: f64,
) -> Result<MetricStep, SdpError> {
    let n = target.dim();
    let mut prob = Problem::new("metric");
    let m = prob.add_sym_var(n);
    let t = prob.add_vars(1);
    prob.add_linear(t, -1.0);
    let mut trace = Affine::constant(-(n as f64));
    for d in 0..n {
        trace.add(m.var(d, d), 1.0);
    }
    prob.equal_zero(trace);
    let mut lower = SymAffine::zeros(n);
    m.add_to(&mut lower, 1.0);
    for d in 0..n {
        lower.entry(d, d).constant -= 1.0 / MAX_CONDITION;
    }
    prob.psd(lower);
    // t is bounded by the trace normalisation in theory; cap it so a degenerate target cannot make the
    // problem unbounded numerically.
    let mut cap = Affine::constant(1e3);
    cap.add(t, -1.0);
    prob.nonneg(vec![cap]);

    let ps = match current {
        Some(net) => {
            let mut lhs = SymAffine::zeros(n);
            for d in 0..n {
                lhs.entry(d, d).constant -= margin;
            }
            add_net(&mut prob, net, m, rate, lhs)
        }
        None => Vec::new(),
    };
    let mut lhs = SymAffine::zeros(n);
    for d in 0..n {
        lhs.entry(d, d).add(t, -1.0);
    }
    add_net(&mut prob, target, m, rate, lhs);
    let x = prob.solve()?;
    Ok(MetricStep {
        metric: symmetric(m.value(&x), n),
        p: ps.iter().map(|p| symmetric(p.value(&x), n)).collect(),
    })
}

#[cfg(test)]
/// Searches a metric certifying a fixed network at `rate` (margin δ); infeasible means no constant
/// metric with `M ⪰ I/MAX_CONDITION` certifies it by the polynomial certificate.
pub fn certify_fixed(net: &ContractingNet, rate: f64, margin: f64) -> Result<MetricStep, SdpError> {
    metric_step(Some(net), net, rate, margin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::certificate::{verify, Certificate, CertificateMethod};

    #[test]
    fn fixed_networks_get_a_certificate_or_an_infeasibility_report() {
        // Contracting only in a stretched metric: J = [[-1, 4], [0, -1]] is not contracting in M = I
        // (sym(J) has eigenvalue +1) but is in M = diag(1, 16)·c.
        let shear = ContractingNet::linear(2, vec![1.0, -4.0, 0.0, 1.0]).unwrap();
        let step = certify_fixed(&shear, 0.1, 1e-6).unwrap();
        let cert = Certificate {
            metric: step.metric.clone(),
            rate: 0.1,
            method: CertificateMethod::Polynomial { p: step.p },
        };
        assert!(verify(&shear, &cert).is_ok());
        let identity = Certificate {
            metric: vec![1.0, 0.0, 0.0, 1.0],
            rate: 0.1,
            method: CertificateMethod::Vertex,
        };
        assert!(verify(&shear, &identity).is_err());
        // An unstable linear field has no metric at all: the SDP is infeasible, and says so.
        let unstable = ContractingNet::linear(2, vec![-0.5, 0.0, 0.0, 1.0]).unwrap();
        assert!(matches!(
            certify_fixed(&unstable, 0.1, 1e-6),
            Err(SdpError::Infeasible { .. })
        ));
    }
}
