//! Demonstrations shared by the flow and warp tests: 2-D reaches that curl around the goal.
#![allow(dead_code)] // each test binary uses its own part

use formats::{DemoSet, Demonstration};
use learn::fit::{Family, FitSettings};
use learn::Model;
use nalgebra::Vector3;

pub const GOAL: [f64; 2] = [3.0, -1.0];

/// Reaches that first move away from the goal and then spiral into it, turning by about 2.5 rad, like many
/// LASA shapes: no field contracting in a constant metric can follow them, because (x − g)ᵀM(x − g) would
/// have to grow first. 100 Hz, analytic velocities.
pub fn spirals(count: usize, samples: usize) -> Vec<Demonstration> {
    (0..count)
        .map(|k| {
            let start_angle = 0.2 * k as f64;
            let duration = 4.0;
            let (mut positions, mut velocities) = (Vec::new(), Vec::new());
            for j in 0..samples {
                let t = duration * j as f64 / (samples - 1) as f64;
                // r = 0.6 (1 + 3t) e^{−1.5t} grows until t = 1/3 (to 0.73), then decays to 0.
                let r = 0.6 * (1.0 + 3.0 * t) * (-1.5 * t).exp();
                let dr = 0.6 * (1.5 - 4.5 * t) * (-1.5 * t).exp();
                let a = start_angle + 2.5 * (1.0 - (-1.5 * t).exp());
                let da = 2.5 * 1.5 * (-1.5 * t).exp();
                positions.push(Vector3::new(
                    GOAL[0] + r * a.cos(),
                    GOAL[1] + r * a.sin(),
                    0.0,
                ));
                velocities.push(Vector3::new(
                    dr * a.cos() - r * a.sin() * da,
                    dr * a.sin() + r * a.cos() * da,
                    0.0,
                ));
            }
            Demonstration {
                frame_id: "world".into(),
                dim: 2,
                stamps_ns: (0..samples as u64).map(|j| j * 10_000_000).collect(),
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

/// `count` spirals of 300 samples as a demos file would hold them.
pub fn demo_set(count: usize) -> DemoSet {
    DemoSet {
        demos: spirals(count, 300),
        record: testkit::placeholder_ingest_record("", "world", 2),
        file_sha256: None,
    }
}

/// The paper's network (the families compare against it).
pub fn paper() -> FitSettings {
    FitSettings {
        family: Family::Network,
        ..FitSettings::default()
    }
}

/// The model's analytic Jacobian at `x` (goal [`GOAL`]) against central differences of its velocity, to a
/// relative tolerance `tol`.
pub fn assert_jacobian_matches_differences(model: &Model, x: [f64; 2], tol: f64) {
    let mut jac = [0.0; 4];
    model.jacobian(&x, &GOAL, &mut jac);
    let eps = 1e-6;
    for c in 0..2 {
        let (mut xp, mut xm) = (x, x);
        xp[c] += eps;
        xm[c] -= eps;
        let (mut fp, mut fm) = ([0.0; 2], [0.0; 2]);
        model.velocity(&xp, &GOAL, &mut fp);
        model.velocity(&xm, &GOAL, &mut fm);
        for r in 0..2 {
            let fd = (fp[r] - fm[r]) / (2.0 * eps);
            assert!(
                (fd - jac[r * 2 + c]).abs() < tol * (1.0 + fd.abs()),
                "J[{r}][{c}] at {x:?}: {} vs {fd}",
                jac[r * 2 + c]
            );
        }
    }
}
