//! Evaluation speed of the default model's field `f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0))` (a ridge-shear flow in
//! front of a linear contracting field), one thread, in 7-D (a 7-DoF arm's joint space) with 8, 12 and 16
//! layers of 16 spline pieces, and in 2-D and 3-D for comparison.
//! Target: at least 1 million evaluations per second in 7-D (release build).
//!
//! On a machine that other work shares, wall-clock time understates the speed; the bench also prints the
//! rate per second of this thread's time on a core (Linux: `/proc/thread-self/schedstat`).

use model::flow::ShearFlow;
use model::spline::Knots;
use model::ContractingNet;
use std::hint::black_box;
use std::time::Instant;

/// A flow on the default directions with wavy profiles of moderate slope.
fn flow(n: usize, layers: usize, segments: usize) -> ShearFlow {
    ShearFlow::on_default_directions(n, layers, Knots::symmetric(1.3, segments), |k, j, i| {
        0.05 * ((i * 7 + k * 3 + j * 5) as f64 * 0.9).sin()
    })
    .expect("valid flow")
}

/// `g(y) = −K y` with a diagonally dominant K.
fn latent(n: usize) -> ContractingNet {
    let k = (0..n * n)
        .map(|i| match (i / n, i % n) {
            (r, c) if r == c => 1.0 + 0.1 * r as f64,
            (r, c) if c == r + 1 => 0.3,
            (r, c) if r == c + 1 => -0.2,
            _ => 0.0,
        })
        .collect();
    ContractingNet::linear(n, k).expect("valid K")
}

/// Nanoseconds this thread has run on a core, where Linux reports it.
fn cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

fn main() {
    let count = 2_000_000usize;
    for (n, layers) in [(2, 12), (3, 8), (7, 8), (7, 12), (7, 16)] {
        let (flow, g) = (flow(n, layers, 16), latent(n));
        // 1024 points spread over the data's ball (scaled units), visited in turn.
        let points: Vec<[f64; 8]> = (0..1024)
            .map(|i| {
                let mut p = [0.0; 8];
                for (c, x) in p.iter_mut().enumerate().take(n) {
                    *x = (((i * (2 * c + 3) + 7 * c) % 97) as f64 / 48.0 - 1.0) * 0.9;
                }
                p
            })
            .collect();
        let mut f = [0.0; 8];
        let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            let (t, cpu) = (Instant::now(), cpu_ns());
            for i in 0..count {
                flow.field(&g, black_box(&points[i & 1023][..n]), &mut f[..n]);
                black_box(&f);
            }
            best = best.min(t.elapsed().as_secs_f64());
            if let (Some(a), Some(b)) = (cpu, cpu_ns()) {
                best_cpu = best_cpu.min((b - a) as f64 * 1e-9);
            }
        }
        let on_core = if best_cpu.is_finite() {
            format!(
                ", {:.2} M/s of time on a core",
                count as f64 / best_cpu / 1e6
            )
        } else {
            String::new()
        };
        println!(
            "flow field, n = {n}, {layers} layers x 16 pieces: {:.2} M evaluations/s ({:.0} ns each{on_core}; best of 3 runs of {count})",
            count as f64 / best / 1e6,
            best / count as f64 * 1e9
        );
    }
}
