//! The PNG sink: demonstrations, rollouts, perturbation jumps, obstacles and goals, with the vector
//! field's streamlines in 2-D, or three orthogonal views in 3-D; a joint-space model's (any dimension) as one
//! panel per joint, each coordinate against time. Text uses a font compiled into the
//! binary (plotters' ab_glyph backend), so no system fonts are needed at run time.

use crate::generate::{Event, Replay};
use crate::obstacles::{Avoiding, Body, Scene, Shape};
use crate::GoalField;
use contract::AtomicOutput;
use model::field::{Towards, VectorField, MAX_DIM};
use model::integrate::{integrate, Method, StopRule, Unguarded};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;
use thiserror::Error;

/// Why a picture could not be made; no file appears at its path.
#[derive(Debug, Error)]
pub enum PlotError {
    /// plotters failed to draw; holds its error.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The font compiled into the binary could not be registered.
    #[error("cannot register the built-in font: {0}")]
    Font(String),
    /// The output cannot be created or committed (it names an input, its directory is missing, …).
    #[error(transparent)]
    Output(#[from] contract::OutputError),
    /// The pixels could not be encoded or written as a PNG.
    #[error("PNG encoding failed: {0}")]
    Encode(#[from] image::ImageError),
}

pub(crate) fn draw_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw(format!("{e:?}"))
}

pub(crate) const FONT: &str = "sans-serif";

pub(crate) fn register_font() -> Result<(), PlotError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .map_err(|_| "Ubuntu Light is not a valid font".to_string())
    })
    .clone()
    .map_err(PlotError::Font)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type Chart<'c, 'a> =
    ChartContext<'c, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Size of a 2-D model's picture in pixels (width, height).
pub const SIZE_2D: (u32, u32) = (1000, 900);
/// Size of a 3-D model's picture (three views side by side) in pixels (width, height).
pub const SIZE_3D: (u32, u32) = (1800, 700);
/// Width of a joint-space model's picture, and the height of each joint's panel, in pixels.
pub const JOINT_PANEL: (u32, u32) = (1400, 220);
/// Streamline seeds per axis (2-D).
const STREAM_SEEDS: usize = 18;

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// Renders `replay` to a PNG at `path` (atomically). `field` draws the streamlines of 2-D plots.
pub fn save(
    replay: &Replay,
    field: Option<&dyn GoalField>,
    path: &Path,
    inputs: &[&Path],
) -> Result<(), PlotError> {
    register_font()?;
    if !replay.space.is_cartesian() {
        return save_joints(replay, path, inputs);
    }
    let size = if replay.dim == 2 { SIZE_2D } else { SIZE_3D };
    let mut pixels = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (head, body) = root.split_vertically(70);
        draw_header(&head, replay)?;
        if replay.dim == 2 {
            draw_view(&body, replay, (0, 1), field)?;
        } else {
            for (area, axes) in body
                .split_evenly((1, 3))
                .iter()
                .zip([(0, 1), (0, 2), (1, 2)])
            {
                draw_view(area, replay, axes, None)?;
            }
        }
        root.present().map_err(draw_err)?;
    }
    write_png(&pixels, size, path, inputs)
}

