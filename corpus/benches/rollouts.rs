//! Benchmarks of the speed targets (numbers go into docs/replay.md):
//! - evaluations per second of the default model (the certified flow fitted to the bundled sample) and of
//!   the paper's network on the same data, through replay's `GoalField` adapter, single thread (aim
//!   >= 5 M/s for the default);
//! - 10 000 rollouts x 1 000 RK4 steps on all cores (aim < 5 s on 2 cores).
//!
//! The models are fitted here from the bundled sample (`sample_logs/kinect_reach.bag`).

use criterion::{criterion_group, criterion_main, Criterion};
use model::integrate::{Method, StopRule};
use replay::generate::{FieldSource, Plan, Request, Settings};
use replay::starts::{Aabb, StartSpec};
use replay::Certification;
use replay::{GoalField, Towards, VectorField};
use std::hint::black_box;
use std::time::Instant;

/// The default model (`cdsp-learn` without options: the certified flow chosen on held-out demonstrations)
/// fitted to the bundled sample's reaches, and the paper's network on the same data.
fn models() -> [(&'static str, model::Model); 2] {
    let bag =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample_logs/kinect_reach.bag");
    let recording = ingest::sources::open(&bag, &Default::default()).expect("sample bag reads");
    let outcome = ingest::run_pipeline(&recording, &ingest::Settings::defaults_for(3))
        .expect("the sample has reaches");
    let set = formats::DemoSet {
        demos: outcome.demos,
        record: testkit::placeholder_ingest_record("right_hand", "openni_depth_frame", 3),
        file_sha256: None,
    };
    let fit = |settings: &learn::FitSettings| {
        learn::pipeline::learn_model(
            &set,
            &Default::default(),
            settings,
            learn::Cancel::never(),
            &mut |_| {},
        )
        .expect("the sample fits")
        .model
    };
    let paper = learn::FitSettings {
        family: learn::fit::Family::Network,
        ..learn::FitSettings::default()
    };
    [
        ("default flow", fit(&learn::FitSettings::default())),
        ("paper network h = 6", fit(&paper)),
    ]
}

/// User + system CPU time of the whole process (`/proc/self/stat`, clock ticks of 10 ms).
fn process_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = text.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn evaluations(c: &mut Criterion) {
    for (label, m) in models() {
        let goal = m.goal().to_vec();
        let start_x: Vec<f64> = goal.iter().map(|g| g + 0.2).collect();
        let mut out = [0.0; 3];
        c.bench_function(
            &format!("model velocity ({label}, n = 3), one evaluation"),
            |b| {
                let mut x = start_x.clone();
                b.iter(|| {
                    m.eval_towards(black_box(&x), &goal, &mut out);
                    x[0] += 1e-9;
                    black_box(out)
                })
            },
        );
        // A plain count, printed for the docs: each evaluation depends on the last (as in a rollout).
        let field = Towards::new(&m, &goal);
        let n = 10_000_000u64;
        let start = Instant::now();
        // On-CPU time of this thread, so that the rate stays meaningful when other work shares the cores.
        let cpu0 = testkit::thread_cpu_s();
        let mut x = start_x.clone();
        for i in 0..n {
            field.eval(&x, &mut out);
            x[(i % 3) as usize] += 1e-12 * out[0];
        }
        let rate = n as f64 / start.elapsed().as_secs_f64();
        let cpu_rate = Some(n as f64 / (testkit::thread_cpu_s() - cpu0)).filter(|r| r.is_finite());
        black_box(x);
        println!(
            "model evaluations ({label}): {:.1} M/s wall, {} (single thread)",
            rate / 1e6,
            cpu_rate
                .map(|r| format!("{:.1} M per CPU-second", r / 1e6))
                .unwrap_or_default()
        );
    }
}

fn rollouts(_c: &mut Criterion) {
    let [(_, m), _] = models();
    let goal = m.goal();
    let b = Aabb {
        min: std::array::from_fn(|i| goal[i] - 0.5),
        max: std::array::from_fn(|i| goal[i] + 0.5),
    };
    let settings = Settings {
        plan: Plan::Starts {
            starts: StartSpec::Random { count: 10_000 },
            goal: None,
        },
        method: Method::Rk4 { step_s: 0.01 },
        // No goal stop: every rollout takes exactly 1 000 steps.
        stop: StopRule {
            goal_tolerance: 0.0,
            time_limit_s: 10.0,
        },
        seed: 1,
        perturbations: Vec::new(),
        workspace: None,
        start_box: Some(b),
        start_margin: 0.0,
        speed_limits: None,
    };
    let request = Request {
        field: &m as &dyn GoalField,
        demos: Vec::new(),
        frame_id: "world".into(),
        space: formats::StateSpace::Cartesian,
        scene: None,
        settings,
        source: FieldSource {
            model_path: None,
            model_sha256: None,
            certification: Certification::Analytic {
                description: "benchmark model".into(),
            },
            lineage: None,
        },
    };
    let start = Instant::now();
    let cpu0 = process_cpu_s();
    let replay = request.generate(&|| {}).unwrap();
    let secs = start.elapsed().as_secs_f64();
    let cpu = cpu0.zip(process_cpu_s()).map(|(a, b)| b - a);
    let steps: usize = replay.rollouts.iter().map(|r| r.positions.len() - 1).sum();
    println!(
        "10 000 rollouts x {} RK4 steps: {secs:.2} s on {} threads ({:.0} rollouts/s, {:.1} M steps/s)",
        steps / replay.rollouts.len(),
        rayon::current_num_threads(),
        replay.rollouts.len() as f64 / secs,
        steps as f64 / secs / 1e6
    );
    if let Some(cpu) = cpu {
        println!(
            "  CPU time {cpu:.2} s in all threads (= {:.2} s on 2 otherwise idle cores)",
            cpu / 2.0
        );
    }
}

// criterion_group! defines `pub fn benches`, which cannot carry a doc comment.
#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, evaluations, rollouts);
}
use group::benches;
criterion_main!(benches);
