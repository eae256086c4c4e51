//! Replay in Rerun: the goal, obstacles with their range of influence, rollouts as line strips that
//! grow with the `step` timeline and a moving point per rollout, perturbations as arrows and log
//! lines, and a per-rollout summary table. Entity paths come from `viewer_blueprints::entities`.
//!
//! Everything large goes out column by column (`send_columns`): 10 000 rollouts of 1 000 steps are
//! a few hundred chunks, not ten million log calls.

use super::generate::{Event, Replay, Rollout};
use super::obstacles::{Obstacle, Shape};
use model::field::MAX_DIM;
use re_sdk::{log::TimeColumn, RecordingStream, RecordingStreamResult};
use re_sdk_types::archetypes::{
    Arrows3D, Boxes3D, Ellipsoids3D, LineStrips3D, Points3D, Scalars, SeriesLines, TextDocument,
    TextLog,
};
use re_sdk_types::components::{FillMode, Radius};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use viewer_blueprints::entities::{self, timelines};
use viewer_blueprints::logging::{color, f32x3, log_world_frame, seconds_since};

/// Steps per trail piece: the trail lags the moving point by less than this, and a rollout costs
/// `1 + 1/TRAIL_STRIDE` times its points.
pub const TRAIL_STRIDE: usize = 10;

/// The summary table lists at most this many rollouts (all of them are in rollouts.mcap).
pub const SUMMARY_ROWS: usize = 200;

/// Logs a whole replay: scene, demonstrations, rollouts, perturbations and the summary.
pub fn log_replay(rec: &RecordingStream, replay: &Replay) -> RecordingStreamResult<()> {
    if !replay.space.is_cartesian() {
        // Configurations have no place in the 3-D world: demonstrations and rollouts are plotted per joint
        // (the `joint_replay` layout), and the arm with the tip's path by the robot sink's viewer.
        log_world_frame(rec)?;
        log_coordinates(rec, replay)?;
        return log_summary(rec, replay);
    }
    let obstacles = replay.scene.as_ref().map_or(&[][..], |s| &s.obstacles[..]);
    log_scene(rec, &replay.goals(), obstacles)?;
    let origin = replay
        .demos
        .iter()
        .filter_map(|d| d.stamps_ns.first())
        .copied()
        .min()
        .unwrap_or(0);
    viewer_blueprints::logging::log_demonstrations(rec, &replay.demos, origin)?;
    log_rollouts(rec, &replay.rollouts)?;
    log_summary(rec, replay)
}

/// The world frame, the goals and the obstacles (static: they do not move during a replay).
pub fn log_scene(
    rec: &RecordingStream,
    goals: &[[f64; MAX_DIM]],
    obstacles: &[Obstacle],
) -> RecordingStreamResult<()> {
    log_world_frame(rec)?;
    rec.log_static(
        entities::GOAL,
        &Points3D::new(goals.iter().map(f32x3))
            .with_labels(goals.iter().map(|_| "goal"))
            .with_colors([re_sdk_types::components::Color::from_rgb(255, 215, 0)])
            .with_radii([Radius::new_ui_points(9.0)]),
    )?;
    for (i, o) in obstacles.iter().enumerate() {
        log_obstacle(rec, i, o)?;
    }
    Ok(())
}

fn log_obstacle(rec: &RecordingStream, i: usize, o: &Obstacle) -> RecordingStreamResult<()> {
    let body_color = re_sdk_types::components::Color::from_unmultiplied_rgba(200, 60, 60, 160);
    let reach_color = re_sdk_types::components::Color::from_unmultiplied_rgba(200, 60, 60, 90);
    let label = [o.name.as_str()];
    match &o.shape {
        Shape::Point { center } => {
            rec.log_static(
                entities::obstacle(i),
                &Points3D::new([f32x3(center)])
                    .with_labels(label)
                    .with_colors([body_color])
                    .with_radii([Radius::new_ui_points(6.0)]),
            )?;
            log_influence_sphere(rec, i, center, o.influence, reach_color)
        }
        Shape::Sphere { center, radius } => {
            rec.log_static(
                entities::obstacle(i),
                &Ellipsoids3D::from_centers_and_radii([f32x3(center)], [*radius as f32])
                    .with_labels(label)
                    .with_colors([body_color])
                    .with_fill_mode(FillMode::Solid),
            )?;
            log_influence_sphere(rec, i, center, radius + o.influence, reach_color)
        }
        Shape::Box {
            center,
            half_size,
            rpy,
        } => {
            let q = nalgebra::UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
            let quat = re_sdk_types::datatypes::Quaternion::from_xyzw([
                q.i as f32, q.j as f32, q.k as f32, q.w as f32,
            ]);
            rec.log_static(
                entities::obstacle(i),
                &Boxes3D::from_centers_and_half_sizes([f32x3(center)], [f32x3(half_size)])
                    .with_quaternions([quat])
                    .with_labels(label)
                    .with_colors([body_color])
                    .with_fill_mode(FillMode::Solid),
            )?;
            // The potential acts where the distance to the surface is below the influence: a rounded
            // box; its bounding box (half sizes grown by the influence) is drawn as a wireframe.
            let reach = half_size.map(|h| h + o.influence);
            rec.log_static(
                entities::obstacle_influence(i),
                &Boxes3D::from_centers_and_half_sizes([f32x3(center)], [f32x3(&reach)])
                    .with_quaternions([quat])
                    .with_colors([reach_color])
                    .with_fill_mode(FillMode::MajorWireframe),
            )
        }
    }
}