/// A joint-space replay: per joint, the demonstrations (grey, on their own clock from 0) and the rollouts
/// (coloured; red if not converged) against time, and each goal's value as a green line.
fn save_joints(replay: &Replay, path: &Path, inputs: &[&Path]) -> Result<(), PlotError> {
    let n = replay.dim;
    let size = (JOINT_PANEL.0, 70 + JOINT_PANEL.1 * n as u32);
    let names = replay.space.joint_names();
    let units: Vec<&str> = (replay.space.joints().iter())
        .map(|j| j.unit.symbol())
        .collect();
    let t_end = (replay.rollouts.iter())
        .filter_map(|r| r.times_s.last().map(|t| r.t0_s + t))
        .chain(
            replay
                .demos
                .iter()
                .map(|d| d.times_s().last().copied().unwrap_or(0.0)),
        )
        .fold(1e-3, f64::max);
    let goals = replay.goals();
    let mut pixels = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (head, body) = root.split_vertically(70);
        draw_header(&head, replay)?;
        for (c, area) in body.split_evenly((n, 1)).iter().enumerate() {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            let mut add = |v: f64| {
                if v.is_finite() {
                    (lo, hi) = (lo.min(v), hi.max(v));
                }
            };
            replay
                .demos
                .iter()
                .flat_map(|d| &d.positions)
                .for_each(|p| add(p[c]));
            (replay.rollouts.iter())
                .filter(|r| r.report.end != model::integrate::EndReason::Diverged)
                .flat_map(|r| &r.positions)
                .for_each(|p| add(p[c]));
            goals.iter().for_each(|g| add(g[c]));
            if !lo.is_finite() {
                (lo, hi) = (-1.0, 1.0);
            }
            let pad = 0.06 * (hi - lo).max(1e-6);
            let name = names.get(c).copied().unwrap_or("?");
            let unit = units.get(c).copied().unwrap_or("");
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(if c + 1 == n { 30 } else { 16 })
                .y_label_area_size(60)
                .caption(format!("{name} ({unit})"), (FONT, 16))
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
                .map_err(draw_err)?;
            chart
                .configure_mesh()
                .x_labels(10)
                .y_labels(4)
                .x_desc(if c + 1 == n { "time (s)" } else { "" })
                .label_style((FONT, 12))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(draw_err)?;
            for d in &replay.demos {
                let line = d
                    .times_s()
                    .into_iter()
                    .zip(d.positions.iter().map(|p| p[c]));
                chart
                    .draw_series(LineSeries::new(
                        line,
                        RGBColor(150, 150, 150).stroke_width(2),
                    ))
                    .map_err(draw_err)?;
            }
            for (k, r) in replay.rollouts.iter().enumerate() {
                let color: RGBColor = if !r.report.converged {
                    RGBColor(220, 30, 30)
                } else {
                    let (r, g, b) = Palette99::pick(k).to_rgba().rgb();
                    RGBColor(r, g, b)
                };
                let line = (r.times_s.iter())
                    .zip(&r.positions)
                    .map(|(t, p)| (r.t0_s + t, p[c]));
                chart
                    .draw_series(LineSeries::new(line, color.stroke_width(1)))
                    .map_err(draw_err)?;
            }
            for g in &goals {
                chart
                    .draw_series(LineSeries::new(
                        [(0.0, g[c]), (t_end, g[c])],
                        RGBColor(20, 150, 40).stroke_width(1),
                    ))
                    .map_err(draw_err)?;
            }
        }
        root.present().map_err(draw_err)?;
    }
    write_png(&pixels, size, path, inputs)
}

/// Encodes an RGB buffer of `size` pixels as a PNG at `path` (atomically, never over an input).
pub(crate) fn write_png(
    pixels: &[u8],
    size: (u32, u32),
    path: &Path,
    inputs: &[&Path],
) -> Result<(), PlotError> {
    let mut out = AtomicOutput::create(path, inputs)?;
    image::codecs::png::PngEncoder::new(&mut out).write_image(
        pixels,
        size.0,
        size.1,
        image::ExtendedColorType::Rgb8,
    )?;
    out.commit()?;
    Ok(())
}

use image::ImageEncoder;

fn draw_header(area: &Area<'_>, replay: &Replay) -> Result<(), PlotError> {
    let certified = replay.source.certification.is_certified();
    // The file's name, not where it lies: the same picture from any directory (docs keep these images).
    let model = replay
        .source
        .model_path
        .as_deref()
        .map(Path::new)
        .and_then(Path::file_name);
    let title = match model {
        Some(name) => format!("cdsp-replay {}", name.to_string_lossy()),
        None => "cdsp-replay".to_string(),
    };
    area.draw_text(&title, &(FONT, 24).into_font().color(&BLACK), (12, 6))
        .map_err(draw_err)?;
    let mut line = replay.summary.line();
    if let Some(scene) = &replay.scene {
        line.push_str(&format!(
            "; obstacles: {} ({})",
            scene.obstacles.len(),
            method_name(scene)
        ));
    }
    area.draw_text(&line, &(FONT, 18).into_font().color(&BLACK), (12, 38))
        .map_err(draw_err)?;
    if !certified {
        let (w, _) = area.dim_in_pixel();
        area.draw_text(
            "UNCERTIFIED MODEL: convergence not guaranteed",
            &(FONT, 22).into_font().color(&RED),
            (w as i32 - 520, 6),
        )
        .map_err(draw_err)?;
    }
    Ok(())
}

fn method_name(scene: &crate::obstacles::Scene) -> &'static str {
    match scene.method {
        crate::obstacles::AvoidanceMethod::Potential { .. } => "potential",
        crate::obstacles::AvoidanceMethod::Modulation { .. } => "modulation",
    }
}

