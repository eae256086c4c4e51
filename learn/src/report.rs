//! What `cdsp-learn` prints: after a fit, `certify`, `info` and `eval`, each as text (`Display`) and as the
//! JSON object of `--json` (`docs/pipeline.md`). Building these here keeps the binary to parsing arguments.

use crate::metrics::Evaluation;
use model::certificate::{self, CertificateError, FlowBounds, WarpBounds};
use model::lineage::Lineage;
use model::settings::Selection;
use model::{Audit, Model};
use serde_json::{json, Value};
use std::fmt;
use std::path::Path;

/// A model just written to `output` (its content hashing to `sha256`).
pub struct FitReport<'a> {
    /// The model file written.
    pub output: &'a Path,
    /// The SHA-256 of its content, hex.
    pub sha256: &'a str,
    /// The model it holds.
    pub model: &'a Model,
}

impl FitReport<'_> {
    /// The `--json` object of the fit.
    pub fn json(&self) -> Value {
        let m = self.model;
        let certificate = m.verify().ok();
        json!({
            "output": self.output.display().to_string(),
            "sha256": self.sha256,
            "inputs": m.provenance.inputs,
            "demos_used": m.provenance.demos_used,
            "samples": m.fit.total_samples,
            "train_samples": m.fit.train_samples,
            "vrmse": m.fit.vrmse,
            "stop": m.fit.stop,
            "family": m.family_name(),
            "selection": m.fit.selection,
            "certified": certificate.is_some(),
            "certificate": certificate.map(|r| json!({ "method": r.method, "rate": r.rate, "margin": r.margin, "proves": r.statements() })),
        })
    }
}

impl fmt::Display for FitReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.model;
        writeln!(
            f,
            "wrote {}: {} demonstrations, {} samples ({} trained on), vRMSE {:.5}",
            self.output.display(),
            m.provenance.demos_used.len(),
            m.fit.total_samples,
            m.fit.train_samples,
            m.fit.vrmse
        )?;
        writeln!(f, "model: {}; stopped: {}", m.family_name(), m.fit.stop)?;
        if let Some(sel) = &m.fit.selection {
            selection(f, sel)?;
        }
        match m.verify() {
            Ok(r) => write!(
                f,
                "contracting: {} certificate verified, rate {:.6} 1/s, margin {:.3e}",
                r.method, r.rate, r.margin
            ),
            Err(e) => write!(f, "not certified: {e}"),
        }
    }
}

fn selection(f: &mut fmt::Formatter<'_>, sel: &Selection) -> fmt::Result {
    let scores: Vec<String> = sel
        .candidates
        .iter()
        .map(|c| match c.held_out_dtwd {
            Some(d) => format!("{} {d:.4}", c.name),
            None => format!("{} (no score)", c.name),
        })
        .collect();
    if sel.chosen == model::settings::FlowCandidate::JointSpace {
        writeln!(
            f,
            "chosen: {} (from {}-D on one flow is fitted, without a held-out choice)",
            sel.chosen,
            crate::selection::MIN_DIM_WITHOUT_CHOICE
        )
    } else if sel.held_out.is_empty() {
        writeln!(
            f,
            "chosen: {} (fewer than {} demonstrations: none held out)",
            sel.chosen,
            crate::selection::MIN_DEMOS_TO_CHOOSE
        )
    } else {
        writeln!(
            f,
            "chosen: {} by held-out DTWD on demonstrations {:?}: {}",
            sel.chosen,
            sel.held_out,
            scores.join(", ")
        )
    }
}

fn flow_bounds(f: &mut fmt::Formatter<'_>, b: &FlowBounds) -> fmt::Result {
    writeln!(
        f,
        "flow: {} ridge shears, slope bounds up to {:.4} (skew up to {:.2e}, each must be <= {})",
        b.layer_slopes.len(),
        b.layer_slopes.iter().copied().fold(0.0, f64::max),
        b.layer_skew.iter().copied().fold(0.0, f64::max),
        certificate::MAX_FLOW_SKEW
    )?;
    writeln!(
        f,
        "      singular values of the flow's Jacobian in [{:.4e}, {:.4e}] everywhere; metric M_z eigenvalues in [{:.4e}, {:.4e}], condition <= {:.4e}",
        b.jacobian_singular_values[0], b.jacobian_singular_values[1],
        b.metric_eigenvalues[0], b.metric_eigenvalues[1], b.metric_condition
    )
}

