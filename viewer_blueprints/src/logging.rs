//! Small pieces every stage's logging shares: the world frame, colours, f64 → f32 points.

use crate::entities;
use crate::entities::timelines;
use formats::Demonstration;
use re_sdk::{log::TimeColumn, RecordingStream, RecordingStreamResult};
use re_sdk_types::archetypes::{Arrows3D, LineStrips3D, Points3D, Scalars, SeriesLines};
use re_sdk_types::components::Radius;

/// Declares the world right-handed with z up (cdsp's convention, also ROS's), so the 3-D views
/// orient themselves correctly.
pub fn log_world_frame(rec: &RecordingStream) -> RecordingStreamResult<()> {
    rec.log_static(
        entities::WORLD,
        &re_sdk_types::archetypes::ViewCoordinates::RIGHT_HAND_Z_UP(),
    )
}

/// A fixed, distinguishable colour for item `k` (the Tableau 10 palette, cycled), so that
/// demonstration 3 has the same colour in every view and every run.
pub fn color(k: usize) -> re_sdk_types::components::Color {
    const TABLEAU10: [u32; 10] = [
        0x4e79a7ff, 0xf28e2bff, 0xe15759ff, 0x76b7b2ff, 0x59a14fff, 0xedc948ff, 0xb07aa1ff,
        0xff9da7ff, 0x9c755fff, 0xbab0acff,
    ];
    re_sdk_types::components::Color::from_u32(TABLEAU10[k % TABLEAU10.len()])
}

/// Rerun stores positions as f32; cdsp computes in f64. A longer state (replay's `[f64; MAX_DIM]`) gives its
/// first three numbers, its position when it is Cartesian.
pub fn f32x3<const N: usize>(p: &[f64; N]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// Velocity arrows show how far the hand moves in this time (a raw m/s vector would be a metre long).
pub const ARROW_TIME_S: f64 = 0.1;

/// Seconds from `origin_ns` to `stamp_ns` (0 before the origin).
pub fn seconds_since(origin_ns: u64, stamp_ns: u64) -> f64 {
    stamp_ns.saturating_sub(origin_ns) as f64 * 1e-9
}

/// Rerun stores vectors as f32; cdsp computes in f64.
pub fn f32v(v: &nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// The position of a Cartesian state (its first three numbers), as Rerun stores it.
pub fn f32s(p: &formats::Point) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// Each demonstration: its whole path (static), and over `sample_time` its position, a velocity
/// arrow (`velocity * ARROW_TIME_S`) and its speed. A state of more than three coordinates (a joint
/// configuration) has no place in the 3-D view: each coordinate is a series of its own instead
/// ([`entities::demo_coordinate`]). `origin_ns` is the zero of the timeline; learn and replay, which
/// have no recording, pass the earliest demonstration stamp.
pub fn log_demonstrations(
    rec: &RecordingStream,
    demos: &[Demonstration],
    origin_ns: u64,
) -> RecordingStreamResult<()> {
    for (k, demo) in demos.iter().enumerate() {
        if demo.is_empty() {
            continue;
        }
        let c = color(k);
        let times = TimeColumn::new_duration_secs(
            timelines::SAMPLE_TIME,
            demo.stamps_ns.iter().map(|&t| seconds_since(origin_ns, t)),
        );
        if demo.dim > 3 {
            log_coordinates(rec, k, demo, &times)?;
        } else {
            log_path(rec, k, demo, &times)?;
        }
        rec.send_columns(
            entities::demo_speed(k),
            [times],
            Scalars::new(demo.velocities.iter().map(|v| v.norm())).columns_of_unit_batches()?,
        )?;
        rec.log_static(
            entities::demo_speed(k),
            &SeriesLines::new()
                .with_names([format!("demo {k}")])
                .with_colors([c]),
        )?;
    }
    Ok(())
}

/// A Cartesian demonstration in the 3-D view: its path, its position and velocity arrow over time.
fn log_path(
    rec: &RecordingStream,
    k: usize,
    demo: &Demonstration,
    times: &TimeColumn,
) -> RecordingStreamResult<()> {
    let positions: Vec<[f32; 3]> = demo.positions.iter().map(f32s).collect();
    let c = color(k);
    rec.log_static(
        entities::demo_path(k),
        &LineStrips3D::new([positions.clone()])
            .with_colors([c])
            .with_labels([format!("demo {k}")]),
    )?;
    rec.send_columns(
        entities::demo_position(k),
        [times.clone()],
        Points3D::update_fields()
            .with_positions(positions.iter().copied())
            .columns_of_unit_batches()?,
    )?;
    rec.log_static(
        entities::demo_position(k),
        &Points3D::update_fields()
            .with_colors([c])
            .with_radii([Radius::new_ui_points(5.0)]),
    )?;
    rec.send_columns(
        entities::demo_velocity(k),
        [times.clone()],
        Arrows3D::update_fields()
            .with_origins(positions.iter().copied())
            .with_vectors(demo.velocities.iter().map(|v| f32s(&(v * ARROW_TIME_S))))
            .columns_of_unit_batches()?,
    )?;
    rec.log_static(
        entities::demo_velocity(k),
        &Arrows3D::update_fields().with_colors([c]),
    )?;
    Ok(())
}

/// A joint-space demonstration: one time series per coordinate, under the demonstration.
fn log_coordinates(
    rec: &RecordingStream,
    k: usize,
    demo: &Demonstration,
    times: &TimeColumn,
) -> RecordingStreamResult<()> {
    for c in 0..demo.dim {
        let entity = entities::demo_coordinate(k, c);
        rec.send_columns(
            entity.as_str(),
            [times.clone()],
            Scalars::new(demo.positions.iter().map(|p| p[c])).columns_of_unit_batches()?,
        )?;
        rec.log_static(
            entity.as_str(),
            &SeriesLines::new()
                .with_names([format!("demo {k}, coordinate {c}")])
                .with_colors([color(k)]),
        )?;
    }
    Ok(())
}
