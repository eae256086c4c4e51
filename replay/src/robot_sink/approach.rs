//! The approach: the move from the initial configuration onto the first points of the paths, before the task.

use robot::baxter::Side;
use robot::Chain;
use serde::Serialize;

use super::{Initial, RobotState};

/// The move of both arms from their initial configurations to the configurations that put the grippers on
/// their paths' first points, before the task starts: in joint space, along a quintic (rest to rest), slow
/// enough that no joint exceeds [`APPROACH_SPEED_SHARE`] of its limit. Without it the first published state
/// would jump from the initial configuration to the path. The task's clock starts when it ends.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Approach {
    /// Where both arms start: the initial configuration.
    pub from: Initial,
    /// Where they end: the configurations on the paths' first points.
    pub to: Initial,
    /// How long the move takes, in seconds (at least [`MIN_APPROACH_S`]).
    pub duration_s: f64,
    /// Sample period of the approach states (the first motion's first step, i.e. the rollout rate).
    pub period_s: f64,
}

/// Share of each joint's speed limit the approach may use at its fastest.
pub const APPROACH_SPEED_SHARE: f64 = 0.5;
/// The shortest approach (s): even a tiny correction is not made instantly.
pub const MIN_APPROACH_S: f64 = 1.0;
/// Peak of d/du of the quintic 10u³ − 15u⁴ + 6u⁵ (at u = 1/2).
const QUINTIC_PEAK_SLOPE: f64 = 1.875;

fn quintic(u: f64) -> (f64, f64) {
    let u2 = u * u;
    (
        u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * (1.0 - 2.0 * u + u2),
    )
}

impl Approach {
    pub(super) fn plan(from: Initial, to: Initial, chains: &[Chain; 2], period_s: f64) -> Self {
        let mut duration_s = MIN_APPROACH_S;
        for (i, side) in Side::BOTH.iter().enumerate() {
            let (a, b) = (from.of(*side), to.of(*side));
            for (j, joint) in chains[i].joints().iter().enumerate() {
                let speed = APPROACH_SPEED_SHARE * joint.limits.velocity;
                duration_s = duration_s.max(QUINTIC_PEAK_SLOPE * (b[j] - a[j]).abs() / speed);
            }
        }
        // Whole samples, so the task's first sample lands on the approach's grid.
        let duration_s = (duration_s / period_s).ceil() * period_s;
        Self {
            from,
            to,
            duration_s,
            period_s,
        }
    }
    /// The approach's duration in whole nanoseconds: how much later the task's stamps are published.
    pub fn offset_ns(&self) -> u64 {
        (self.duration_s * 1e9).round() as u64
    }
    /// Samples at 0, period, … before `duration_s` (the task's first sample ends the move).
    pub(super) fn states(&self) -> Vec<RobotState> {
        let n = (self.duration_s / self.period_s).round() as usize;
        (0..n)
            .map(|k| {
                let u = k as f64 / n as f64;
                let (s, ds) = quintic(u);
                let mut positions = [0.0; 14];
                let mut velocities = [0.0; 14];
                for (i, side) in Side::BOTH.iter().enumerate() {
                    let (a, b) = (self.from.of(*side), self.to.of(*side));
                    for j in 0..7 {
                        positions[7 * i + j] = a[j] + s * (b[j] - a[j]);
                        velocities[7 * i + j] = ds * (b[j] - a[j]) / self.duration_s;
                    }
                }
                RobotState {
                    stamp_ns: (k as f64 * self.period_s * 1e9).round() as u64,
                    positions,
                    velocities,
                    sample: None,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot::baxter;

    #[test]
    fn the_approach_ends_on_the_path_and_keeps_to_half_the_speed_limits() {
        let urdf = baxter::bundled_urdf();
        let chains = Side::BOTH.map(|s| baxter::arm_chain(&urdf, s).unwrap());
        let from = Initial::neutral();
        let to = Initial::mirrored([0.9, -1.2, 1.5, 2.2, -1.0, 0.2, 2.5]);
        let period = 1.0 / 30.0;
        let a = Approach::plan(from, to, &chains, period);
        let states = a.states();
        assert_eq!(states[0].positions[..7], from.left);
        // n samples, the last one period before the task's first sample (which is `to`).
        let n = states.len();
        assert!((a.duration_s - n as f64 * period).abs() < 1e-9);
        let (end, _) = quintic(1.0);
        assert_eq!(end, 1.0);
        let mut peak: f64 = 0.0;
        for pair in states.windows(2) {
            let dt = (pair[1].stamp_ns - pair[0].stamp_ns) as f64 * 1e-9;
            for j in 0..14 {
                let limit = chains[j / 7].joints()[j % 7].limits.velocity;
                let v = (pair[1].positions[j] - pair[0].positions[j]).abs() / dt;
                peak = peak.max(v / limit);
                assert!(pair[0].velocities[j].abs() <= APPROACH_SPEED_SHARE * limit + 1e-9);
            }
        }
        assert!(peak <= APPROACH_SPEED_SHARE + 1e-9, "{peak}");
        // Sampled speeds come close to the bound: the duration is not padded beyond need (this move needs more than the 1 s minimum).
        assert!(peak > 0.4, "{peak}");
    }
}
