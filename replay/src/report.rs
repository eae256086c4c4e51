//! Per-rollout reports and the summary table: converged, minimum clearance, penetration, time to goal,
//! path length, stuck — computed from the generated samples, so every sink reports the same numbers.

use crate::obstacles::{clearance, Obstacle};
/// What happened to one rollout: a row of the rollouts file's table, so the type is `cdsp-formats`'s.
pub use formats::rollouts_file::RolloutReport;
use model::field::MAX_DIM;
use model::integrate::EndReason;
use serde::{Deserialize, Serialize};

fn dist(a: &[f64; MAX_DIM], b: &[f64; MAX_DIM]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Computes the report of a path (times relative to the rollout's start).
pub fn assess(
    times_s: &[f64],
    positions: &[[f64; MAX_DIM]],
    end: EndReason,
    goal: &[f64; MAX_DIM],
    tolerance: f64,
    obstacles: &[Obstacle],
) -> RolloutReport {
    let last = positions.last().copied().unwrap_or(*goal);
    let final_error = dist(&last, goal);
    let time_to_goal_s = positions
        .iter()
        .zip(times_s)
        .find(|(p, _)| dist(p, goal) <= tolerance)
        .map(|(_, &t)| t);
    let path_length = positions.windows(2).map(|w| dist(&w[0], &w[1])).sum();
    let min_clearance = (!obstacles.is_empty()).then(|| {
        positions
            .iter()
            .map(|p| clearance(obstacles, p))
            .fold(f64::INFINITY, f64::min)
    });
    let converged = end == EndReason::Converged;
    let stuck = !converged
        && match end {
            EndReason::Blocked => true,
            EndReason::TimeLimit => {
                let t_end = times_s.last().copied().unwrap_or(0.0);
                let from = times_s.iter().position(|&t| t >= 0.9 * t_end).unwrap_or(0);
                dist(&positions[from], &last) < tolerance
            }
            _ => false,
        };
    RolloutReport {
        end,
        converged,
        final_error,
        time_to_goal_s,
        path_length,
        min_clearance,
        penetrated: min_clearance.is_some_and(|c| c < 0.0),
        stuck,
        samples: positions.len(),
    }
}

/// Totals over all rollouts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of rollouts.
    pub rollouts: usize,
    /// Rollouts that converged.
    pub converged: usize,
    /// `converged / rollouts` (0 without rollouts).
    pub converged_share: f64,
    /// Rollouts with a sample inside an obstacle.
    pub penetrating: usize,
    /// Rollouts reported stuck.
    pub stuck: usize,
    /// Rollouts whose integration diverged.
    pub diverged: usize,
    /// Rollouts stopped by the time limit.
    pub time_limit: usize,
    /// Smallest clearance over all rollouts (`None` without obstacles).
    pub min_clearance: Option<f64>,
    /// Mean time to goal of the converged rollouts, in seconds (`None` if none converged).
    pub mean_time_to_goal_s: Option<f64>,
    /// Longest time to goal of the converged rollouts, in seconds (`None` if none converged).
    pub max_time_to_goal_s: Option<f64>,
    /// Mean path length over all rollouts (0 without rollouts).
    pub mean_path_length: f64,
}

impl Summary {
    /// The totals of `reports`.
    pub fn of<'a>(reports: impl IntoIterator<Item = &'a RolloutReport>) -> Self {
        let reports: Vec<&RolloutReport> = reports.into_iter().collect();
        let n = reports.len();
        let count = |f: &dyn Fn(&RolloutReport) -> bool| reports.iter().filter(|r| f(r)).count();
        let times: Vec<f64> = reports
            .iter()
            .filter(|r| r.converged)
            .filter_map(|r| r.time_to_goal_s)
            .collect();
        let converged = count(&|r| r.converged);
        Summary {
            rollouts: n,
            converged,
            converged_share: if n == 0 {
                0.0
            } else {
                converged as f64 / n as f64
            },
            penetrating: count(&|r| r.penetrated),
            stuck: count(&|r| r.stuck),
            diverged: count(&|r| r.end == EndReason::Diverged),
            time_limit: count(&|r| r.end == EndReason::TimeLimit),
            min_clearance: reports
                .iter()
                .filter_map(|r| r.min_clearance)
                .reduce(f64::min),
            mean_time_to_goal_s: (!times.is_empty())
                .then(|| times.iter().sum::<f64>() / times.len() as f64),
            max_time_to_goal_s: times.iter().copied().reduce(f64::max),
            mean_path_length: if n == 0 {
                0.0
            } else {
                reports.iter().map(|r| r.path_length).sum::<f64>() / n as f64
            },
        }
    }

    /// A plain-text table line for logs and the PNG caption.
    pub fn line(&self) -> String {
        let mut s = format!(
            "{}/{} converged ({:.1} %), {} stuck, {} diverged, {} penetrating",
            self.converged,
            self.rollouts,
            100.0 * self.converged_share,
            self.stuck,
            self.diverged,
            self.penetrating
        );
        if let Some(c) = self.min_clearance {
            s.push_str(&format!(", min clearance {c:.4}"));
        }
        s
    }
}
