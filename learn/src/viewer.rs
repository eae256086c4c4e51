//! Learn in Rerun: objective, data error and certificate margin per progress record as time
//! series on the `iteration` timeline, the learned vector field as arrows on a grid around the
//! demonstrations, the demonstrations themselves, the goal, and the certificate as a text document.
//! Entity paths come from `viewer_blueprints::entities`.

use formats::Demonstration;
use model::certificate::{CertificateError, CertificateReport};
use model::net::ContractingNet;
use model::settings::ProgressRecord;
use model::Model;
use re_sdk_types::archetypes::{Arrows3D, Points3D, Scalars, SeriesLines, TextDocument};
use re_sdk_types::components::{Radius};
use re_sdk::{RecordingStream, RecordingStreamResult, log::TimeColumn};
use std::fmt::Write as _;
use viewer_blueprints::entities::{self, timelines};
use viewer_blueprints::logging::{f32x3, log_world_frame};

/// Grid points per axis of the vector-field view of a 2-D model (a plane of arrows).
pub const FIELD_GRID_2D: usize = 25;
/// Grid points per axis of the vector-field view of a 3-D model (a cube of arrows).
pub const FIELD_GRID_3D: usize = 9;

/// A velocity field in world coordinates: `velocity(x, out)` writes `x_dot` at `x` (`dim` entries).
pub type Velocity<'a> = &'a dyn Fn(&[f64], &mut [f64]);

/// Everything about one fit: training curves, demonstrations, the field and its certificate.
pub fn log_model(
    rec: &RecordingStream,
    model: &Model,
    demos: &[Demonstration],
    progress: &[ProgressRecord],
) -> RecordingStreamResult<()> {
    log_world_frame(rec)?;
    log_progress(rec, progress)?;
    let origin = demos
        .iter()
        .filter_map(|d| d.stamps_ns.first())
        .copied()
        .min()
        .unwrap_or(0);
    viewer_blueprints::logging::log_demonstrations(rec, demos, origin)?;
    log_field(
        rec,
        model.dim(),
        model.goal(),
        &|x, out| model.velocity(x, model.goal(), out),
        demos,
    )?;
    log_certificate(
        rec,
        &model.net,
        model.certificate.as_ref().map(|_| model.verify()),
    )
}

/// One row per progress record; the `iteration` timeline counts records (phases restart their own
/// iteration numbers, the record says which phase it belongs to). Margins exist only for
/// certified iterates, so that series has gaps.
pub fn log_progress(
    rec: &RecordingStream,
    progress: &[ProgressRecord],
) -> RecordingStreamResult<()> {
    if progress.is_empty() {
        return Ok(());
    }
    let all = TimeColumn::new_sequence(timelines::ITERATION, 0..progress.len() as i64);
    rec.send_columns(
        entities::OBJECTIVE,
        [all.clone()],
        Scalars::new(progress.iter().map(|p| p.objective)).columns_of_unit_batches()?,
    )?;
    rec.send_columns(
        entities::DATA_ERROR,
        [all],
        Scalars::new(progress.iter().map(|p| p.data_error)).columns_of_unit_batches()?,
    )?;
    let margins: Vec<(i64, f64)> = progress
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.constraint_margin.map(|m| (i as i64, m)))
        .collect();
    if !margins.is_empty() {
        rec.send_columns(
            entities::MARGIN,
            [TimeColumn::new_sequence(
                timelines::ITERATION,
                margins.iter().map(|m| m.0),
            )],
            Scalars::new(margins.iter().map(|m| m.1)).columns_of_unit_batches()?,
        )?;
    }
    for (path, name) in [
        (entities::OBJECTIVE, "objective"),
        (entities::DATA_ERROR, "velocity RMSE (scaled, 1/s)"),
        (entities::MARGIN, "certificate margin (< 0: certified)"),
    ] {
        rec.log_static(path, &SeriesLines::new().with_names([name]))?;
    }
    Ok(())
}

/// Arrows of the field on a grid over the demonstrations' bounding box (grown by 20 %) and the
/// goal. Arrows are scaled so that the longest spans 0.9 grid cells; the factor is in the label.
pub fn log_field(
    rec: &RecordingStream,
    n: usize,
    goal: &[f64],
    velocity: Velocity<'_>,
    demos: &[Demonstration],
) -> RecordingStreamResult<()> {
    let mut lo = [0.0f64; 3];
    let mut hi = [0.0f64; 3];
    for i in 0..n {
        let coords = demos
            .iter()
            .flat_map(|d| d.positions.iter().map(move |p| p[i]))
            .chain([goal[i]]);
        let (a, b) = coords.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let pad = 0.2 * (b - a).max(1e-9);
        lo[i] = a - pad;
        hi[i] = b + pad;
    }
    let per_axis = if n == 2 { FIELD_GRID_2D } else { FIELD_GRID_3D };
    let axis = |i: usize, k: usize| {
        if i < n {
            lo[i] + (hi[i] - lo[i]) * k as f64 / (per_axis - 1) as f64
        } else {
            0.0
        }
    };
    let counts = [
        per_axis,
        if n >= 2 { per_axis } else { 1 },
        if n == 3 { per_axis } else { 1 },
    ];
    let mut origins = Vec::new();
    let mut vectors = Vec::new();
    for a in 0..counts[0] {
        for b in 0..counts[1] {
            for c in 0..counts[2] {
                let x = [axis(0, a), axis(1, b), axis(2, c)];
                let mut v = [0.0; 3];
                velocity(&x[..n], &mut v[..n]);
                vectors.push(v);
                origins.push(x);
            }
        }
    }
    let cell = (0..n)
        .map(|i| (hi[i] - lo[i]) / (per_axis - 1) as f64)
        .fold(f64::INFINITY, f64::min);
    let longest = vectors
        .iter()
        .map(|v| v.iter().map(|c| c * c).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let k = if longest > 0.0 {
        0.9 * cell / longest
    } else {
        1.0
    };
    rec.log_static(
        entities::VECTOR_FIELD,
        &Arrows3D::from_vectors(vectors.iter().map(|v| f32x3(&v.map(|c| c * k))))
            .with_origins(origins.iter().map(f32x3))
            .with_colors([re_sdk_types::components::Color::from_rgb(120, 160, 220)]),
    )?;
    let mut g = [0.0; 3];
    g[..n].copy_from_slice(&goal[..n]);
    rec.log_static(
        entities::GOAL,
        &Points3D::new([f32x3(&g)])
            .with_labels([format!("goal (field arrows x{k:.3} s)")])
            .with_colors([re_sdk_types::components::Color::from_rgb(255, 215, 0)])
            .with_radii([Radius::new_ui_points(9.0)]),
    )
}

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
