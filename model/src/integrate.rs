//! Integrating a [`VectorField`] from one start: fixed-step RK4 or adaptive Dormand–Prince 5(4),
//! stopping at a goal tolerance or a time limit, with scheduled perturbations and a [`StepGuard`]
//! that may refuse a step (obstacles) ([`integrate`]: what a replay runs); and the same RK4 step alone,
//! one state per step without a stop rule ([`rk4_steps`], [`fixed_steps`]: what scores a fit against
//! demonstrations sampled at that step).

use crate::field::{VectorField, MAX_DIM};
use serde::{Deserialize, Serialize};

type V = [f64; MAX_DIM];

/// How to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Method {
    /// Classic RK4 with a fixed step (seconds); steps are halved only when the guard refuses one.
    Rk4 {
        /// The step (seconds).
        step_s: f64,
    },
    /// Dormand–Prince 5(4) with error control; `max_step_s` also sets the first trial step.
    DormandPrince {
        /// Relative tolerance of the local error estimate.
        rtol: f64,
        /// Absolute tolerance of the local error estimate (world units).
        atol: f64,
        /// Largest step (seconds).
        max_step_s: f64,
    },
}

impl Method {
    /// The nominal step: RK4's step or DOPRI's largest step.
    pub fn nominal_step_s(&self) -> f64 {
        match *self {
            Method::Rk4 { step_s } => step_s,
            Method::DormandPrince { max_step_s, .. } => max_step_s,
        }
    }
}

/// When a rollout ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StopRule {
    /// A rollout has converged once `|x - goal| <= goal_tolerance` (world units).
    pub goal_tolerance: f64,
    /// Longest simulated time (seconds).
    pub time_limit_s: f64,
}

/// Decides whether a proposed step is acceptable (e.g. does not cross into an obstacle).
pub trait StepGuard: Sync {
    /// Whether the step from `from` to `to` may be taken.
    fn admissible(&self, from: &[f64], to: &[f64]) -> bool;
}

/// Accepts every step.
pub struct Unguarded;

impl StepGuard for Unguarded {
    fn admissible(&self, _: &[f64], _: &[f64]) -> bool {
        true
    }
}

/// A translation of the state applied right after the given number of accepted steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Kick {
    /// Number of accepted steps after which the state jumps.
    pub after_step: usize,
    /// The jump added to the state (world units, unused coordinates 0).
    pub delta: V,
}

/// Why a rollout ended; a rollouts file stores it in each row of its record, so the type is `cdsp-formats`'s.
pub use formats::rollouts_file::EndReason;

/// One integrated path: sample times from 0, positions (unused coordinates are 0), applied kicks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntegratedPath {
    /// Sample times in seconds from the start.
    pub times_s: Vec<f64>,
    /// State at each sample time.
    pub positions: Vec<V>,
    /// `(sample index after the kick, kick)` for every kick that happened before the end.
    pub kicks: Vec<(usize, Kick)>,
    /// Why the path ended.
    pub end: EndReason,
}

/// How many times a refused step is halved before the rollout is declared blocked.
const MAX_HALVINGS: u32 = 40;
/// Distances from the goal beyond this multiple of the start distance count as divergence.
const DIVERGENCE_FACTOR: f64 = 1e3;

