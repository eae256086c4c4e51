//! Fits beyond 3-D (joint space): small 4-D and 7-D problems fitted by the flow family and the paper's
//! network, certified by the independent verifier, their rollouts reaching the goal.

use formats::{DemoSet, Demonstration};
use learn::fit::{Family, FitSettings};
use learn::learn_model;
use learn::metrics::rollout;
use learn::training::DataOptions;
use model::settings::FlowSettings;

/// Three reaches in n-D to `goal`, bulging sideways along the last coordinate, 30 Hz, `samples` each.
fn reaches(n: usize, samples: usize) -> (Vec<Demonstration>, Vec<f64>) {
    let goal: Vec<f64> = (0..n).map(|c| 0.1 * c as f64 - 0.2).collect();
    let demos = (0..3)
        .map(|k| {
            let start: Vec<f64> = (0..n)
                .map(|c| goal[c] + 0.5 * ((c + k) as f64 * 1.3).cos())
                .collect();
            let total = (samples - 1) as f64 / 30.0;
            let (mut positions, mut velocities) = (Vec::new(), Vec::new());
            for j in 0..samples {
                let tau = j as f64 / (samples - 1) as f64;
                // A smooth rest-to-rest profile with a sideways bulge.
                let s = 1.0 - tau * tau * (3.0 - 2.0 * tau);
                let ds = -6.0 * tau * (1.0 - tau) / total;
                let bulge = 0.15 * (std::f64::consts::PI * tau).sin();
                let dbulge =
                    0.15 * std::f64::consts::PI * (std::f64::consts::PI * tau).cos() / total;
                let mut p: Vec<f64> = (0..n).map(|c| goal[c] + s * (start[c] - goal[c])).collect();
                let mut v: Vec<f64> = (0..n).map(|c| ds * (start[c] - goal[c])).collect();
                p[n - 1] += bulge;
                v[n - 1] += dbulge;
                positions.push(formats::point::padded(&p));
                velocities.push(formats::point::padded(&v));
            }
            Demonstration {
                frame_id: "base".into(),
                dim: n,
                stamps_ns: (0..samples as u64).map(|j| j * 33_333_333).collect(),
                positions,
                velocities,
            }
        })
        .collect();
    (demos, goal)
}

fn set(n: usize, samples: usize) -> (DemoSet, Vec<f64>) {
    let (demos, goal) = reaches(n, samples);
    let set = DemoSet {
        demos,
        record: testkit::placeholder_ingest_record("", "base", n),
        file_sha256: None,
    };
    (set, goal)
}

/// A small flow, cheap in the test profile.
fn small_flow() -> FitSettings {
    FitSettings {
        family: Family::Flow,
        flow: FlowSettings {
            layers: 3,
            segments: 4,
            levels: 1,
            iterations: 12,
            shooting_iterations: 4,
            gn_samples: 100,
            starts: 1,
            ..FlowSettings::default()
        },
        ..FitSettings::default()
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn flows_in_4d_and_7d_are_certified_and_reach_the_goal() {
    for n in [4, 7] {
        let (set, goal) = set(n, 90);
        let learned = learn_model(
            &set,
            &DataOptions::default(),
            &small_flow(),
            learn::Cancel::never(),
            &mut |_| {},
        )
        .unwrap_or_else(|e| panic!("{n}-D fit: {e}"));
        let model = &learned.model;
        assert_eq!(model.dim, n);
        let report = model.verify().expect("the fitted flow is certified");
        assert!(report.rate > 0.0, "{n}-D: rate {}", report.rate);
        for demo in &set.demos {
            let start = demo.coords(0).to_vec();
            let path = rollout(model, &start, demo.mean_period_s(), 10 * demo.len());
            let end = path.last().expect("a rollout");
            assert!(
                distance(end, &goal) < 0.05 * distance(&start, &goal),
                "{n}-D: ends {} from the goal",
                distance(end, &goal)
            );
        }
    }
}

#[test]
fn the_paper_network_fits_in_4d() {
    let (set, _) = set(4, 60);
    let settings = FitSettings {
        family: Family::Network,
        hidden: 2,
        restarts: 1,
        iterations: 5,
        lm_iterations: 30,
        ..FitSettings::default()
    };
    let learned = learn_model(
        &set,
        &DataOptions::default(),
        &settings,
        learn::Cancel::never(),
        &mut |_| {},
    )
    .expect("4-D network fit");
    assert_eq!(learned.model.dim, 4);
    learned
        .model
        .verify()
        .expect("the fitted network is certified");
}
