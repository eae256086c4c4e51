//! The joint-trajectory PNG of a [`RobotRun`]: one panel per joint (rows s0 … w2, columns left and right arm),
//! each angle against time with its URDF limits, and the moving segments' names; same font and PNG encoding
//! as the rollout plot ([`crate::plot`]).

use super::RobotRun;
use crate::plot::{draw_err, register_font, write_png, PlotError, FONT};
use plotters::prelude::*;
use robot::baxter::{self, Side};
use std::path::Path;

/// Size of the picture in pixels (width, height).
pub const SIZE: (u32, u32) = (1600, 1500);

const LIMIT_COLOR: RGBColor = RGBColor(215, 60, 50);
const ARM_COLORS: [RGBColor; 2] = [RGBColor(30, 110, 190), RGBColor(30, 150, 80)];

/// Renders the joint trajectories of `run` to a PNG at `path` (atomically).
pub fn save(run: &RobotRun, path: &Path, inputs: &[&Path]) -> Result<(), PlotError> {
    register_font()?;
    let states = run.states();
    let t0 = states.first().map_or(0, |s| s.stamp_ns);
    let times: Vec<f64> = states
        .iter()
        .map(|s| (s.stamp_ns - t0) as f64 * 1e-9)
        .collect();
    let t_end = times.last().copied().unwrap_or(0.0).max(1e-3);
    let mut pixels = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (head, body) = root.split_vertically(80);
        let worst = run
            .motions
            .iter()
            .map(|m| m.path.report.worst_position_error)
            .fold(0.0, f64::max);
        let fastest = run
            .motions
            .iter()
            .filter_map(|m| m.path.report.fastest())
            .max_by(|a, b| a.ratio().total_cmp(&b.ratio()));
        head.draw(&Text::new(
            "Baxter joint trajectories (rad) over the task, both arms".to_string(),
            (20, 12),
            (FONT, 26),
        ))
        .map_err(draw_err)?;
        let segments: Vec<String> = run
            .motions
            .iter()
            .map(|m| format!("{} ({})", m.label, m.side))
            .collect();
        let speed = fastest.map_or(String::new(), |s| {
            format!(
                "; fastest joint {} at {:.2} rad/s ({:.0} % of its limit)",
                s.joint,
                s.peak,
                100.0 * s.ratio()
            )
        });
        head.draw(&Text::new(
            format!(
                "approach {:.2} s, then {}; worst IK position error {:.2e} m{speed}",
                run.approach.duration_s,
                segments.join(", "),
                worst
            ),
            (20, 48),
            (FONT, 16),
        ))
        .map_err(draw_err)?;
        let cells = body.split_evenly((7, 2));
        for (row, joint) in baxter::JOINTS.iter().enumerate() {
            for (col, side) in Side::BOTH.iter().enumerate() {
                let area = &cells[2 * row + col];
                let limits = run.chains[col].joints()[row].limits;
                let values: Vec<(f64, f64)> = times
                    .iter()
                    .zip(&states)
                    .map(|(&t, s)| (t, s.positions[7 * col + row]))
                    .collect();
                let (lo, hi) = (limits.lower, limits.upper);
                let pad = 0.05 * (hi - lo);
                let mut chart = ChartBuilder::on(area)
                    .margin(6)
                    .x_label_area_size(if row == 6 { 28 } else { 14 })
                    .y_label_area_size(48)
                    .caption(format!("{side}_{joint}"), (FONT, 15))
                    .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
                    .map_err(draw_err)?;
                chart
                    .configure_mesh()
                    .x_labels(8)
                    .y_labels(4)
                    .x_desc(if row == 6 { "time (s)" } else { "" })
                    .label_style((FONT, 12))
                    .light_line_style(RGBColor(238, 238, 238))
                    .draw()
                    .map_err(draw_err)?;
                for limit in [lo, hi] {
                    chart
                        .draw_series(LineSeries::new(
                            [(0.0, limit), (t_end, limit)],
                            LIMIT_COLOR.stroke_width(1),
                        ))
                        .map_err(draw_err)?;
                }
                chart
                    .draw_series(LineSeries::new(values, ARM_COLORS[col].stroke_width(2)))
                    .map_err(draw_err)?;
            }
        }
        root.present().map_err(draw_err)?;
    }
    write_png(&pixels, SIZE, path, inputs)
}