fn dist(a: &V, b: &V, n: usize) -> f64 {
    (0..n).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn finite(x: &V) -> bool {
    x.iter().all(|v| v.is_finite())
}

/// Integrates `field` from `start` towards `goal` (used only for the stop rule).
pub fn integrate(
    field: &dyn VectorField,
    guard: &dyn StepGuard,
    method: &Method,
    stop: &StopRule,
    start: &[f64],
    goal: &[f64],
    kicks: &[Kick],
) -> IntegratedPath {
    let n = field.dim();
    let mut x: V = [0.0; MAX_DIM];
    x[..n].copy_from_slice(&start[..n]);
    let mut g: V = [0.0; MAX_DIM];
    g[..n].copy_from_slice(&goal[..n]);
    let bound = DIVERGENCE_FACTOR * (dist(&x, &g, n) + stop.goal_tolerance).max(1e-9);
    let expected = (stop.time_limit_s / method.nominal_step_s()).clamp(1.0, 1e6) as usize + 1;
    let mut path = IntegratedPath {
        times_s: Vec::with_capacity(expected.min(100_000)),
        positions: Vec::with_capacity(expected.min(100_000)),
        kicks: Vec::new(),
        end: EndReason::TimeLimit,
    };
    let mut t = 0.0;
    path.times_s.push(t);
    path.positions.push(x);
    if !finite(&x) {
        path.end = EndReason::Diverged;
        return path;
    }
    let mut stepper = Stepper::new(*method);
    let mut steps = 0usize;
    let mut pending: Vec<&Kick> = kicks.iter().collect();
    pending.sort_by_key(|k| k.after_step);
    let mut next_kick = 0;
    loop {
        if dist(&x, &g, n) <= stop.goal_tolerance {
            path.end = EndReason::Converged;
            break;
        }
        if t >= stop.time_limit_s * (1.0 - 1e-12) {
            path.end = EndReason::TimeLimit;
            break;
        }
        while next_kick < pending.len() && pending[next_kick].after_step <= steps {
            let kick = *pending[next_kick];
            next_kick += 1;
            if kick.after_step < steps {
                continue; // scheduled before a step that already passed (e.g. duplicate); never retroactive
            }
            for (xi, d) in x[..n].iter_mut().zip(&kick.delta) {
                *xi += d;
            }
            path.times_s.push(t);
            path.positions.push(x);
            path.kicks.push((path.positions.len() - 1, kick));
            stepper.invalidate();
        }
        match stepper.step(field, guard, &x, stop.time_limit_s - t) {
            Some((x_new, h)) => {
                if !finite(&x_new) || dist(&x_new, &g, n) > bound {
                    path.end = EndReason::Diverged;
                    break;
                }
                x = x_new;
                t += h;
                steps += 1;
                path.times_s.push(t);
                path.positions.push(x);
            }
            None => {
                path.end = if finite(&x) {
                    EndReason::Blocked
                } else {
                    EndReason::Diverged
                };
                break;
            }
        }
    }
    path
}

/// Per-rollout integrator state (step size memory, DOPRI's first-same-as-last stage).
struct Stepper {
    method: Method,
    h: f64,
    fsal: Option<V>,
}

fn eval(field: &dyn VectorField, x: &V) -> V {
    let n = field.dim();
    let mut out = [0.0; MAX_DIM];
    field.eval(&x[..n], &mut out[..n]);
    out
}

fn axpy(x: &V, terms: &[(f64, &V)], n: usize) -> V {
    let mut y = *x;
    for (c, k) in terms {
        for i in 0..n {
            y[i] += c * k[i];
        }
    }
    y
}

// Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, Solving ODEs I, Table 5.2).
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error weights: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

impl Stepper {
    fn new(method: Method) -> Self {
        Self {
            method,
            h: method.nominal_step_s(),
            fsal: None,
        }
    }

    fn invalidate(&mut self) {
        self.fsal = None;
    }

    /// One accepted step of at most `remaining` seconds: `(new state, step taken)`, or `None` when
    /// the guard refuses even the smallest step.
    fn step(
        &mut self,
        field: &dyn VectorField,
        guard: &dyn StepGuard,
        x: &V,
        remaining: f64,
    ) -> Option<(V, f64)> {
        let n = field.dim();
        let nominal = self.method.nominal_step_s();
        let floor = nominal * 0.5f64.powi(MAX_HALVINGS as i32);
        let mut h = self.h.min(nominal).min(remaining);
        let k1 = match self.fsal {
            Some(k) => k,
            None => eval(field, x),
        };
        loop {
            if h < floor.min(remaining) {
                return None;
            }
            match self.method {
                Method::Rk4 { .. } => {
                    let x_new = rk4(field, x, &k1, h);
                    if guard.admissible(&x[..n], &x_new[..n]) || !finite(&x_new) {
                        // After a refusal, grow back towards the nominal step.
                        self.h = (2.0 * h).min(nominal);
                        return Some((x_new, h));
                    }
                    h *= 0.5;
                }
                Method::DormandPrince {
                    rtol,
                    atol,
                    max_step_s,
                } => {
                    let (x_new, k7, err) = dopri5(field, x, &k1, h, rtol, atol);
                    if !err.is_finite() {
                        if !finite(&x_new) && h <= floor * 2.0 {
                            return Some((x_new, h));
                        }
                        h *= 0.25;
                        continue;
                    }
                    let factor = if err == 0.0 {
                        5.0
                    } else {
                        (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                    };
                    if err <= 1.0 && guard.admissible(&x[..n], &x_new[..n]) {
                        self.h = (h * factor).min(max_step_s);
                        self.fsal = Some(k7);
                        return Some((x_new, h));
                    }
                    h *= if err <= 1.0 { 0.5 } else { factor.min(0.9) };
                }
            }
        }
    }
}

/// Fixed-step RK4 and nothing else: `start` (its first `field.dim()` coordinates, the others 0) and the
/// states after 1, 2, 3, … steps of `step_s`, without end, each computed when it is asked for (a state that
/// is no longer finite stays in the sequence; the caller decides where to stop).
///
/// Unlike [`integrate`] there is no goal tolerance, divergence bound, guard or kick, and no last step cut
/// short to meet a time limit: item `k` is at exactly `k` steps, so a rollout from a demonstration's start
/// at the demonstration's sampling period has one state per sample of it. Each step is the step
/// [`integrate`] takes with [`Method::Rk4`] when nothing refuses it, bit for bit.
pub fn rk4_steps<'a>(
    field: &'a dyn VectorField,
    start: &[f64],
    step_s: f64,
) -> impl Iterator<Item = V> + 'a {
    let n = field.dim();
    let mut x: V = [0.0; MAX_DIM];
    x[..n].copy_from_slice(&start[..n]);
    std::iter::successors(Some(x), move |x| {
        Some(rk4(field, x, &eval(field, x), step_s))
    })
}

