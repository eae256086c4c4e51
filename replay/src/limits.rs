//! Joint limits along a joint-space model's rollouts: every sample's joint positions against the URDF's
//! position limits and its joint velocities (the field's, as `/cdsp/rollouts/<k>/joint_state` publishes them)
//! against the URDF's speed limits, per rollout and in total — the joint-space counterpart of the robot
//! sink's speed report (`robot::PathReport`), for motions that need no IK.

use crate::generate::Rollout;
use formats::StateSpace;
use model::field::MAX_DIM;
use robot::{Chain, JointLimits};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The model's joints are not all joints of the robot's chains.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("the model's joints {missing:?} are not joints of the robot (it has {known:?})")]
pub struct UnknownJoints {
    /// The model's joints the robot lacks.
    pub missing: Vec<String>,
    /// The robot's actuated joints.
    pub known: Vec<String>,
}

/// The limits of each of the model's coordinates, in the model's order.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// `(name, limits)` per coordinate.
    pub joints: Vec<(String, JointLimits)>,
}

impl Limits {
    /// The limits of the joints of `space`, looked up by name in `chains` (e.g. both of Baxter's arms).
    pub fn of(space: &StateSpace, chains: &[Chain]) -> Result<Self, UnknownJoints> {
        let known: Vec<&robot::ChainJoint> = chains.iter().flat_map(|c| c.joints()).collect();
        let mut joints = Vec::new();
        let mut missing = Vec::new();
        for name in space.joint_names() {
            match known.iter().find(|j| j.name == name) {
                Some(j) => joints.push((name.to_string(), j.limits)),
                None => missing.push(name.to_string()),
            }
        }
        if !missing.is_empty() {
            return Err(UnknownJoints {
                missing,
                known: known.iter().map(|j| j.name.clone()).collect(),
            });
        }
        Ok(Self { joints })
    }

    /// Each coordinate's speed limit times `share` (a rollout slowed to these stays within the limits
    /// despite rounding when `share` is a little below 1).
    pub fn speeds(&self, share: f64) -> Vec<f64> {
        self.joints
            .iter()
            .map(|(_, l)| share * l.velocity)
            .collect()
    }

    /// The report of one rollout.
    pub fn check(
        &self,
        positions: &[[f64; MAX_DIM]],
        velocities: &[[f64; MAX_DIM]],
    ) -> RolloutLimits {
        let mut r = RolloutLimits::default();
        for (p, v) in positions.iter().zip(velocities) {
            let (mut outside, mut fast) = (false, false);
            for (j, (name, l)) in self.joints.iter().enumerate() {
                // How far beyond [lower, upper] the joint is (0 inside).
                let excess = (l.lower - p[j]).max(p[j] - l.upper).max(0.0);
                if excess > 0.0 {
                    outside = true;
                    if excess > r.worst_position_excess {
                        r.worst_position_excess = excess;
                        r.worst_position_joint = Some(name.clone());
                    }
                }
                let ratio = v[j].abs() / l.velocity;
                if ratio > r.peak_speed_ratio {
                    r.peak_speed_ratio = ratio;
                    r.peak_speed_joint = Some(name.clone());
                }
                let speed_excess = v[j].abs() - l.velocity;
                if speed_excess > 0.0 {
                    fast = true;
                    r.worst_speed_excess = r.worst_speed_excess.max(speed_excess);
                }
            }
            r.samples += 1;
            r.samples_outside += usize::from(outside);
            r.samples_too_fast += usize::from(fast);
        }
        r
    }

    /// The reports of every rollout and their totals.
    pub fn assess(&self, rollouts: &[Rollout]) -> LimitsReport {
        let rows: Vec<RolloutLimits> = (rollouts.iter())
            .map(|r| self.check(&r.positions, &r.velocities))
            .collect();
        LimitsReport::of(rows)
    }
}

/// One rollout against the joint limits.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RolloutLimits {
    /// Samples checked.
    pub samples: usize,
    /// Samples with a joint outside its position limits.
    pub samples_outside: usize,
    /// The largest distance of a joint beyond its position limits (rad or m; 0 if none is).
    pub worst_position_excess: f64,
    /// The joint of that excess.
    pub worst_position_joint: Option<String>,
    /// Samples with a joint faster than its speed limit.
    pub samples_too_fast: usize,
    /// The largest joint speed beyond its limit (rad/s or m/s; 0 if none is).
    pub worst_speed_excess: f64,
    /// The largest speed / limit over the samples and joints.
    pub peak_speed_ratio: f64,
    /// The joint of that ratio.
    pub peak_speed_joint: Option<String>,
}

impl RolloutLimits {
    /// Every sample inside the position and speed limits.
    pub fn within(&self) -> bool {
        self.samples_outside == 0 && self.samples_too_fast == 0
    }
}

