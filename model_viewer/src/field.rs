//! The vector field as arrows on a grid around the demonstrations, and the goal.

use formats::Demonstration;
use re_sdk::{RecordingStream, RecordingStreamResult};
use re_sdk_types::archetypes::{Arrows3D, Points3D};
use re_sdk_types::components::Radius;
use viewer_blueprints::entities;
use viewer_blueprints::logging::f32x3;

/// Grid points per axis of the vector-field view of a 2-D model (a plane of arrows).
pub const FIELD_GRID_2D: usize = 25;
/// Grid points per axis of the vector-field view of a 3-D model (a cube of arrows).
pub const FIELD_GRID_3D: usize = 9;

/// A velocity field in world coordinates: `velocity(x, out)` writes `x_dot` at `x` (`dim` entries).
pub type Velocity<'a> = &'a dyn Fn(&[f64], &mut [f64]);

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
