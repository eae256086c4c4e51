//! Evaluation speed of the vector field: f and f + Jacobian for h = 6, n = 3, single thread.
//! Target: at least 10 million evaluations of f per second (release build).

use learn::ContractingNet;
use model::warp::{Warp, WarpLayer};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let (n, h) = (3, 6);
    let p: Vec<f64> = (0..ContractingNet::param_count_for(n, h))
        .map(|i| ((i * 37 % 17) as f64 - 8.0) / 8.0)
        .collect();
    let net = ContractingNet::from_params(n, h, &p).expect("valid parameters");
    let count = 20_000_000u64;
    let mut z = [0.3, -0.2, 0.5];
    let mut f = [0.0; 3];
    let mut jac = [0.0; 9];
    for (label, with_jacobian) in [("f", false), ("f + Jacobian", true)] {
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            for i in 0..count {
                z[0] = (i & 1023) as f64 * 1e-3 - 0.5;
                if with_jacobian {
                    net.eval_with_jacobian(black_box(&z), &mut f, &mut jac);
                } else {
                    net.eval(black_box(&z), &mut f);
                }
                black_box(&f);
            }
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "{label}: {:.1} M evaluations/s (h = {h}, n = {n}, best of 3 runs of {count})",
            count as f64 / best / 1e6
        );
    }

    // The warped field f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0)) with the warp size docs/learning.md recommends
    // (4 layers of 8 units).
    let (layers, hidden) = (4, 8);
    let warp = Warp::new(
        n,
        (0..layers)
            .map(|k| WarpLayer {
                hidden,
                a: (0..hidden * n)
                    .map(|i| ((i * 13 + k * 7) % 11) as f64 / 5.0 - 1.0)
                    .collect(),
                c: (0..hidden)
                    .map(|i| ((i + k) % 5) as f64 / 4.0 - 0.5)
                    .collect(),
                v: (0..hidden * n)
                    .map(|i| ((i * 5 + k) % 9) as f64 / 80.0 - 0.05)
                    .collect(),
            })
            .collect(),
    )
    .expect("valid warp");
    let count = count / 4;
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        for i in 0..count {
            z[0] = (i & 1023) as f64 * 1e-3 - 0.5;
            warp.field(&net, black_box(&z), &mut f);
            black_box(&f);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "f warped ({layers} layers x {hidden} units): {:.1} M evaluations/s (h = {h}, n = {n}, best of 3 runs of {count})",
        count as f64 / best / 1e6
    );
}