/// The square-ish range covering everything drawn in the plane `axes`.
fn bounds(replay: &Replay, axes: (usize, usize)) -> ((f64, f64), (f64, f64)) {
    let (a, b) = axes;
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut add = |p: &[f64; MAX_DIM], r: f64| {
        for (slot, ax) in [a, b].into_iter().enumerate() {
            if p[ax].is_finite() {
                lo[slot] = lo[slot].min(p[ax] - r);
                hi[slot] = hi[slot].max(p[ax] + r);
            }
        }
    };
    for d in &replay.demos {
        d.positions.iter().for_each(|p| add(&(*p).into(), 0.0));
    }
    for r in &replay.rollouts {
        // A diverging rollout would shrink everything else to a dot: frame only its start
        // (the part of it inside the view is still drawn).
        if r.report.end == model::integrate::EndReason::Diverged {
            add(&r.start, 0.0);
        } else {
            r.positions.iter().for_each(|p| add(p, 0.0));
        }
        add(&r.goal, 0.0);
    }
    if let Some(scene) = &replay.scene {
        for o in &scene.obstacles {
            let (c, r) = match &o.shape {
                Shape::Point { center } => (*center, o.influence),
                Shape::Sphere { center, radius } => (*center, *radius),
                Shape::Box {
                    center, half_size, ..
                } => (*center, half_size.iter().map(|h| h * h).sum::<f64>().sqrt()),
            };
            add(&formats::point::padded(&c).into(), r);
        }
    }
    if !lo[0].is_finite() {
        return ((-1.0, 1.0), (-1.0, 1.0));
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9) * 1.08;
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    (
        (centre[0] - span / 2.0, centre[0] + span / 2.0),
        (centre[1] - span / 2.0, centre[1] + span / 2.0),
    )
}

/// Outline of an obstacle in the plane `axes` (a circle for spheres, the projected edges for boxes).
fn outline(body: &Body, influence: f64, axes: (usize, usize)) -> Vec<Vec<(f64, f64)>> {
    let (a, b) = axes;
    let circle = |c: &[f64; 3], r: f64| {
        vec![(0..=64)
            .map(|i| {
                let t = i as f64 / 64.0 * std::f64::consts::TAU;
                (c[a] + r * t.cos(), c[b] + r * t.sin())
            })
            .collect()]
    };
    match &body.shape {
        Shape::Point { center } => circle(center, influence),
        Shape::Sphere { center, radius } => circle(center, *radius),
        Shape::Box {
            center,
            half_size,
            rpy,
        } => {
            let rot = nalgebra::Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
            let corner = |k: usize| {
                let local = nalgebra::Vector3::new(
                    if k & 1 == 0 {
                        -half_size[0]
                    } else {
                        half_size[0]
                    },
                    if k & 2 == 0 {
                        -half_size[1]
                    } else {
                        half_size[1]
                    },
                    if k & 4 == 0 {
                        -half_size[2]
                    } else {
                        half_size[2]
                    },
                );
                let p = rot * local + nalgebra::Vector3::from(*center);
                (p[a], p[b])
            };
            let mut edges = Vec::new();
            for k in 0..8usize {
                for bit in [1usize, 2, 4] {
                    if k & bit == 0 {
                        edges.push(vec![corner(k), corner(k | bit)]);
                    }
                }
            }
            edges
        }
    }
}

fn draw_view(
    area: &Area<'_>,
    replay: &Replay,
    axes: (usize, usize),
    field: Option<&dyn GoalField>,
) -> Result<(), PlotError> {
    let ((x0, x1), (y0, y1)) = bounds(replay, axes);
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .caption(
            format!("{}-{}", AXIS_NAMES[axes.0], AXIS_NAMES[axes.1]),
            (FONT, 20),
        )
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(AXIS_NAMES[axes.0])
        .y_desc(AXIS_NAMES[axes.1])
        .label_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(draw_err)?;

    if let (Some(field), Some(first)) = (field, replay.rollouts.first()) {
        for line in streamlines(replay, field, &first.goal, (x0, x1), (y0, y1)) {
            chart
                .draw_series(LineSeries::new(
                    line,
                    RGBColor(190, 200, 215).stroke_width(1),
                ))
                .map_err(draw_err)?;
        }
    }
    if let Some(scene) = &replay.scene {
        draw_obstacles(&mut chart, scene, axes)?;
    }
    draw_rollouts(&mut chart, replay, axes)?;
    // Demonstrations and goals on top of the rollouts, so they stay visible among many.
    draw_demos_and_goals(&mut chart, replay, axes)
}

/// Each obstacle's outline in the view: points as their influence circle and a cross, bodies outlined
/// (spheres also filled).
fn draw_obstacles(
    chart: &mut Chart<'_, '_>,
    scene: &Scene,
    axes: (usize, usize),
) -> Result<(), PlotError> {
    for o in &scene.obstacles {
        for part in outline(&o.body, o.influence, axes) {
            if matches!(o.shape, Shape::Point { .. }) {
                chart
                    .draw_series(LineSeries::new(part, RED.mix(0.6).stroke_width(1)))
                    .map_err(draw_err)?;
            } else if matches!(o.shape, Shape::Sphere { .. }) {
                chart
                    .draw_series(std::iter::once(Polygon::new(part.clone(), RED.mix(0.3))))
                    .map_err(draw_err)?;
                chart
                    .draw_series(LineSeries::new(part, RED.stroke_width(2)))
                    .map_err(draw_err)?;
            } else {
                chart
                    .draw_series(LineSeries::new(part, RED.stroke_width(2)))
                    .map_err(draw_err)?;
            }
        }
        if let Shape::Point { center } = o.shape {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (center[axes.0], center[axes.1]),
                    6,
                    RED.stroke_width(2),
                )))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

