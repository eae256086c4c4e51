//! IK solves per second along a path (the replay workload: a rollout sampled at 100 Hz, warm-started point to
//! point), single thread. Criterion prints the throughput in elements (= IK solves) per second.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Point3;
use robot::baxter::{self, Side};
use robot::{ArmSolver, AxisTask, IkOptions};

/// 1 000 points of a 3-D loop through the left working box (about 1.3 mm apart, 10 ms apart).
fn path() -> (Vec<Point3<f64>>, Vec<f64>) {
    let c = Side::Left.working_box().center();
    let stamps: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
    let targets = stamps
        .iter()
        .map(|t| {
            let a = std::f64::consts::TAU * t / 10.0;
            Point3::new(
                c.x + 0.15 * a.cos(),
                c.y + 0.2 * a.sin(),
                c.z + 0.1 * (2.0 * a).sin(),
            )
        })
        .collect();
    (targets, stamps)
}

fn bench(c: &mut Criterion) {
    let urdf = baxter::bundled_urdf();
    let chain = baxter::arm_chain(&urdf, Side::Left).unwrap();
    let (targets, stamps) = path();
    let mut group = c.benchmark_group("ik_path");
    group.throughput(Throughput::Elements(targets.len() as u64));
    for (name, orientation) in [
        ("position", None),
        ("pointing_down", Some(AxisTask::pointing_down())),
    ] {
        let mut ik = ArmSolver::new(
            chain.clone(),
            IkOptions {
                orientation,
                ..IkOptions::default()
            },
        )
        .unwrap();
        // Start on the path, as replay does after solving the first point.
        let start = ik
            .solve_path(&targets[..1], &stamps[..1], &baxter::NEUTRAL)
            .unwrap()
            .positions[0]
            .clone();
        let check = ik.solve_path(&targets, &stamps, &start).unwrap();
        println!(
            "{name}: worst error {:.2e} m, {:.2} iterations per solve",
            check.report.worst_position_error,
            check.report.iterations as f64 / targets.len() as f64
        );
        group.bench_function(name, |b| {
            b.iter(|| ik.solve_path(&targets, &stamps, &start).unwrap())
        });
    }
    group.finish();
    let q = baxter::NEUTRAL;
    c.bench_function("fk_tip_pose", |b| {
        b.iter(|| chain.tip_pose(std::hint::black_box(&q)).unwrap())
    });
}

// criterion_group! defines `pub fn benches`, which cannot carry a doc comment.
#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, bench);
}
use group::benches;
criterion_main!(benches);
