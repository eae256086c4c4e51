//! Accuracy measures of the field (docs/learning.md, "Evaluation"), on every sample of the given demonstrations:
//! - **vRMSE**: RMS of |v_j − f(x_j)| over all samples (world units per second);
//! - **SEA** (2-D): the rollout from a demo's start sampled at the demo's own (mean) time step; the sum
//!   over t of the area of the quadrilateral (x_t, x_t+1, x̂_t+1, x̂_t), computed as the two triangles
//!   (x_t, x_t+1, x̂_t+1) and (x_t, x̂_t+1, x̂_t) so that twisted quadrilaterals do not cancel;
//! - **DTWD**: dynamic time warping distance (Euclidean point cost) between that rollout and the demo,
//!   divided by the number of demo points;
//! - **final distance**: distance to the goal after integrating from the demo's start for the time limit;
//! - **convergence**: share of starts on a grid over the demos' bounding box (with the goal) enlarged by
//!   `enlarge` about its centre that end within `tolerance` of the goal within the time limit.

use formats::Demonstration;
use model::field::Towards;
use model::file::Model;
use model::integrate::{fixed_steps, rk4_steps};
use serde::{Deserialize, Serialize};

/// How [`evaluate`] scores a model: the convergence grid, the goal tolerance, the time limit and DTWD's stride.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalOptions {
    /// Grid points per axis (raised to the dimension).
    pub grid_per_axis: usize,
    /// Enlargement of the bounding box (2 = twice as wide in each axis).
    pub enlarge: f64,
    /// Goal tolerance as a fraction of the model's scale s.
    pub tolerance_rel: f64,
    /// Time limit as a multiple of the longest demonstration's duration.
    pub time_factor: f64,
    /// DTWD compares every `dtw_stride`-th sample of the demonstration and of the rollout (1: all; the
    /// LASA benchmark uses 10).
    #[serde(default = "one")]
    pub dtw_stride: usize,
}

fn one() -> usize {
    1
}

impl EvalOptions {
    /// The defaults for `dim`-D models: a 20×20 grid in 2-D (8×8×8 in 3-D, 3ⁿ beyond), the box enlarged twice, goal
    /// tolerance 1 % of the scale, 10× the longest demonstration's duration, DTWD on every sample.
    pub fn for_dim(dim: usize) -> Self {
        EvalOptions {
            // 3ⁿ in n ≥ 4 (2 187 starts in 7-D): the corners, edge midpoints and centre of the box.
            grid_per_axis: match dim {
                2 => 20,
                3 => 8,
                _ => 3,
            },
            enlarge: 2.0,
            tolerance_rel: 0.01,
            time_factor: 10.0,
            dtw_stride: 1,
        }
    }
}

/// The scores of one demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoScore {
    /// The demonstration's label (its index in the demos file, as given to [`evaluate`]).
    pub demo: usize,
    /// Velocity RMSE over its samples (world units per second).
    pub vrmse: f64,
    /// Swept error area of the rollout from its start (2-D only; world units²).
    pub sea: Option<f64>,
    /// DTW distance between it and that rollout, per demonstration point (world units).
    pub dtwd: f64,
    /// Distance from the goal of the rollout from its start after the time limit, or when it first comes within
    /// the tolerance (world units; infinite if the rollout diverges).
    pub final_distance: f64,
    /// Time the rollout from the demonstration's start takes to come within 2 % of its start distance
    /// from the goal, divided by the time the demonstration takes (none if either never does within the
    /// time limit).
    #[serde(default)]
    pub time_to_goal_ratio: Option<f64>,
}

/// The scores of a model on a set of demonstrations (`docs/learning.md`, "Evaluation").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Velocity RMSE over every sample of every demonstration (world units per second).
    pub vrmse: f64,
    /// Swept error area, mean over demonstrations (2-D only).
    pub sea: Option<f64>,
    /// DTW distance, mean over demonstrations.
    pub dtwd: f64,
    /// The largest [`DemoScore::final_distance`].
    pub max_final_distance: f64,
    /// Starts on the convergence grid.
    pub grid_starts: usize,
    /// Grid starts that ended within `tolerance` of the goal within the time limit.
    pub converged_starts: usize,
    /// `converged_starts / grid_starts`.
    pub convergence: f64,
    /// The goal tolerance used (world units): `tolerance_rel` times the model's scale.
    pub tolerance: f64,
    /// The time limit of every rollout, in seconds.
    pub time_limit_s: f64,
    /// The scores of each demonstration, in the order given.
    pub per_demo: Vec<DemoScore>,
    /// The options it was scored with.
    pub options: EvalOptions,
}

