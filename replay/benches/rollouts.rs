//! Benchmarks of the speed targets (numbers go into docs/replay.md):
//! - evaluations per second of a learned model (h = 6, n = 3) through replay's `GoalField` adapter,
//!   single thread (aim >= 10 M/s);
//! - 10 000 rollouts x 1 000 RK4 steps on all cores (aim < 5 s on 2 cores).
//!
//! The model is fitted here from a synthetic 3-D reaching data set, so the benchmark needs no files.

use criterion::{criterion_group, criterion_main, Criterion};
use replay::generate::{Certification, Plan, Provenance, Request, Settings};
use replay::integrate::{Method, StopRule};
use replay::starts::{Aabb, StartSpec};
use replay::{GoalField, Towards, VectorField};
use std::hint::black_box;
use std::time::Instant;

/// An h = 6, n = 3 model with fixed pseudo-random weights and a dominant -K z term (contracting in
/// practice; the benchmark measures speed, not the certificate).
fn model() -> learn::Model {
    let (n, h) = (3, 6);
    let wave = |k: usize, s: f64| ((k as f64 * 12.9898 + s).sin() * 43758.5453).fract();
    let k = vec![2.0, 0.1, 0.0, -0.1, 2.0, 0.1, 0.0, -0.1, 2.0];
    let w = (0..h * n).map(|i| 0.3 * wave(i, 1.0)).collect();
    let u_t = (0..h * n).map(|i| wave(i, 2.0)).collect();
    let b = (0..h).map(|i| 0.5 * wave(i, 3.0)).collect();
    let net = learn::ContractingNet::new(n, h, k, w, u_t, b).expect("valid network");
    learn::Model {
        format_version: learn::model::FORMAT_VERSION,
        dim: n,
        goal: vec![1.6, -0.2, 0.9],
        scale: 0.5,
        net,
        warp: None,
        warp_bounds: None,
        flow: None,
        flow_bounds: None,
        metric: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        rate: 0.1,
        certificate: None,
        settings: learn::FitSettings::default(),
        data: learn::training::DataOptions::default(),
        fit: learn::model::FitStats {
            stop: learn::StopReason::MaxIterations,
            objective: 0.0,
            unconstrained_objective: 0.0,
            certified_steps: 0,
            train_samples: 0,
            total_samples: 0,
            vrmse: 0.0,
            goal_spread: 0.0,
            lm_restarts: 0,
            selection: None,
        },
        provenance: learn::model::Provenance {
            tool_version: String::new(),
            demos_sha256: None,
            demos_used: Vec::new(),
            sources: Vec::new(),
            inputs: Vec::new(),
        },
        sample_period_s: 0.01,
    }
}

/// On-CPU time of the calling thread (Linux `/proc/thread-self/schedstat`), so that numbers stay
/// meaningful when other work shares the cores; `None` elsewhere.
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(text.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}

/// User + system CPU time of the whole process (`/proc/self/stat`, clock ticks of 10 ms).
fn process_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = text.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn evaluations(c: &mut Criterion) {
    let m = model();
    let goal = m.goal().to_vec();
    let mut out = [0.0; 3];
    c.bench_function("model velocity (h=6, n=3), one evaluation", |b| {
        let mut x = [0.1, 0.2, 0.3];
        b.iter(|| {
            m.eval_towards(black_box(&x), &goal, &mut out);
            x[0] += 1e-9;
            black_box(out)
        })
    });
    // A plain count over one second, printed for the docs.
    let field = Towards::new(&m, &goal);
    let n = 20_000_000u64;
    let start = Instant::now();
    let cpu0 = thread_cpu_s();
    let mut x = [0.1, 0.2, 0.3];
    for i in 0..n {
        field.eval(&x, &mut out);
        x[(i % 3) as usize] += 1e-12 * out[0];
    }
    let rate = n as f64 / start.elapsed().as_secs_f64();
    let cpu_rate = cpu0.zip(thread_cpu_s()).map(|(a, b)| n as f64 / (b - a));
    black_box(x);
    println!(
        "model evaluations: {:.1} M/s wall, {} (single thread)",
        rate / 1e6,
        cpu_rate
            .map(|r| format!("{:.1} M per CPU-second", r / 1e6))
            .unwrap_or_default()
    );
}

fn rollouts(_c: &mut Criterion) {
    let m = model();
    let goal = m.goal().to_vec();
    let mut b = Aabb {
        min: [0.0; 3],
        max: [0.0; 3],
    };
    for i in 0..3 {
        b.min[i] = goal[i] - 0.5;
        b.max[i] = goal[i] + 0.5;
    }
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
    };
    let request = Request {
        field: &m as &dyn GoalField,
        demos: Vec::new(),
        frame_id: "world".into(),
        scene: None,
        settings,
        provenance: Provenance {
            model_path: None,
            model_sha256: None,
            certification: Certification::Analytic {
                description: "benchmark model".into(),
            },
            lineage: serde_json::Value::Null,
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

criterion_group!(benches, evaluations, rollouts);
criterion_main!(benches);