/// Each rollout (red if it did not converge), its perturbation jumps in orange, its start as a dot.
fn draw_rollouts(
    chart: &mut Chart<'_, '_>,
    replay: &Replay,
    axes: (usize, usize),
) -> Result<(), PlotError> {
    let pick = |p: &[f64; MAX_DIM]| (p[axes.0], p[axes.1]);
    let many = replay.rollouts.len() > 200;
    for (k, r) in replay.rollouts.iter().enumerate() {
        let color: RGBColor = if !r.report.converged {
            RGBColor(220, 30, 30)
        } else {
            let (r, g, b) = Palette99::pick(k).to_rgba().rgb();
            RGBColor(r, g, b)
        };
        let width = if many { 1 } else { 2 };
        // Split at perturbations so that the jump is drawn as its own (orange) segment.
        let mut cuts: Vec<usize> = r
            .events
            .iter()
            .filter_map(|e| {
                if let Event::Perturbation { sample, .. } = e {
                    Some(*sample)
                } else {
                    None
                }
            })
            .collect();
        cuts.push(r.positions.len());
        let mut from = 0;
        for cut in cuts {
            let pts: Vec<(f64, f64)> = r.positions[from..cut].iter().map(pick).collect();
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(width)))
                .map_err(draw_err)?;
            if cut < r.positions.len() && cut > 0 {
                let jump = vec![pick(&r.positions[cut - 1]), pick(&r.positions[cut])];
                chart
                    .draw_series(LineSeries::new(jump, RGBColor(255, 140, 0).stroke_width(2)))
                    .map_err(draw_err)?;
            }
            from = cut;
        }
        if !many {
            chart
                .draw_series(std::iter::once(Circle::new(
                    pick(&r.start),
                    4,
                    color.filled(),
                )))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

fn draw_demos_and_goals(
    chart: &mut Chart<'_, '_>,
    replay: &Replay,
    axes: (usize, usize),
) -> Result<(), PlotError> {
    let pick = |p: &[f64; MAX_DIM]| (p[axes.0], p[axes.1]);
    for d in &replay.demos {
        let pts: Vec<(f64, f64)> = d.positions.iter().map(|p| pick(&(*p).into())).collect();
        chart
            .draw_series(LineSeries::new(pts, BLACK.mix(0.8).stroke_width(3)))
            .map_err(draw_err)?;
    }
    for g in replay.goals() {
        chart
            .draw_series(std::iter::once(Cross::new(
                pick(&g),
                10,
                RGBColor(20, 150, 40).stroke_width(4),
            )))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Short forward integrations from a grid of seeds: the flow's direction everywhere in view.
fn streamlines(
    replay: &Replay,
    field: &dyn GoalField,
    goal: &[f64; MAX_DIM],
    xr: (f64, f64),
    yr: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let towards = Towards::new(field, &goal[..2]);
    let span = (xr.1 - xr.0).max(yr.1 - yr.0);
    // Each streamline runs until it has covered about one grid cell (measured by the field's speed at its seed).
    let mut lines = Vec::new();
    for i in 0..STREAM_SEEDS {
        for j in 0..STREAM_SEEDS {
            let seed = [
                xr.0 + (i as f64 + 0.5) / STREAM_SEEDS as f64 * (xr.1 - xr.0),
                yr.0 + (j as f64 + 0.5) / STREAM_SEEDS as f64 * (yr.1 - yr.0),
                0.0,
            ];
            if replay
                .scene
                .as_ref()
                .is_some_and(|s| s.containing(&seed[..2]).is_some())
            {
                continue;
            }
            let mut v = [0.0; 2];
            towards.eval(&seed[..2], &mut v);
            let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            if !(speed.is_finite() && speed > 0.0) {
                continue;
            }
            let duration = 0.9 * span / STREAM_SEEDS as f64 / speed;
            let method = Method::Rk4 {
                step_s: duration / 12.0,
            };
            let stop = StopRule {
                goal_tolerance: span * 1e-3,
                time_limit_s: duration,
            };
            let path = match &replay.scene {
                Some(scene) => {
                    let avoiding = Avoiding::new(&towards, scene);
                    integrate(&avoiding, &avoiding, &method, &stop, &seed, goal, &[])
                }
                None => integrate(&towards, &Unguarded, &method, &stop, &seed, goal, &[]),
            };
            lines.push(path.positions.iter().map(|p| (p[0], p[1])).collect());
        }
    }
    lines
}
