//! The robot sink (docs/replay.md, "Baxter"; Experiment 4): Baxter joint trajectories from the generated motions.
//!
//! Every rollout is a path in the model's (person) frame. A [`Frame`] maps it into the robot base frame,
//! [`check_reach`](robot::check_reach) refuses points no arm configuration can reach, and
//! [`ArmSolver::solve_path`](robot::ArmSolver::solve_path) turns it into joint positions, warm-started along the
//! path and from one segment to the next of the same arm, so the joint trajectory is continuous across the whole
//! task. The arm that is not moving holds its last configuration. The result ([`RobotRun`]) is written into the
//! replay's MCAP as `/robot/joint_states` (all 14 joints at the rollout rate), `/tf` (parent→child link
//! transforms), `/robot_description` (the URDF), and per arm the generated path and the gripper path in the base
//! frame; the per-segment report goes into the `cdsp.replay` metadata under `robot`. Motions that would drive a
//! joint beyond its speed limit are slowed down ([`timing`]) unless the user asks for the rollouts' own pace.
//! [`viewer`] logs the run to Rerun.
//!
//! The steps, one module each: `setup` ([`RobotSetup::load`]: arm, URDF, frame, initial
//! configuration), `solve` ([`solve`]: rollouts to [`ArmMotion`]s), `approach` ([`Approach`]: onto the paths
//! before the task) and `write` ([`write_robot`], [`save`]: the MCAP channels and the `robot` record), beside
//! [`plot`], [`timing`] and `viewer`. This file holds the types they share.

mod approach;
pub mod joints;
pub mod plot;
mod setup;
mod solve;
pub mod timing;
#[cfg(feature = "viewer")]
pub mod viewer;
mod write;

pub use approach::{Approach, APPROACH_SPEED_SHARE, MIN_APPROACH_S};
pub use setup::{BadInitial, Initial, RobotSetup, SetupError, SAMPLE_FRAME};
pub use solve::solve;
pub use timing::Timing;
pub use write::{save, write_robot};

use robot::baxter::{ArmError, Side};
use robot::{Chain, Frame, IkError, JointPath, OutOfReach, ReachReport, Urdf};
use thiserror::Error;

/// The generated path of an arm mapped into the base frame (the IK targets; `contract::topics`).
pub fn target_topic(side: Side) -> String {
    contract::topics::robot_target(side.prefix())
}

/// Where the arm's gripper actually is (forward kinematics of the published joint states).
pub fn gripper_topic(side: Side) -> String {
    contract::topics::robot_gripper(side.prefix())
}

/// Why the replay's motions cannot be turned into joint trajectories.
#[derive(Debug, Error)]
pub enum RobotError {
    /// The URDF has no chain with Baxter's joints for an arm.
    #[error(transparent)]
    Arm(#[from] ArmError),
    /// The IK options are rejected by the solver.
    #[error("IK settings: {0}")]
    Options(IkError),
    /// The model is not 3-D.
    #[error("the robot follows 3-D paths, but the model is {dim}-D")]
    NotThreeD {
        /// The model's dimension.
        dim: usize,
    },
    /// A joint-space model whose joints are not one of Baxter's arms.
    #[error(
        "the model's joints {joints:?} are not the 7 joints of one Baxter arm (left: {left:?}; right: {right:?})"
    )]
    NotArmJoints {
        /// The model's joints.
        joints: Vec<String>,
        /// The left arm's joints.
        left: Vec<String>,
        /// The right arm's joints.
        right: Vec<String>,
    },
    /// A rollout of a joint-space model is for the other arm than the model's joints (a task segment's arm,
    /// or `--arm`).
    #[error("rollout {label} is for the {asked} arm, but the model's joints are the {side} arm's")]
    OtherArm {
        /// The rollout's label.
        label: String,
        /// The arm asked for.
        asked: Side,
        /// The model's arm.
        side: Side,
    },
    /// A joint-space rollout's stamps do not increase (a perturbation at no time), so no joint speed exists.
    #[error("rollout {label}: {error}")]
    Timing {
        /// The rollout's label.
        label: String,
        /// What is wrong with its stamps.
        error: IkError,
    },
    /// No rollout moves an arm the setup allows (e.g. `--arm right` with a task for the left arm only).
    #[error("nothing for the robot to do: the replay has no motion for the {arms} arm")]
    NoMotion {
        /// The arm asked for (`left`, `right`, or `left or right`).
        arms: String,
    },
    /// Two rollouts would move one arm at the same time.
    #[error(
        "rollouts {earlier} ({earlier_label}) and {later} ({later_label}) both move the {side} arm over the same \
         time; one arm follows one motion at a time: give a --task, or a single start"
    )]
    Overlap {
        /// The arm.
        side: Side,
        /// Index of the rollout that moves it first.
        earlier: usize,
        /// Its label.
        earlier_label: String,
        /// Index of the rollout that starts before the earlier one has ended.
        later: usize,
        /// Its label.
        later_label: String,
    },
    /// A point of a rollout, mapped into the base frame, is out of the arm's reach.
    #[error("segment {label} ({side} arm), mapped into the robot base frame: {error}")]
    Reach {
        /// The rollout's label.
        label: String,
        /// The arm.
        side: Side,
        /// Which point and how far out.
        error: Box<OutOfReach>,
    },
    /// Inverse kinematics failed along a rollout's path (or its retimed path is not valid).
    #[error("segment {label} ({side} arm): {error}")]
    Ik {
        /// The rollout's label.
        label: String,
        /// The arm.
        side: Side,
        /// The solver's error.
        error: IkError,
    },
}

