//! A joint-space model drives the arm directly: its rollouts already are the arm's configurations, so there
//! is no frame and no IK. The model's joints (by name, in any order) must be the seven of one of Baxter's arms;
//! each rollout becomes an [`ArmMotion`] of that arm whose "targets" and "reached" points are both the tip's
//! forward kinematics in the base frame (the path the tip takes), with IK errors of zero. Slowing to the speed
//! limits, the approach and every sink then work as for Cartesian models.

use super::solve::{finish, side_of};
use super::{index, ArmMotion, RobotError, RobotRun, RobotSetup};
use crate::generate::Replay;
use nalgebra::Point3;
use robot::baxter::{self, Side};
use robot::{
    check_reach, ArmSolver, Chain, Frame, IkError, IkOptions, JointPath, JointSpeed, PathReport,
    Urdf,
};
use thiserror::Error;

/// Restarts of the goal's IK when the warm start misses it (as for a path's first point).
const GOAL_RESTARTS: usize = 32;

/// Why a Cartesian goal has no configuration of the model's arm.
#[derive(Debug, Error)]
pub enum GoalError {
    /// The model's joints are not one of Baxter's arms, or the URDF lacks the arm.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The solver refused the input (a non-finite goal).
    #[error("IK of the goal: {0}")]
    Ik(#[from] IkError),
    /// No configuration within the joint limits puts the tip there.
    #[error(
        "goal ({x:.3}, {y:.3}, {z:.3}) m in the robot base frame is out of reach of the {side} arm: the closest \
         configuration within the joint limits leaves the tip {error:.4} m away"
    )]
    Unreachable {
        /// The goal, in the base frame.
        x: f64,
        /// The goal, in the base frame.
        y: f64,
        /// The goal, in the base frame.
        z: f64,
        /// The model's arm.
        side: Side,
        /// The closest approach (m).
        error: f64,
    },
}

/// The configuration (in the model's coordinate order) whose tip is at `goal` (robot base frame, metres),
/// solved once by IK from `near` (the model's training goal: the solution nearest the motions it learned).
pub fn goal_configuration(
    joints: &[&str],
    urdf: &Urdf,
    goal: &Point3<f64>,
    near: &[f64],
) -> Result<Vec<f64>, GoalError> {
    let (side, at) = arm_of(joints).ok_or_else(|| not_arm_joints(joints))?;
    let chain = baxter::arm_chain(urdf, side).map_err(RobotError::from)?;
    let mut q: Vec<f64> = at.iter().map(|&c| near[c]).collect();
    let mut solver = ArmSolver::new(chain, IkOptions::default())?;
    let s = solver.solve_global(goal, &mut q, GOAL_RESTARTS)?;
    if !s.reachable {
        return Err(GoalError::Unreachable {
            x: goal.x,
            y: goal.y,
            z: goal.z,
            side,
            error: s.position_error,
        });
    }
    let mut out = vec![0.0; joints.len()];
    for (j, &c) in at.iter().enumerate() {
        out[c] = q[j];
    }
    Ok(out)
}

fn not_arm_joints(joints: &[&str]) -> RobotError {
    RobotError::NotArmJoints {
        joints: joints.iter().map(|j| j.to_string()).collect(),
        left: Side::Left.joint_names().to_vec(),
        right: Side::Right.joint_names().to_vec(),
    }
}

/// Where each of an arm's joints (SDK order) is among the model's coordinates, and which arm it is.
pub fn arm_of(joints: &[&str]) -> Option<(Side, [usize; 7])> {
    Side::BOTH.into_iter().find_map(|side| {
        let names = side.joint_names();
        if joints.len() != names.len() {
            return None;
        }
        let mut at = [0; 7];
        for (slot, name) in at.iter_mut().zip(&names) {
            *slot = joints.iter().position(|j| j == name)?;
        }
        Some((side, at))
    })
}

/// Every rollout of a joint-space `replay` as a motion of the arm whose joints the model has.
pub fn solve_joints(replay: &Replay, setup: &RobotSetup) -> Result<RobotRun, RobotError> {
    let joints = replay.space.joint_names();
    let (side, at) = arm_of(&joints).ok_or_else(|| not_arm_joints(&joints))?;
    let chains = [
        baxter::arm_chain(&setup.urdf, Side::Left)?,
        baxter::arm_chain(&setup.urdf, Side::Right)?,
    ];
    let chain = &chains[index(side)];
    let mut motions = Vec::with_capacity(replay.rollouts.len());
    for (k, r) in replay.rollouts.iter().enumerate() {
        let asked = r.arm.map(side_of).or(setup.arm);
        if let Some(asked) = asked.filter(|&a| a != side) {
            return Err(RobotError::OtherArm {
                label: r.label.clone(),
                asked,
                side,
            });
        }
        let positions: Vec<Vec<f64>> = (r.positions.iter())
            .map(|p| at.iter().map(|&c| p[c]).collect())
            .collect();
        let tips: Vec<Point3<f64>> = positions.iter().map(|q| tip(chain, q)).collect();
        let reach =
            check_reach(chain, &side.working_box(), &tips).map_err(|error| RobotError::Reach {
                label: r.label.clone(),
                side,
                error: Box::new(error),
            })?;
        let stamps: Vec<f64> = r.times_s.iter().map(|t| r.t0_s + t).collect();
        let speeds = (chain.joints().iter())
            .map(|j| JointSpeed {
                joint: j.name.clone(),
                peak: 0.0,
                limit: j.limits.velocity,
                at: 0,
            })
            .collect();
        let mut path = JointPath {
            names: chain.joint_names(),
            stamps: stamps.clone(),
            positions,
            velocities: Vec::new(),
            targets: tips.clone(),
            reached: tips,
            report: PathReport {
                worst_position_error: 0.0,
                worst_position_index: 0,
                worst_axis_error: None,
                speeds,
                unreachable: Vec::new(),
                iterations: 0,
            },
        };
        // The step velocities and peak speeds, as the IK path has them.
        path.retime(stamps).map_err(|error| RobotError::Timing {
            label: r.label.clone(),
            error,
        })?;
        motions.push(ArmMotion {
            rollout: k,
            label: r.label.clone(),
            side,
            stamps_ns: (0..r.positions.len()).map(|s| r.stamp_ns(s)).collect(),
            rollout_pace_peak_ratio: path.report.fastest().map_or(0.0, |s| s.ratio()),
            path,
            reach,
            slowed_by: 1.0,
        });
    }
    finish(motions, setup, chains, Frame::identity())
}

/// The tip of `chain` at `q` in its base frame.
fn tip(chain: &Chain, q: &[f64]) -> Point3<f64> {
    let pose = chain
        .tip_pose(q)
        .expect("a Baxter arm chain has 7 joints (checked when it was built)");
    Point3::from(pose.translation.vector)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arm_is_recognised_by_its_joint_names_in_any_order() {
        let names = Side::Right.joint_names();
        let mut shuffled: Vec<&str> = names.iter().map(String::as_str).collect();
        shuffled.reverse();
        let (side, at) = arm_of(&shuffled).unwrap();
        assert_eq!(side, Side::Right);
        assert_eq!(at, [6, 5, 4, 3, 2, 1, 0]);
        assert!(arm_of(&shuffled[..6]).is_none());
        shuffled[0] = "left_w2";
        assert!(arm_of(&shuffled).is_none());
    }
}