fn log_influence_sphere(
    rec: &RecordingStream,
    i: usize,
    center: &[f64; 3],
    radius: f64,
    c: re_sdk_types::components::Color,
) -> RecordingStreamResult<()> {
    rec.log_static(
        entities::obstacle_influence(i),
        &Ellipsoids3D::from_centers_and_radii([f32x3(center)], [radius as f32])
            .with_colors([c])
            .with_fill_mode(FillMode::MajorWireframe),
    )
}

/// The rollouts on the `step` timeline: a trail that grows with the cursor (pieces of
/// [`TRAIL_STRIDE`] steps, see [`entities::rollout_trail`]), the current point of every rollout
/// (a finished rollout stays at its last point), and perturbations.
pub fn log_rollouts(rec: &RecordingStream, paths: &[Rollout]) -> RecordingStreamResult<()> {
    let longest = paths.iter().map(|p| p.positions.len()).max().unwrap_or(0);
    if longest == 0 {
        return Ok(());
    }
    let colors: Vec<re_sdk_types::components::Color> = (0..paths.len()).map(color).collect();

    // Heads: one row per step holding one point per rollout.
    let mut heads = Vec::with_capacity(longest * paths.len());
    for s in 0..longest {
        for p in paths {
            if let Some(x) = p.positions.get(s).or(p.positions.last()) {
                heads.push(f32x3(x));
            }
        }
    }
    let rows = vec![paths.iter().filter(|p| !p.positions.is_empty()).count(); longest];
    rec.send_columns(
        entities::ROLLOUT_HEADS,
        [TimeColumn::new_sequence(timelines::STEP, 0..longest as i64)],
        Points3D::update_fields()
            .with_positions(heads)
            .columns(rows)?,
    )?;
    rec.log_static(
        entities::ROLLOUT_HEADS,
        &Points3D::update_fields()
            .with_colors(colors.iter().copied())
            .with_radii([Radius::new_ui_points(4.0)]),
    )?;

    // Trail pieces: piece j spans steps [j*S, (j+1)*S] of every rollout and appears at its last step.
    // Consecutive pieces share their joint point so the strip has no holes. Every piece holds one
    // strip per rollout, empty where the rollout has already ended, so strip k is always rollout k.
    for j in 0..(longest - 1).div_ceil(TRAIL_STRIDE).max(1) {
        let first = j * TRAIL_STRIDE;
        let last = (first + TRAIL_STRIDE).min(longest - 1);
        let strips: Vec<Vec<[f32; 3]>> = paths
            .iter()
            .map(|p| {
                let end = (last + 1).min(p.positions.len());
                let covers = end > first + 1 || (first == 0 && end == 1);
                if covers {
                    p.positions[first..end].iter().map(f32x3).collect()
                } else {
                    Vec::new()
                }
            })
            .collect();
        rec.send_columns(
            entities::rollout_trail(j),
            [TimeColumn::new_sequence(timelines::STEP, [last as i64])],
            LineStrips3D::new(strips)
                .with_colors(colors.iter().copied())
                .columns([paths.len()])?,
        )?;
    }
    log_perturbations(rec, paths)
}

/// Every joint of every demonstration and rollout as a series over `sample_time`, each from its own start
/// (demonstrations faint, rollouts in their colours): `entities::coordinate_of_demo` / `coordinate_of_rollout`.
pub fn log_coordinates(rec: &RecordingStream, replay: &Replay) -> RecordingStreamResult<()> {
    let names = replay.space.joint_names();
    let name = |c: usize| {
        names
            .get(c)
            .map_or_else(|| format!("coordinate {c}"), |n| n.to_string())
    };
    for (k, d) in replay.demos.iter().enumerate() {
        let t0 = d.stamps_ns.first().copied().unwrap_or(0);
        let times = d.stamps_ns.iter().map(|&t| seconds_since(t0, t));
        let series = Series {
            entity: &|c| entities::coordinate_of_demo(c, k),
            label: &|c| format!("{} demo {k}", name(c)),
            color: DEMO_GREY.into(),
        };
        series.log(rec, times, &d.positions, replay.dim)?;
    }
    for (k, r) in replay.rollouts.iter().enumerate() {
        let series = Series {
            entity: &|c| entities::coordinate_of_rollout(c, k),
            label: &|c| format!("{} {}", name(c), r.label),
            color: color(k),
        };
        series.log(rec, r.times_s.iter().copied(), &r.positions, replay.dim)?;
    }
    Ok(())
}