/// One rollout followed by one arm.
#[derive(Debug, Clone)]
pub struct ArmMotion {
    /// Index into `Replay::rollouts`.
    pub rollout: usize,
    /// The rollout's label.
    pub label: String,
    /// The arm that follows it.
    pub side: Side,
    /// Stamps of the samples on the robot's clock (ns): the rollout's stamps shifted by the approach.
    pub stamps_ns: Vec<u64>,
    /// The joint positions and velocities at those stamps, with the IK and speed report.
    pub path: JointPath,
    /// How close the path's targets came to the limits of the arm's reach.
    pub reach: ReachReport,
    /// How much longer the motion takes than the rollout (1: at the rollout's own pace; see [`timing`]).
    pub slowed_by: f64,
    /// The fastest joint's peak speed over its limit at the rollout's own pace (before any slowing).
    pub rollout_pace_peak_ratio: f64,
}

impl ArmMotion {
    /// A one-line report: samples, worst IK error, the fastest joint against its limit.
    pub fn line(&self) -> String {
        let r = &self.path.report;
        let speed = r.fastest().map_or(String::new(), |s| {
            format!(
                ", fastest joint {} at {:.2} rad/s ({:.0} % of its {:.1} rad/s limit)",
                s.joint,
                s.peak,
                100.0 * s.ratio(),
                s.limit
            )
        });
        let slowed = if self.slowed_by > 1.0 {
            format!(
                ", slowed x{:.2} (at the rollout's pace a joint would reach {:.0} % of its limit)",
                self.slowed_by,
                100.0 * self.rollout_pace_peak_ratio
            )
        } else {
            String::new()
        };
        format!(
            "{} ({} arm): {} samples, worst IK position error {:.2e} m{speed}{slowed}",
            self.label,
            self.side,
            self.stamps_ns.len(),
            r.worst_position_error
        )
    }
}

/// Joint trajectories of both arms over a replay.
#[derive(Debug, Clone)]
pub struct RobotRun {
    /// The robot's URDF.
    pub urdf: Urdf,
    /// Person (model) frame → robot base frame.
    pub frame: Frame,
    /// Both arms' configurations before the approach.
    pub initial: Initial,
    /// The base → gripper chain of the left and the right arm.
    pub chains: [Chain; 2],
    /// The move onto the paths before the first motion.
    pub approach: Approach,
    /// In time order.
    pub motions: Vec<ArmMotion>,
    /// Whether motions were slowed to the joint speed limits.
    pub timing: Timing,
}

/// Index of an arm in per-arm arrays: left 0, right 1 (the SDK's order, [`all_joint_names`](robot::baxter::all_joint_names)).
fn index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// One published robot state: both arms' joints at a stamp, and which motion sample moved an arm there.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// The stamp on the robot's clock (ns).
    pub stamp_ns: u64,
    /// Left arm then right arm, SDK order ([`all_joint_names`](robot::baxter::all_joint_names)).
    pub positions: [f64; 14],
    /// Joint velocities (rad/s), same order; the arm that holds still has 0.
    pub velocities: [f64; 14],
    /// `(motion, sample)` of the arm that moves at this stamp (`None` during the approach).
    pub sample: Option<(usize, usize)>,
}

impl RobotRun {
    /// The joint-state timeline: the approach, then every sample of every motion, in time order, with the arm
    /// that is not moving holding its configuration. Where a motion starts at the stamp the previous one ended
    /// (task segments share their boundary sample) the boundary is published once, by the earlier motion.
    pub fn states(&self) -> Vec<RobotState> {
        let mut held = [self.approach.to.left, self.approach.to.right];
        let mut out = self.approach.states();
        for (m, motion) in self.motions.iter().enumerate() {
            let i = index(motion.side);
            for (s, &stamp_ns) in motion.stamps_ns.iter().enumerate() {
                held[i].copy_from_slice(&motion.path.positions[s]);
                if out.last().is_some_and(|last| last.stamp_ns >= stamp_ns) {
                    continue;
                }
                let mut positions = [0.0; 14];
                positions[..7].copy_from_slice(&held[0]);
                positions[7..].copy_from_slice(&held[1]);
                let mut velocities = [0.0; 14];
                velocities[7 * i..7 * i + 7].copy_from_slice(&motion.path.velocities[s]);
                out.push(RobotState {
                    stamp_ns,
                    positions,
                    velocities,
                    sample: Some((m, s)),
                });
            }
        }
        out
    }
}
