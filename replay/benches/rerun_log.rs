//! How long logging 10 000 rollouts of 1 000 steps to an `.rrd` takes, and how big the file is.
//! `cargo bench -p cdsp-replay --bench rerun_log` (`CDSP_BENCH_ROLLOUTS` / `CDSP_BENCH_STEPS` set
//! other sizes). Generation comes first and is not timed.

use model::integrate::{Method, StopRule};
use replay::generate::{FieldSource, Plan, Request, Settings};
use replay::starts::{Aabb, StartSpec};
use replay::viewer::log_replay;
use replay::{Certification, LinearField};
use std::time::Instant;
use viewer_blueprints::{Layout, RecordingName, Target, Viewer};

fn env(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let rollouts = env("CDSP_BENCH_ROLLOUTS", 10_000);
    let steps = env("CDSP_BENCH_STEPS", 1_000);
    let goal = [0.0, 0.0, 0.0];
    let field = LinearField::new(3, &[1.0, 0.4, 0.0, -0.4, 0.8, 0.0, 0.0, 0.0, 1.2], &goal);
    let step_s = 0.005;
    let settings = Settings {
        plan: Plan::Starts {
            starts: StartSpec::Random { count: rollouts },
            goal: None,
        },
        method: Method::Rk4 { step_s },
        // No goal tolerance and a time limit of `steps` steps: every rollout has steps + 1 points.
        stop: StopRule {
            goal_tolerance: 0.0,
            time_limit_s: step_s * steps as f64,
        },
        seed: 1,
        perturbations: vec![],
        workspace: None,
        start_box: Aabb::parse("-1,-1,-1,1,1,1", 3, "the start box").ok(),
        start_margin: 0.0,
        speed_limits: None,
    };
    let source = FieldSource {
        model_path: None,
        model_sha256: None,
        certification: Certification::Analytic {
            description: "benchmark field".into(),
        },
        lineage: None,
    };
    let t = Instant::now();
    let replay = Request {
        field: &field,
        demos: vec![],
        frame_id: "world".into(),
        space: formats::StateSpace::Cartesian,
        scene: None,
        settings,
        source,
    }
    .generate(&|| {})
    .unwrap();
    let points: usize = replay.rollouts.iter().map(|r| r.positions.len()).sum();
    println!(
        "generated {rollouts} rollouts, {points} points, in {:.2} s (not measured)",
        t.elapsed().as_secs_f64()
    );

    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("bench.rrd");
    let t = Instant::now();
    let viewer = Viewer::open(
        &Target::Rrd(rrd.clone()),
        Layout::Replay,
        &RecordingName::new("bench", "bench"),
        &[],
    )
    .unwrap();
    log_replay(viewer.stream(), &replay).unwrap();
    viewer.finish().unwrap();
    let secs = t.elapsed().as_secs_f64();
    let size = std::fs::metadata(&rrd).unwrap().len();
    println!(
        "logged {rollouts} rollouts x {steps} steps to .rrd in {secs:.2} s ({:.1} M points/s); file {:.1} MB ({:.2} bytes/point)",
        points as f64 / secs / 1e6,
        size as f64 / 1e6,
        size as f64 / points as f64
    );
}