fn coords(v: &formats::Point, dim: usize) -> Vec<f64> {
    v.as_slice()[..dim].to_vec()
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The rollout of `model` (towards its own goal) from `start` by `steps` fixed RK4 steps of `dt`, the way
/// the scores compare it with a demonstration sampled every `dt`: `steps + 1` states, fewer when it leaves
/// the finite numbers (world units, `model.dim()` coordinates each).
pub fn rollout(model: &Model, start: &[f64], dt: f64, steps: usize) -> Vec<Vec<f64>> {
    let n = model.dim();
    fixed_steps(&Towards::new(model, model.goal()), start, dt, steps)
        .iter()
        .map(|x| x[..n].to_vec())
        .collect()
}

/// Distance from the goal of the rollout from `start` by RK4 steps of `dt` once it comes within
/// `tolerance`, or after the first step that reaches `max_time`; infinite if it leaves the finite numbers.
fn distance_after(model: &Model, start: &[f64], dt: f64, max_time: f64, tolerance: f64) -> f64 {
    let n = model.dim();
    let goal = model.goal();
    let field = Towards::new(model, goal);
    let steps = (max_time / dt).ceil() as usize;
    let mut d = f64::INFINITY;
    for x in rk4_steps(&field, start, dt).take(steps + 1) {
        d = dist(&x[..n], goal);
        if d <= tolerance || !d.is_finite() {
            break;
        }
    }
    if d.is_finite() {
        d
    } else {
        f64::INFINITY
    }
}

fn triangle(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs()
}

/// Swept error area between a demonstration and a rollout of the same length (2-D).
pub fn swept_error_area(demo: &[Vec<f64>], rollout: &[Vec<f64>]) -> f64 {
    if rollout.len() < demo.len() {
        return f64::INFINITY;
    }
    (0..demo.len().saturating_sub(1))
        .map(|t| {
            triangle(&demo[t], &demo[t + 1], &rollout[t + 1])
                + triangle(&demo[t], &rollout[t + 1], &rollout[t])
        })
        .sum()
}

/// The first index of `path` within `fraction` of its start's distance from `goal`.
pub fn reach_index(path: &[Vec<f64>], goal: &[f64], fraction: f64) -> Option<usize> {
    let d0 = dist(path.first()?, goal);
    path.iter().position(|p| dist(p, goal) <= fraction * d0)
}

/// [`dtw_distance`] on every `stride`-th point of both.
pub fn dtw_distance_every(a: &[Vec<f64>], b: &[Vec<f64>], stride: usize) -> f64 {
    let pick = |v: &[Vec<f64>]| v.iter().step_by(stride.max(1)).cloned().collect::<Vec<_>>();
    dtw_distance(&pick(a), &pick(b))
}

/// Classic DTW with Euclidean point cost, divided by the number of points of `a`.
pub fn dtw_distance(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    let mut prev = vec![f64::INFINITY; b.len() + 1];
    let mut cur = vec![f64::INFINITY; b.len() + 1];
    prev[0] = 0.0;
    for x in a {
        cur[0] = f64::INFINITY;
        for (j, y) in b.iter().enumerate() {
            cur[j + 1] = dist(x, y) + prev[j].min(prev[j + 1]).min(cur[j]);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()] / a.len() as f64
}

fn velocity_sse(model: &Model, demo: &Demonstration) -> f64 {
    let n = model.dim();
    let mut v = vec![0.0; n];
    let mut sse = 0.0;
    for (p, vel) in demo.positions.iter().zip(&demo.velocities) {
        model.velocity(&coords(p, n), model.goal(), &mut v);
        sse += coords(vel, n)
            .iter()
            .zip(&v)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>();
    }
    sse
}

/// Velocity RMSE over every sample of `demos`, world units per second.
pub fn vrmse(model: &Model, demos: &[Demonstration]) -> f64 {
    let sse: f64 = demos.iter().map(|d| velocity_sse(model, d)).sum();
    let count: usize = demos.iter().map(|d| d.len()).sum();
    (sse / count.max(1) as f64).sqrt()
}

/// Scores `model` on `demos` (their indices in `labels`).
pub fn evaluate(
    model: &Model,
    demos: &[Demonstration],
    labels: &[usize],
    opts: &EvalOptions,
) -> Evaluation {
    let n = model.dim();
    let goal = model.goal().to_vec();
    let tolerance = opts.tolerance_rel * model.scale;
    let longest = demos.iter().map(|d| d.duration_s()).fold(0.0, f64::max);
    let time_limit_s = opts.time_factor * longest.max(model.sample_period_s());
    let (mut sse_all, mut count_all) = (0.0, 0usize);
    let mut per_demo = Vec::new();
    for (k, demo) in demos.iter().enumerate() {
        let sse = velocity_sse(model, demo);
        sse_all += sse;
        count_all += demo.len();
        let path: Vec<Vec<f64>> = demo.positions.iter().map(|p| coords(p, n)).collect();
        let dt = demo.mean_period_s().max(1e-6);
        // One rollout serves both: the demonstration's length for SEA and DTWD, the time limit for the
        // time to the goal.
        let long = ((time_limit_s / dt).ceil() as usize).max(path.len() - 1);
        let extended = rollout(model, &path[0], dt, long);
        let rollout = &extended[..extended.len().min(path.len())];
        let time_to_goal_ratio = reach_index(&path, &goal, 0.02)
            .filter(|&i| i > 0)
            .zip(reach_index(&extended, &goal, 0.02))
            .map(|(demo_i, roll_i)| roll_i as f64 / demo_i as f64);
        per_demo.push(DemoScore {
            demo: labels.get(k).copied().unwrap_or(k),
            vrmse: (sse / demo.len().max(1) as f64).sqrt(),
            sea: (n == 2).then(|| swept_error_area(&path, rollout)),
            dtwd: dtw_distance_every(&path, rollout, opts.dtw_stride),
            time_to_goal_ratio,
            final_distance: distance_after(
                model,
                &path[0],
                model.sample_period_s().max(dt),
                time_limit_s,
                tolerance,
            ),
        });
    }

    // The grid over the enlarged bounding box of the demonstrations and the goal.
    let mut lo = goal.clone();
    let mut hi = goal.clone();
    for p in demos.iter().flat_map(|d| d.positions.iter()) {
        for c in 0..n {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let g = opts.grid_per_axis.max(2);
    let axis = |c: usize, i: usize| {
        let centre = 0.5 * (lo[c] + hi[c]);
        let half = (0.5 * (hi[c] - lo[c])).max(0.05 * model.scale) * opts.enlarge;
        centre - half + 2.0 * half * i as f64 / (g - 1) as f64
    };
    let total = g.pow(n as u32);
    let dt = model.sample_period_s().max(1e-6);
    let mut converged = 0;
    for idx in 0..total {
        let mut rest = idx;
        let start: Vec<f64> = (0..n)
            .map(|c| {
                let i = rest % g;
                rest /= g;
                axis(c, i)
            })
            .collect();
        if distance_after(model, &start, dt, time_limit_s, tolerance) <= tolerance {
            converged += 1;
        }
    }
    let mean = |f: &dyn Fn(&DemoScore) -> f64| {
        per_demo.iter().map(f).sum::<f64>() / per_demo.len().max(1) as f64
    };
    Evaluation {
        vrmse: (sse_all / count_all.max(1) as f64).sqrt(),
        sea: (n == 2).then(|| mean(&|d| d.sea.unwrap_or(f64::INFINITY))),
        dtwd: mean(&|d| d.dtwd),
        max_final_distance: per_demo
            .iter()
            .map(|d| d.final_distance)
            .fold(0.0, f64::max),
        grid_starts: total,
        converged_starts: converged,
        convergence: converged as f64 / total as f64,
        tolerance,
        time_limit_s,
        per_demo,
        options: opts.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dtw_and_sea_on_known_cases() {
        let a: Vec<Vec<f64>> = (0..5).map(|i| vec![i as f64, 0.0]).collect();
        assert_eq!(dtw_distance(&a, &a), 0.0);
        let b: Vec<Vec<f64>> = (0..5).map(|i| vec![i as f64, 1.0]).collect();
        // Each point is matched to the parallel one at distance 1.
        assert!((dtw_distance(&a, &b) - 1.0).abs() < 1e-12);
        // Two parallel lines 1 apart over a length 4: area 4.
        assert!((swept_error_area(&a, &b) - 4.0).abs() < 1e-12);
        // A time-shifted copy warps to (almost) zero distance.
        let c: Vec<Vec<f64>> = [0, 0, 1, 2, 3, 4]
            .iter()
            .map(|&i| vec![i as f64, 0.0])
            .collect();
        assert_eq!(dtw_distance(&a, &c), 0.0);
    }
}