fn warp_bounds(f: &mut fmt::Formatter<'_>, b: &WarpBounds) -> fmt::Result {
    writeln!(
        f,
        "warp: {} layers, Lipschitz bounds {:?} (each must be <= {})",
        b.layer_lipschitz.len(),
        b.layer_lipschitz,
        certificate::MAX_LAYER_LIPSCHITZ
    )?;
    writeln!(
        f,
        "      singular values of the warp's Jacobian in [{:.4e}, {:.4e}] everywhere; metric M_z eigenvalues in [{:.4e}, {:.4e}], condition <= {:.4e}",
        b.jacobian_singular_values[0], b.jacobian_singular_values[1],
        b.metric_eigenvalues[0], b.metric_eigenvalues[1], b.metric_condition
    )
}

/// `cdsp-learn certify`: the certificate recomputed and audited ([`Model::audit`]).
pub struct CertifyReport<'a> {
    /// The model file checked.
    pub path: &'a Path,
    /// The model it holds.
    pub model: &'a Model,
    /// What recomputing its certificate found.
    pub audit: Audit,
}

impl CertifyReport<'_> {
    /// The `--json` object of a model whose certificate does not verify.
    pub fn failed_json(path: &Path, error: &CertificateError) -> Value {
        json!({ "model": path.display().to_string(), "certified": false, "error": error.to_string() })
    }

    /// The `--json` object of a model whose certificate verifies.
    pub fn json(&self) -> Value {
        let (audit, report) = (&self.audit, &self.audit.report);
        json!({
            "model": self.path.display().to_string(),
            "certified": true,
            "family": self.model.family_name(),
            "method": report.method,
            "rate": report.rate,
            "margin": report.margin,
            "metric": report.metric,
            "vertex_margin": audit.vertex_margin,
            "witness_margin": audit.witness_margin,
            "witness_points": audit.witness_points,
            "warp": report.warp,
            "flow": report.flow,
            "proves": report.statements(),
        })
    }
}

impl fmt::Display for CertifyReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (audit, report) = (&self.audit, &self.audit.report);
        writeln!(
            f,
            "contracting: {} certificate verified from the parameters ({})",
            report.method,
            self.model.family_name()
        )?;
        writeln!(f, "rate:   {} 1/s", report.rate)?;
        writeln!(f, "margin: {:.6e} (must be negative)", report.margin)?;
        writeln!(f, "metric: {:?}", report.metric)?;
        if let Some(exact) = audit.vertex_margin {
            writeln!(
                f,
                "vertex check over the 2^{} slope vertices (exact): margin {exact:.6e}",
                self.model.net.hidden()
            )?;
        }
        if let Some(b) = &report.warp {
            warp_bounds(f, b)?;
        }
        if let Some(b) = &report.flow {
            flow_bounds(f, b)?;
        }
        writeln!(
            f,
            "sampled witness over {} points, |z| from 1e-3 to 1e3: {:.6e}",
            audit.witness_points, audit.witness_margin
        )?;
        write!(f, "proven:")?;
        for line in report.statements() {
            write!(f, "\n  - {line}")?;
        }
        Ok(())
    }
}

/// `cdsp-learn info`: everything a model file says about itself, with its lineage.
pub struct ModelInfo<'a> {
    /// The model file.
    pub path: &'a Path,
    /// The SHA-256 of its content, hex (the lineage names the file by it).
    pub sha256: &'a str,
    /// The model it holds.
    pub model: &'a Model,
}

impl ModelInfo<'_> {
    fn lineage(&self) -> Lineage {
        let p = &self.model.provenance;
        Lineage::of_model(p, &self.path.display().to_string(), self.sha256)
    }

    /// The `--json` object of `info`.
    pub fn json(&self) -> Value {
        let m = self.model;
        let certificate = m.verify();
        json!({
            "model": self.path.display().to_string(),
            "sha256": self.sha256,
            "format_version": m.format_version,
            "dim": m.dim,
            "family": m.family_name(),
            "hidden": m.net.hidden(),
            "warp": m.warp_bounds,
            "flow": m.flow_bounds,
            "selection": m.fit.selection,
            "goal": m.goal,
            "scale": m.scale,
            "certified": certificate.is_ok(),
            "certificate": match &certificate {
                Ok(r) => json!({ "method": r.method, "rate": r.rate, "margin": r.margin, "proves": r.statements() }),
                Err(e) => json!({ "error": e.to_string() }),
            },
            "fit": m.fit,
            "settings": m.settings,
            "data": m.data,
            "provenance": m.provenance,
            "lineage": self.lineage(),
        })
    }

    fn architecture(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.model;
        match (&m.flow, &m.warp) {
            (Some(_), _) => writeln!(
                f,
                "architecture: f(z) = J_phi(z)^-1 (-K (phi(z) - phi(0))), phi = ridge shears z + V t(a^T z), K = {:?}",
                m.net.k()
            ),
            (None, Some(w)) => writeln!(
                f,
                "architecture: f(z) = J_phi(z)^-1 g(phi(z) - phi(0)), g(y) = -Ky + W^T(sigma(U^T y + b) - sigma(b)), h = {}, phi = {} residual layers z + V^T tanh(A z + c) of {:?} units",
                m.net.hidden(),
                w.layers().len(),
                w.layers().iter().map(|l| l.hidden).collect::<Vec<_>>()
            ),
            (None, None) => writeln!(
                f,
                "architecture: f(z) = -Kz + W^T(sigma(U^T z + b) - sigma(b)), h = {}",
                m.net.hidden()
            ),
        }
    }
}

