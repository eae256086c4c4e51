//! The certificate as a markdown document: what `Model::verify` found, and the network it is about.

use model::certificate::{CertificateError, CertificateReport};
use model::net::ContractingNet;
use re_sdk::{RecordingStream, RecordingStreamResult};
use re_sdk_types::archetypes::TextDocument;
use std::fmt::Write as _;
use viewer_blueprints::entities;

fn matrix(m: &[f64], n: usize) -> String {
    (0..n)
        .map(|r| {
            format!(
                "[{}]",
                (0..n)
                    .map(|c| format!("{:.4}", m[r * n + c]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The certificate as `Model::verify` found it (`None`: fitted without constraints).
pub fn log_certificate(
    rec: &RecordingStream,
    net: &ContractingNet,
    verdict: Option<Result<CertificateReport, CertificateError>>,
) -> RecordingStreamResult<()> {
    let n = net.dim();
    let mut md = String::from("# Contraction certificate\n\n");
    match verdict {
        None => md.push_str(
            "**None.** This model was fitted without constraints: no convergence guarantee.\n",
        ),
        Some(Ok(report)) => {
            let _ = writeln!(
                md,
                "**Verified** from the parameters alone ({} method).\n",
                report.method
            );
            let _ = writeln!(
                md,
                "- rate λ = {:.4} 1/s: `|z(t)|_M <= exp(-λ t) |z(0)|_M` from every start",
                report.rate
            );
            let _ = writeln!(
                md,
                "- margin (largest eigenvalue that must be negative) = {:.3e}",
                report.margin
            );
            let _ = writeln!(md, "- metric M = {}", matrix(&report.metric, n));
        }
        Some(Err(e)) => {
            let _ = writeln!(md, "**Does not verify:** {e}");
        }
    }
    let _ = writeln!(
        md,
        "\nNetwork: {n} inputs, {} hidden units; K = {}",
        net.hidden(),
        matrix(net.k(), n)
    );
    rec.log_static(entities::CERTIFICATE, &TextDocument::from_markdown(md))
}