/// Demonstrations under the rollouts: a light grey.
const DEMO_GREY: u32 = 0xb4b4b4ff;

/// One path's coordinates as series: where each goes, what it is called, its colour.
struct Series<'a> {
    entity: &'a dyn Fn(usize) -> String,
    label: &'a dyn Fn(usize) -> String,
    color: re_sdk_types::components::Color,
}

impl Series<'_> {
    /// Coordinate `c` of every point, for c below `dim`, over `times` (seconds).
    fn log<P: std::ops::Index<usize, Output = f64>>(
        &self,
        rec: &RecordingStream,
        times: impl Iterator<Item = f64>,
        points: &[P],
        dim: usize,
    ) -> RecordingStreamResult<()> {
        let times = TimeColumn::new_duration_secs(timelines::SAMPLE_TIME, times);
        for c in 0..dim {
            let entity = (self.entity)(c);
            rec.send_columns(
                entity.as_str(),
                [times.clone()],
                Scalars::new(points.iter().map(|p| p[c])).columns_of_unit_batches()?,
            )?;
            let line = SeriesLines::new()
                .with_names([(self.label)(c)])
                .with_colors([self.color]);
            rec.log_static(entity.as_str(), &line)?;
        }
        Ok(())
    }
}

/// A perturbation drawn as an arrow: from the state before it, by its jump, coloured as its rollout.
struct Kick {
    origin: [f32; 3],
    vector: [f32; 3],
    rollout: usize,
}

/// Each kick as an arrow from the state before it to the state after, at the step it happened, and
/// one log line per step that had kicks.
fn log_perturbations(rec: &RecordingStream, paths: &[Rollout]) -> RecordingStreamResult<()> {
    let mut by_step: BTreeMap<usize, Vec<Kick>> = BTreeMap::new();
    for (k, p) in paths.iter().enumerate() {
        for event in &p.events {
            let Event::Perturbation { sample, delta, .. } = event else {
                continue;
            };
            if let Some(after) = p.positions.get(*sample) {
                let mut d = [0.0; 3];
                d[..delta.len().min(3)].copy_from_slice(&delta[..delta.len().min(3)]);
                let before = [after[0] - d[0], after[1] - d[1], after[2] - d[2]];
                by_step.entry(*sample).or_default().push(Kick {
                    origin: f32x3(&before),
                    vector: f32x3(&d),
                    rollout: k,
                });
            }
        }
    }
    if by_step.is_empty() {
        return Ok(());
    }
    let steps = TimeColumn::new_sequence(timelines::STEP, by_step.keys().map(|&s| s as i64));
    let lengths: Vec<usize> = by_step.values().map(Vec::len).collect();
    let all = || by_step.values().flatten();
    rec.send_columns(
        entities::PERTURBATIONS,
        [steps.clone()],
        Arrows3D::update_fields()
            .with_origins(all().map(|a| a.origin))
            .with_vectors(all().map(|a| a.vector))
            .with_colors(all().map(|a| color(a.rollout)))
            .columns(lengths)?,
    )?;
    let lines: Vec<String> = by_step
        .iter()
        .map(|(s, kicks)| {
            let size = |a: &Kick| a.vector.iter().map(|v| v * v).sum::<f32>().sqrt();
            let lo = kicks.iter().map(size).fold(f32::INFINITY, f32::min);
            let hi = kicks.iter().map(size).fold(0.0, f32::max);
            format!(
                "step {s}: {} rollout(s) perturbed, |delta| {lo:.3}..{hi:.3}",
                kicks.len()
            )
        })
        .collect();
    rec.send_columns(
        entities::EVENTS,
        [steps],
        TextLog::update_fields()
            .with_many_text(lines)
            .columns_of_unit_batches()?,
    )
}

/// The per-rollout summary as a markdown table (the first [`SUMMARY_ROWS`] rollouts), and the totals.
pub fn log_summary(rec: &RecordingStream, replay: &Replay) -> RecordingStreamResult<()> {
    let mut md = String::from(
        "| # | rollout | end | converged | final error | time to goal (s) | min clearance |\n|---:|---|---|---|---:|---:|---:|\n",
    );
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |c| format!("{c:.4}"));
    for (k, r) in replay.rollouts.iter().enumerate().take(SUMMARY_ROWS) {
        let rep = &r.report;
        let _ = writeln!(
            md,
            "| {k} | {} | {:?} | {} | {:.4} | {} | {} |",
            r.label,
            rep.end,
            if rep.converged { "yes" } else { "**no**" },
            rep.final_error,
            opt(rep.time_to_goal_s),
            opt(rep.min_clearance)
        );
    }
    if replay.rollouts.len() > SUMMARY_ROWS {
        let _ = writeln!(
            md,
            "\n… and {} more rollouts (every one is in rollouts.mcap).",
            replay.rollouts.len() - SUMMARY_ROWS
        );
    }
    let _ = writeln!(md, "\n**{}**", replay.summary.line());
    rec.log_static(entities::REPLAY_SUMMARY, &TextDocument::from_markdown(md))
}