impl fmt::Display for ModelInfo<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.model;
        writeln!(
            f,
            "model {} (format {})",
            self.path.display(),
            m.format_version
        )?;
        writeln!(f, "family: {}, n = {}", m.family_name(), m.dim)?;
        self.architecture(f)?;
        if let Some(b) = &m.warp_bounds {
            warp_bounds(f, b)?;
        }
        if let Some(b) = &m.flow_bounds {
            flow_bounds(f, b)?;
        }
        if let Some(sel) = &m.fit.selection {
            selection(f, sel)?;
        }
        writeln!(f, "goal: {:?}, scale s = {}", m.goal, m.scale)?;
        match m.verify() {
            Ok(r) => {
                write!(
                    f,
                    "contracting: yes ({} certificate, rate {} 1/s, margin {:.3e}); proven:",
                    r.method, r.rate, r.margin
                )?;
                for line in r.statements() {
                    write!(f, "\n  - {line}")?;
                }
                writeln!(f)?;
            }
            Err(e) => writeln!(f, "contracting: not certified ({e})")?,
        }
        writeln!(
            f,
            "fit: stop = {}, objective {:.6} (unconstrained {:.6}), {} certified steps",
            m.fit.stop, m.fit.objective, m.fit.unconstrained_objective, m.fit.certified_steps
        )?;
        writeln!(
            f,
            "     vRMSE {:.6} over {} samples ({} trained on), end-point spread {:.4}",
            m.fit.vrmse, m.fit.total_samples, m.fit.train_samples, m.fit.goal_spread
        )?;
        let settings = serde_json::to_string(&m.settings).map_err(|_| fmt::Error)?;
        writeln!(f, "settings: {settings}")?;
        writeln!(
            f,
            "provenance: cdsp {}; demonstrations {:?}",
            m.provenance.tool_version, m.provenance.demos_used
        )?;
        write!(f, "lineage:\n{}", self.lineage())
    }
}

/// `cdsp-learn eval`: the scores of a model on demonstrations.
pub struct EvalReport<'a> {
    /// The model scored.
    pub model: &'a Model,
    /// Its scores.
    pub evaluation: &'a Evaluation,
}

impl fmt::Display for EvalReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let e = self.evaluation;
        match self.model.verify() {
            Ok(r) => writeln!(
                f,
                "model: contracting ({} certificate, rate {} 1/s)",
                r.method, r.rate
            )?,
            Err(_) => writeln!(f, "model: not certified")?,
        }
        writeln!(
            f,
            "vRMSE {:.6}  DTWD {:.6}{}",
            e.vrmse,
            e.dtwd,
            e.sea.map_or(String::new(), |s| format!("  SEA {s:.6}"))
        )?;
        write!(f, "converged from {}/{} grid starts ({:.1} %), tolerance {:.4}, time limit {:.1} s; worst final distance from demo starts {:.6}", e.converged_starts, e.grid_starts, 100.0 * e.convergence, e.tolerance, e.time_limit_s, e.max_final_distance)?;
        for d in &e.per_demo {
            write!(
                f,
                "\n  demo {}: vRMSE {:.6} DTWD {:.6}{} final distance {:.6}{}",
                d.demo,
                d.vrmse,
                d.dtwd,
                d.sea.map_or(String::new(), |s| format!(" SEA {s:.6}")),
                d.final_distance,
                d.time_to_goal_ratio
                    .map_or(String::new(), |r| format!(" time to goal x{r:.2}"))
            )?;
        }
        Ok(())
    }
}
