//! A minimal fixed-step RK4 integrator, for evaluation only (SEA, DTWD, convergence). `replay` has its own
//! integrators with obstacles, perturbations and adaptive steps; this one exists so that `learn` can score
//! its models without depending on `replay` (which depends on `learn`).

use model::file::Model;

/// Integrates `ẋ = f(x)` from `start` with step `dt` for `steps` steps; returns `steps + 1` states
/// (world units, length `dim` each). Stops early (returning fewer states) if the state becomes non-finite.
pub fn rk4(model: &Model, start: &[f64], dt: f64, steps: usize) -> Vec<Vec<f64>> {
    let goal = model.goal().to_vec();
    rk4_with(&|x, out| model.velocity(x, &goal, out), start, dt, steps)
}

/// [`rk4`] for any field `f(x, out)`.
pub fn rk4_with(
    field: &dyn Fn(&[f64], &mut [f64]),
    start: &[f64],
    dt: f64,
    steps: usize,
) -> Vec<Vec<f64>> {
    let n = start.len();
    let mut x = start.to_vec();
    let mut out = Vec::with_capacity(steps + 1);
    out.push(x.clone());
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    for _ in 0..steps {
        step(
            field,
            &mut x,
            dt,
            [&mut k1, &mut k2, &mut k3, &mut k4],
            &mut tmp,
        );
        if x.iter().any(|v| !v.is_finite()) {
            break;
        }
        out.push(x.clone());
    }
    out
}

fn step(
    field: &dyn Fn(&[f64], &mut [f64]),
    x: &mut [f64],
    dt: f64,
    k: [&mut Vec<f64>; 4],
    tmp: &mut [f64],
) {
    let [k1, k2, k3, k4] = k;
    let n = x.len();
    field(x, k1);
    for i in 0..n {
        tmp[i] = x[i] + 0.5 * dt * k1[i];
    }
    field(tmp, k2);
    for i in 0..n {
        tmp[i] = x[i] + 0.5 * dt * k2[i];
    }
    field(tmp, k3);
    for i in 0..n {
        tmp[i] = x[i] + dt * k3[i];
    }
    field(tmp, k4);
    for i in 0..n {
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// Integrates until within `tolerance` of the goal or `max_time` passes; returns the final distance.
pub fn distance_after(model: &Model, start: &[f64], dt: f64, max_time: f64, tolerance: f64) -> f64 {
    let n = model.dim();
    let goal = model.goal().to_vec();
    let mut x = start.to_vec();
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let dist = |x: &[f64]| {
        x.iter()
            .zip(&goal)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    };
    let steps = (max_time / dt).ceil() as usize;
    let field = |x: &[f64], out: &mut [f64]| model.velocity(x, &goal, out);
    for _ in 0..steps {
        let d = dist(&x);
        if d <= tolerance || !d.is_finite() {
            return if d.is_finite() { d } else { f64::INFINITY };
        }
        step(
            &field,
            &mut x,
            dt,
            [&mut k1, &mut k2, &mut k3, &mut k4],
            &mut tmp,
        );
    }
    let d = dist(&x);
    if d.is_finite() {
        d
    } else {
        f64::INFINITY
    }
}