/// `start` and the states after each of `steps` fixed RK4 steps of `step_s` ([`rk4_steps`]): `steps + 1`
/// states, or fewer when one stops being finite (the path ends before it).
pub fn fixed_steps(field: &dyn VectorField, start: &[f64], step_s: f64, steps: usize) -> Vec<V> {
    let mut states = rk4_steps(field, start, step_s);
    let mut path = Vec::with_capacity(steps.min(1_000_000) + 1);
    path.extend(states.next());
    path.extend(states.take(steps).take_while(finite));
    path
}

/// One classical Runge–Kutta step of `h` from `x`, whose derivative is `k1`.
fn rk4(field: &dyn VectorField, x: &V, k1: &V, h: f64) -> V {
    let n = field.dim();
    let k2 = eval(field, &axpy(x, &[(h / 2.0, k1)], n));
    let k3 = eval(field, &axpy(x, &[(h / 2.0, &k2)], n));
    let k4 = eval(field, &axpy(x, &[(h, &k3)], n));
    axpy(
        x,
        &[
            (h / 6.0, k1),
            (h / 3.0, &k2),
            (h / 3.0, &k3),
            (h / 6.0, &k4),
        ],
        n,
    )
}

/// One Dormand–Prince 5(4) trial step of `h` from `x`, whose derivative is `k1`: the 5th-order state, its
/// derivative (the next step's first stage) and the RMS of the embedded error scaled by `atol + rtol |x|`.
fn dopri5(field: &dyn VectorField, x: &V, k1: &V, h: f64, rtol: f64, atol: f64) -> (V, V, f64) {
    let n = field.dim();
    let k2 = eval(field, &axpy(x, &[(h * A21, k1)], n));
    let k3 = eval(field, &axpy(x, &[(h * A31, k1), (h * A32, &k2)], n));
    let k4 = eval(
        field,
        &axpy(x, &[(h * A41, k1), (h * A42, &k2), (h * A43, &k3)], n),
    );
    let k5 = eval(
        field,
        &axpy(
            x,
            &[
                (h * A51, k1),
                (h * A52, &k2),
                (h * A53, &k3),
                (h * A54, &k4),
            ],
            n,
        ),
    );
    let k6 = eval(
        field,
        &axpy(
            x,
            &[
                (h * A61, k1),
                (h * A62, &k2),
                (h * A63, &k3),
                (h * A64, &k4),
                (h * A65, &k5),
            ],
            n,
        ),
    );
    let x_new = axpy(
        x,
        &[
            (h * B1, k1),
            (h * B3, &k3),
            (h * B4, &k4),
            (h * B5, &k5),
            (h * B6, &k6),
        ],
        n,
    );
    let k7 = eval(field, &x_new);
    let mut err2 = 0.0;
    for i in 0..n {
        let e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        let sc = atol + rtol * x[i].abs().max(x_new[i].abs());
        err2 += (e / sc).powi(2);
    }
    (x_new, k7, (err2 / n as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::LinearField;

    fn stop(tol: f64, t: f64) -> StopRule {
        StopRule {
            goal_tolerance: tol,
            time_limit_s: t,
        }
    }

    #[test]
    fn rk4_matches_the_exponential_solution() {
        let f = LinearField::isotropic(2, 1.0, &[0.0, 0.0]);
        let p = integrate(
            &f,
            &Unguarded,
            &Method::Rk4 { step_s: 0.01 },
            &stop(0.0, 1.0),
            &[1.0, 2.0],
            &[0.0, 0.0],
            &[],
        );
        assert_eq!(p.end, EndReason::TimeLimit);
        assert_eq!(p.positions.len(), 101);
        let last = p.positions.last().unwrap();
        let e = (-1.0f64).exp();
        assert!(
            (last[0] - e).abs() < 1e-9 && (last[1] - 2.0 * e).abs() < 1e-9,
            "{last:?}"
        );
        assert!((p.times_s.last().unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fixed_steps_are_the_steps_integrate_takes() {
        // A rotating, contracting field; a step that is exact in binary, so that integrate's clock reaches the
        // time limit without a shortened last step.
        let f = LinearField::new(2, &[0.5, -3.0, 3.0, 0.5], &[0.1, -0.2]);
        let p = integrate(
            &f,
            &Unguarded,
            &Method::Rk4 { step_s: 0.125 },
            &stop(0.0, 4.0),
            &[1.0, 0.5],
            &[0.1, -0.2],
            &[],
        );
        assert_eq!(p.positions.len(), 33);
        assert_eq!(fixed_steps(&f, &[1.0, 0.5], 0.125, 32), p.positions);
        let lazily: Vec<V> = rk4_steps(&f, &[1.0, 0.5], 0.125).take(33).collect();
        assert_eq!(lazily, p.positions);
    }

    #[test]
    fn fixed_steps_end_before_the_first_state_that_is_not_finite() {
        // x_dot = x with a step of 100 s: each step multiplies by about 4.6e6, past f64::MAX in 48 steps.
        let f = LinearField::isotropic(1, -1.0, &[0.0]);
        let path = fixed_steps(&f, &[1.0], 100.0, 1000);
        assert!(path.len() > 10 && path.len() < 100, "{}", path.len());
        assert!(path.iter().all(finite));
        let next = rk4_steps(&f, &[1.0], 100.0).nth(path.len()).unwrap();
        assert!(!finite(&next));
    }

    #[test]
    fn dormand_prince_meets_its_tolerance_with_few_steps() {
        // A rotating, contracting field: x_dot = -(x - g) + rotation.
        let f = LinearField::new(2, &[0.5, -3.0, 3.0, 0.5], &[0.0, 0.0]);
        let m = Method::DormandPrince {
            rtol: 1e-8,
            atol: 1e-10,
            max_step_s: 0.5,
        };
        let p = integrate(
            &f,
            &Unguarded,
            &m,
            &stop(0.0, 2.0),
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[],
        );
        let t = *p.times_s.last().unwrap();
        assert!((t - 2.0).abs() < 1e-12);
        let (c, s, r) = ((3.0 * t).cos(), (3.0 * t).sin(), (-0.5 * t).exp());
        let last = p.positions.last().unwrap();
        // x(t) = e^{-0.5t} [cos 3t, -sin 3t] for A = [[0.5,-3],[3,0.5]] with x_dot = -A x.
        assert!(
            (last[0] - r * c).abs() < 1e-6 && (last[1] + r * s).abs() < 1e-6,
            "{last:?} vs {} {}",
            r * c,
            -r * s
        );
        assert!(p.positions.len() < 200, "{} steps", p.positions.len());
    }

    #[test]
    fn stops_at_the_goal_tolerance_and_applies_kicks() {
        // 3-D and the largest dimension: the state arrays hold any n up to MAX_DIM.
        for n in [3, MAX_DIM] {
            let f = LinearField::isotropic(n, 2.0, &vec![0.0; n]);
            let mut delta = [0.0; MAX_DIM];
            delta[n - 1] = 0.5;
            let kick = Kick {
                after_step: 5,
                delta,
            };
            let mut start = vec![0.0; n];
            start[n - 1] = 1.0;
            let p = integrate(
                &f,
                &Unguarded,
                &Method::Rk4 { step_s: 0.05 },
                &stop(1e-3, 60.0),
                &start,
                &vec![0.0; n],
                &[kick],
            );
            assert_eq!(p.end, EndReason::Converged);
            assert_eq!(p.kicks.len(), 1);
            let (i, _) = p.kicks[0];
            assert_eq!(i, 6);
            assert!((p.positions[i][n - 1] - p.positions[i - 1][n - 1] - 0.5).abs() < 1e-12);
            assert_eq!(p.times_s[i], p.times_s[i - 1]);
            assert!(p
                .positions
                .iter()
                .all(|x| x[..n - 1].iter().all(|&v| v == 0.0)));
        }
    }

    #[test]
    fn a_divergent_field_is_reported_not_hidden() {
        let f = LinearField::isotropic(2, -1.0, &[0.0, 0.0]);
        let p = integrate(
            &f,
            &Unguarded,
            &Method::Rk4 { step_s: 0.1 },
            &stop(1e-3, 1e3),
            &[0.1, 0.0],
            &[0.0, 0.0],
            &[],
        );
        assert_eq!(p.end, EndReason::Diverged);
    }

    struct Wall;
    impl StepGuard for Wall {
        fn admissible(&self, _: &[f64], to: &[f64]) -> bool {
            to[0] > 0.5
        }
    }

    #[test]
    fn a_refusing_guard_blocks_instead_of_crossing() {
        let f = LinearField::isotropic(2, 1.0, &[0.0, 0.0]);
        let p = integrate(
            &f,
            &Wall,
            &Method::Rk4 { step_s: 0.1 },
            &stop(1e-3, 100.0),
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[],
        );
        assert_eq!(p.end, EndReason::Blocked);
        assert!(p.positions.iter().all(|x| x[0] > 0.5));
    }
}
