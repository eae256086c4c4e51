//! Fit time of a 3-D model from 4 demonstrations of 300 samples each (target < 1 s, single thread,
//! release), median of 5 runs, for the certified fit (M = I and learned M) and the unconstrained one.

use formats::Demonstration;
use learn::fit::{fit, Family, FitSettings, MetricMode};
use learn::training::{prepare, DataOptions};
use nalgebra::Vector3;
use std::time::Instant;

/// Reaches along sideways arcs to the origin (as in the CLI tests), 30 Hz, 300 samples.
fn arcs() -> Vec<Demonstration> {
    (0..4)
        .map(|k| {
            let angle = 0.5 + 0.3 * k as f64;
            let start = Vector3::new(0.45 * angle.cos(), 0.45 * angle.sin(), 0.25);
            let side = Vector3::new(0.0, 0.0, 0.12);
            let samples = 300;
            let total = (samples - 1) as f64 / 30.0;
            let pi = std::f64::consts::PI;
            let (mut positions, mut velocities) = (Vec::new(), Vec::new());
            for j in 0..samples {
                let tau = j as f64 / (samples - 1) as f64;
                let phi = 1.0 - (-4.0 * tau).exp() * (1.0 + 4.0 * tau);
                let dphi = 16.0 * tau * (-4.0 * tau).exp() / total;
                positions.push(start * (1.0 - phi) + side * (pi * phi).sin());
                velocities.push(-start * dphi + side * (pi * (pi * phi).cos() * dphi));
            }
            Demonstration {
                frame_id: "world".into(),
                dim: 3,
                stamps_ns: (0..samples as u64).map(|j| j * 33_333_333).collect(),
                positions: positions
                    .into_iter()
                    .map(formats::point::from_xyz)
                    .collect(),
                velocities: velocities
                    .into_iter()
                    .map(formats::point::from_xyz)
                    .collect(),
            }
        })
        .collect()
}

fn main() {
    let set = prepare(&arcs(), &DataOptions::default()).expect("valid data");
    let plain = FitSettings {
        family: Family::Network,
        warp_layers: 0,
        ..FitSettings::default()
    };
    for (label, settings) in [
        (
            "certified flow, chosen on held-out demonstrations (default)",
            FitSettings::default(),
        ),
        ("certified, M = I", plain.clone()),
        (
            "certified, warped (4 x 8), M = I",
            FitSettings {
                warp_layers: 4,
                warp_hidden: 8,
                ..plain.clone()
            },
        ),
        (
            "certified, learned M",
            FitSettings {
                metric: MetricMode::Learn,
                ..plain.clone()
            },
        ),
        (
            "unconstrained",
            FitSettings {
                unconstrained: true,
                ..plain.clone()
            },
        ),
    ] {
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..5 {
            let t = Instant::now();
            last = Some(
                fit(&set, &settings, learn::Cancel::never(), &mut |_| {}).expect("fit succeeds"),
            );
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let out = last.expect("five runs");
        println!(
            "3-D, 4 x 300 samples ({} trained on), {label}: median {:.3} s (min {:.3}, max {:.3}); objective {:.4}, stop: {}",
            set.train.len(), times[2], times[0], times[4], out.objective, out.stop
        );
    }
}