/// Every rollout against the joint limits, and the totals (the `joint_limits` key of `cdsp.replay`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitsReport {
    /// Rollouts checked.
    pub rollouts: usize,
    /// Rollouts with a sample outside the position limits.
    pub rollouts_outside: usize,
    /// Rollouts with a sample beyond a speed limit.
    pub rollouts_too_fast: usize,
    /// Samples checked.
    pub samples: usize,
    /// Samples outside the position limits.
    pub samples_outside: usize,
    /// Samples beyond a speed limit.
    pub samples_too_fast: usize,
    /// The largest position excess over all rollouts (rad or m).
    pub worst_position_excess: f64,
    /// The largest speed excess over all rollouts (rad/s or m/s).
    pub worst_speed_excess: f64,
    /// The largest speed / limit over all rollouts.
    pub peak_speed_ratio: f64,
    /// One row per rollout, in rollout order.
    pub per_rollout: Vec<RolloutLimits>,
}

impl LimitsReport {
    /// The totals of `rows`.
    pub fn of(rows: Vec<RolloutLimits>) -> Self {
        let count = |f: &dyn Fn(&RolloutLimits) -> usize| rows.iter().map(f).sum::<usize>();
        let max = |f: &dyn Fn(&RolloutLimits) -> f64| rows.iter().map(f).fold(0.0, f64::max);
        Self {
            rollouts: rows.len(),
            rollouts_outside: count(&|r| usize::from(r.samples_outside > 0)),
            rollouts_too_fast: count(&|r| usize::from(r.samples_too_fast > 0)),
            samples: count(&|r| r.samples),
            samples_outside: count(&|r| r.samples_outside),
            samples_too_fast: count(&|r| r.samples_too_fast),
            worst_position_excess: max(&|r| r.worst_position_excess),
            worst_speed_excess: max(&|r| r.worst_speed_excess),
            peak_speed_ratio: max(&|r| r.peak_speed_ratio),
            per_rollout: rows,
        }
    }

    /// Rollouts with every sample inside the position and speed limits.
    pub fn within(&self) -> usize {
        self.per_rollout.iter().filter(|r| r.within()).count()
    }

    /// A plain-text line for logs and the printed summary.
    pub fn line(&self) -> String {
        format!(
            "joint limits: {}/{} rollouts within (positions: {} rollouts, {} of {} samples outside, worst {:.4}; \
             speeds: {} rollouts, {} samples too fast, worst {:.4} over, peak {:.0} % of a limit)",
            self.within(),
            self.rollouts,
            self.rollouts_outside,
            self.samples_outside,
            self.samples,
            self.worst_position_excess,
            self.rollouts_too_fast,
            self.samples_too_fast,
            self.worst_speed_excess,
            100.0 * self.peak_speed_ratio
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot::baxter::{self, Side};

    fn space(side: Side) -> StateSpace {
        StateSpace::Joints {
            joints: (side.joint_names().into_iter())
                .map(|name| formats::Joint {
                    name,
                    unit: formats::JointUnit::Radian,
                })
                .collect(),
        }
    }

    #[test]
    fn samples_outside_and_too_fast_are_counted_with_the_worst_excess() {
        let urdf = baxter::bundled_urdf();
        let chains = [
            baxter::arm_chain(&urdf, Side::Left).unwrap(),
            baxter::arm_chain(&urdf, Side::Right).unwrap(),
        ];
        let limits = Limits::of(&space(Side::Right), &chains).unwrap();
        let (lower, speed) = (limits.joints[1].1.lower, limits.joints[1].1.velocity);
        let mut p = [[0.0; MAX_DIM]; 3];
        let mut v = [[0.0; MAX_DIM]; 3];
        p[1][1] = lower - 0.25;
        v[2][3] = -(limits.joints[3].1.velocity + 0.5);
        v[0][1] = 0.5 * speed;
        let r = limits.check(&p, &v);
        assert_eq!(
            (r.samples, r.samples_outside, r.samples_too_fast),
            (3, 1, 1)
        );
        assert!((r.worst_position_excess - 0.25).abs() < 1e-12);
        assert_eq!(r.worst_position_joint.as_deref(), Some("right_s1"));
        assert!((r.worst_speed_excess - 0.5).abs() < 1e-12);
        assert_eq!(r.peak_speed_joint.as_deref(), Some("right_e1"));
        let report = LimitsReport::of(vec![r, limits.check(&p[..1], &v[..1])]);
        assert_eq!((report.rollouts_outside, report.within()), (1, 1));
        let wrong = StateSpace::Joints {
            joints: vec![formats::Joint {
                name: "elbow".into(),
                unit: formats::JointUnit::Radian,
            }],
        };
        let err = Limits::of(&wrong, &chains).unwrap_err();
        assert_eq!(err.missing, ["elbow"]);
        assert!(err.to_string().contains("right_w2"), "{err}");
    }
}
