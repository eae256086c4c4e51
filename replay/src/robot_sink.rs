//! The robot sink (docs/replay.md, "Baxter"; Experiment 4): Baxter joint trajectories from the generated motions.
//!
//! Every rollout is a path in the model's (person) frame. A [`Frame`] maps it into the robot base frame,
//! [`check_reach`] refuses points no arm configuration can reach, and [`ArmSolver::solve_path`] turns it into
//! joint positions, warm-started along the path and from one segment to the next of the same arm, so the
//! joint trajectory is continuous across the whole task. The arm that is not moving holds its last
//! configuration. The result ([`RobotRun`]) is written into the replay's MCAP as `/robot/joint_states` (all 14
//! joints at the rollout rate), `/tf` (parent→child link transforms), `/robot_description` (the URDF), and per
//! arm the generated path and the gripper path in the base frame; the per-segment report goes into the
//! `cdsp.replay` metadata under `robot`. Motions that would drive a joint beyond its speed limit are slowed
//! down ([`timing`]) unless the user asks for the rollouts' own pace. [`viewer`] logs the run to Rerun.

pub mod plot;
pub mod timing;
#[cfg(feature = "viewer")]
pub mod viewer;

use crate::generate::Replay;
use crate::mcap_sink::{self, SinkError};
use contract::msgs::{Header, JointState, PointStamped, StringMsg, TfMessage, TransformStamped};
use contract::{topics, AtomicOutput, Ros2McapWriter};
use nalgebra::{Isometry3, Point3};
use robot::baxter::{self, ArmError, Side, UnknownArm};
use robot::{
    check_reach, ArmSolver, AxisTask, Chain, Frame, FrameError, IkError, IkOptions, JointPath,
    OutOfReach, ReachReport, RobotModel, UnknownRobot, Urdf, UrdfError,
};
use serde::Serialize;
use std::io::{Seek, Write};
use std::path::Path;
use std::str::FromStr;
use thiserror::Error;
pub use timing::Timing;
use timing::{TimeWarp, SLOWED_PEAK_SHARE};

/// The generated path of an arm mapped into the base frame (the IK targets).
pub fn target_topic(side: Side) -> String {
    format!("/robot/{side}/target")
}

/// Where the arm's gripper actually is (forward kinematics of the published joint states).
pub fn gripper_topic(side: Side) -> String {
    format!("/robot/{side}/gripper")
}

#[derive(Debug, Error)]
pub enum RobotError {
    #[error(transparent)]
    Arm(#[from] ArmError),
    #[error("IK settings: {0}")]
    Options(IkError),
    #[error("the robot follows 3-D paths, but the model is {dim}-D")]
    NotThreeD { dim: usize },
    #[error("nothing for the robot to do: the replay has no motion for the {arms} arm")]
    NoMotion { arms: String },
    #[error(
        "rollouts {earlier} ({earlier_label}) and {later} ({later_label}) both move the {side} arm over the same \
         time; one arm follows one motion at a time: give a --task, or a single start"
    )]
    Overlap {
        side: Side,
        earlier: usize,
        earlier_label: String,
        later: usize,
        later_label: String,
    },
    #[error("segment {label} ({side} arm), mapped into the robot base frame: {error}")]
    Reach {
        label: String,
        side: Side,
        error: Box<OutOfReach>,
    },
    #[error("segment {label} ({side} arm): {error}")]
    Ik {
        label: String,
        side: Side,
        error: IkError,
    },
}

/// Both arms' configurations before the first motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Initial {
    pub left: [f64; 7],
    pub right: [f64; 7],
}

/// An `--initial` value that is neither a known name nor 7 or 14 numbers.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("initial configuration `{given}`: {why}; give `neutral`, 7 numbers (left arm, in SDK order s0,s1,e0,e1,w0,w1,w2; the right arm mirrors it) or 14 (left then right)")]
pub struct BadInitial {
    pub given: String,
    pub why: String,
}

impl Initial {
    /// The SDK's neutral pose on both arms.
    pub fn neutral() -> Self {
        Self::mirrored(baxter::NEUTRAL)
    }
    /// `left` on the left arm and its mirror image on the right.
    pub fn mirrored(left: [f64; 7]) -> Self {
        Self {
            left,
            right: baxter::mirror(&left),
        }
    }
    pub fn of(&self, side: Side) -> [f64; 7] {
        match side {
            Side::Left => self.left,
            Side::Right => self.right,
        }
    }
}

impl FromStr for Initial {
    type Err = BadInitial;
    fn from_str(s: &str) -> Result<Self, BadInitial> {
        let bad = |why: String| BadInitial {
            given: s.to_string(),
            why,
        };
        if s.trim() == "neutral" {
            return Ok(Self::neutral());
        }
        let values = s
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(format!("{:?} is not a finite number", x.trim())))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let arm = |v: &[f64]| -> [f64; 7] { v.try_into().expect("slice of 7") };
        match values.len() {
            7 => Ok(Self::mirrored(arm(&values))),
            14 => Ok(Self {
                left: arm(&values[..7]),
                right: arm(&values[7..]),
            }),
            n => Err(bad(format!("{n} numbers"))),
        }
    }
}

/// How the robot follows the replay.
#[derive(Debug, Clone)]
pub struct RobotSetup {
    pub urdf: Urdf,
    /// Person (model) frame → robot base frame.
    pub frame: Frame,
    /// Only this arm moves (task segments of the other arm are left out); rollouts that name no arm move it.
    /// `None`: each task segment moves its own arm, and rollouts without an arm move the left one.
    pub arm: Option<Side>,
    pub initial: Initial,
    pub ik: IkOptions,
    pub timing: Timing,
}

/// The person → robot transform used when no `--frame` is given: the one for the bundled sample.
pub const SAMPLE_FRAME: &str = include_str!("../../sample_logs/robot_from_person.toml");

/// Why the robot could not be set up from the command line's choices.
#[derive(Debug, Error)]
pub enum SetupError {
    #[error(transparent)]
    Robot(#[from] UnknownRobot),
    #[error(transparent)]
    Arm(#[from] UnknownArm),
    #[error("URDF {path}: {error}")]
    Urdf { path: String, error: UrdfError },
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error(transparent)]
    Initial(#[from] BadInitial),
    #[error("URDF {path}: {error}")]
    Chain { path: String, error: ArmError },
}

impl RobotSetup {
    /// A setup from names and files: `robot` (only `baxter`), `arm` (`left`/`right`, or both), a URDF (the
    /// bundled one if `None`), a frame file (the sample's if `None`), an `--initial` value, whether the
    /// gripper must also point down, and whether too fast motions are slowed down.
    #[allow(clippy::too_many_arguments)]
    pub fn load(
        robot: &str,
        arm: Option<&str>,
        urdf: Option<&Path>,
        frame: Option<&Path>,
        initial: &str,
        pointing_down: bool,
        timing: Timing,
    ) -> Result<Self, SetupError> {
        match robot.parse::<RobotModel>()? {
            RobotModel::Baxter => {}
        }
        let arm = arm.map(str::parse::<Side>).transpose()?;
        let (urdf, urdf_name) = match urdf {
            Some(path) => (
                Urdf::from_file(path).map_err(|error| SetupError::Urdf {
                    path: path.display().to_string(),
                    error,
                })?,
                path.display().to_string(),
            ),
            None => (baxter::bundled_urdf(), "(bundled Baxter)".to_string()),
        };
        // Fail before any motion is generated if the URDF lacks an arm.
        for side in Side::BOTH {
            baxter::arm_chain(&urdf, side).map_err(|error| SetupError::Chain {
                path: urdf_name.clone(),
                error,
            })?;
        }
        let frame = match frame {
            Some(path) => Frame::load(path)?,
            None => Frame::from_toml(
                SAMPLE_FRAME,
                Path::new("sample_logs/robot_from_person.toml"),
            )?,
        };
        let initial: Initial = initial.parse()?;
        let ik = IkOptions {
            orientation: pointing_down.then(AxisTask::pointing_down),
            ..IkOptions::default()
        };
        Ok(Self {
            urdf,
            frame,
            arm,
            initial,
            ik,
            timing,
        })
    }
}

/// One rollout followed by one arm.
#[derive(Debug, Clone)]
pub struct ArmMotion {
    /// Index into `Replay::rollouts`.
    pub rollout: usize,
    pub label: String,
    pub side: Side,
    /// Stamps of the samples on the robot's clock (ns): the rollout's stamps shifted by the approach.
    pub stamps_ns: Vec<u64>,
    pub path: JointPath,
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
    pub urdf: Urdf,
    pub frame: Frame,
    pub initial: Initial,
    /// The base → gripper chain of the left and the right arm.
    pub chains: [Chain; 2],
    pub approach: Approach,
    /// In time order.
    pub motions: Vec<ArmMotion>,
    pub timing: Timing,
}

/// The move of both arms from their initial configurations to the configurations that put the grippers on
/// their paths' first points, before the task starts: in joint space, along a quintic (rest to rest), slow
/// enough that no joint exceeds [`APPROACH_SPEED_SHARE`] of its limit. Without it the first published state
/// would jump from the initial configuration to the path. The task's clock starts when it ends.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Approach {
    pub from: Initial,
    pub to: Initial,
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
    fn plan(from: Initial, to: Initial, chains: &[Chain; 2], period_s: f64) -> Self {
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
    pub fn offset_ns(&self) -> u64 {
        (self.duration_s * 1e9).round() as u64
    }
    /// Samples at 0, period, … before `duration_s` (the task's first sample ends the move).
    fn states(&self) -> Vec<RobotState> {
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

fn index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

fn side_of(arm: crate::task::Arm) -> Side {
    match arm {
        crate::task::Arm::Left => Side::Left,
        crate::task::Arm::Right => Side::Right,
    }
}

/// Rate of the approach when the first motion has a single sample.
const DEFAULT_PERIOD_S: f64 = 1.0 / 30.0;

/// Solves every rollout of `replay` for the arm that performs it.
pub fn solve(replay: &Replay, setup: &RobotSetup) -> Result<RobotRun, RobotError> {
    if replay.dim != 3 {
        return Err(RobotError::NotThreeD { dim: replay.dim });
    }
    let chains = [
        baxter::arm_chain(&setup.urdf, Side::Left)?,
        baxter::arm_chain(&setup.urdf, Side::Right)?,
    ];
    let mut solvers = [
        ArmSolver::new(chains[0].clone(), setup.ik.clone()).map_err(RobotError::Options)?,
        ArmSolver::new(chains[1].clone(), setup.ik.clone()).map_err(RobotError::Options)?,
    ];
    let mut current: [Vec<f64>; 2] = [setup.initial.left.to_vec(), setup.initial.right.to_vec()];
    // The last sample time of each arm's previous motion, to refuse two motions of one arm at once.
    let mut busy_until: [Option<(u64, usize)>; 2] = [None, None];
    let mut motions: Vec<ArmMotion> = Vec::new();
    for (k, r) in replay.rollouts.iter().enumerate() {
        let side = match (r.arm.map(side_of), setup.arm) {
            (Some(own), Some(only)) if own != only => continue,
            (Some(own), _) => own,
            (None, only) => only.unwrap_or(Side::Left),
        };
        let i = index(side);
        let stamps_ns: Vec<u64> = (0..r.positions.len()).map(|s| r.stamp_ns(s)).collect();
        if let Some((until, earlier)) = busy_until[i] {
            if stamps_ns[0] < until {
                return Err(RobotError::Overlap {
                    side,
                    earlier,
                    earlier_label: replay.rollouts[earlier].label.clone(),
                    later: k,
                    later_label: r.label.clone(),
                });
            }
        }
        busy_until[i] = Some((*stamps_ns.last().expect("a rollout has samples"), k));
        let targets: Vec<Point3<f64>> = r
            .positions
            .iter()
            .map(|p| setup.frame.apply(&Point3::new(p[0], p[1], p[2])))
            .collect();
        let reach = check_reach(&chains[i], &side.working_box(), &targets).map_err(|error| {
            RobotError::Reach {
                label: r.label.clone(),
                side,
                error: Box::new(error),
            }
        })?;
        let stamps: Vec<f64> = r.times_s.iter().map(|t| r.t0_s + t).collect();
        let path = solvers[i]
            .solve_path(&targets, &stamps, &current[i])
            .map_err(|error| RobotError::Ik {
                label: r.label.clone(),
                side,
                error,
            })?;
        current[i] = path.positions.last().expect("non-empty path").clone();
        motions.push(ArmMotion {
            rollout: k,
            label: r.label.clone(),
            side,
            stamps_ns,
            rollout_pace_peak_ratio: path.report.fastest().map_or(0.0, |s| s.ratio()),
            path,
            reach,
            slowed_by: 1.0,
        });
    }
    if motions.is_empty() {
        return Err(RobotError::NoMotion {
            arms: setup.arm.map_or("left or right".into(), |s| s.to_string()),
        });
    }
    if setup.timing == Timing::WithinLimits {
        slow_down(&mut motions)?;
    }
    let first = |side: Side| -> [f64; 7] {
        motions
            .iter()
            .find(|m| m.side == side)
            .map_or(setup.initial.of(side), |m| {
                m.path.positions[0].as_slice().try_into().expect("7 joints")
            })
    };
    let to = Initial {
        left: first(Side::Left),
        right: first(Side::Right),
    };
    let period_s = motions[0]
        .path
        .stamps
        .get(1)
        .map_or(DEFAULT_PERIOD_S, |t1| t1 - motions[0].path.stamps[0]);
    let approach = Approach::plan(setup.initial, to, &chains, period_s);
    let offset = approach.offset_ns();
    for m in &mut motions {
        m.stamps_ns.iter_mut().for_each(|t| *t += offset);
    }
    Ok(RobotRun {
        urdf: setup.urdf.clone(),
        frame: setup.frame,
        initial: setup.initial,
        chains,
        approach,
        motions,
        timing: setup.timing,
    })
}

/// Stretches the robot's clock over every motion that would exceed a joint speed limit (see [`timing`]).
fn slow_down(motions: &mut [ArmMotion]) -> Result<(), RobotError> {
    let intervals: Vec<(f64, f64, f64)> = motions
        .iter()
        .map(|m| {
            let needed = m.path.slowdown_needed();
            let factor = if needed > 1.0 {
                needed / SLOWED_PEAK_SHARE
            } else {
                1.0
            };
            let (first, last) = (m.stamps_ns[0], *m.stamps_ns.last().expect("non-empty"));
            (first as f64, last as f64, factor)
        })
        .collect();
    let warp = TimeWarp::stretching(&intervals);
    if warp.is_identity() {
        return Ok(());
    }
    for m in motions {
        let before = m.stamps_ns.last().expect("non-empty") - m.stamps_ns[0];
        m.stamps_ns.iter_mut().for_each(|t| *t = warp.apply_ns(*t));
        let after = m.stamps_ns.last().expect("non-empty") - m.stamps_ns[0];
        if before > 0 && after > before {
            m.slowed_by = after as f64 / before as f64;
        }
        // The published stamps are whole nanoseconds; the velocities are computed from exactly those.
        let stamps = m.stamps_ns.iter().map(|&t| t as f64 * 1e-9).collect();
        m.path.retime(stamps).map_err(|error| RobotError::Ik {
            label: m.label.clone(),
            side: m.side,
            error,
        })?;
    }
    Ok(())
}

/// One published robot state: both arms' joints at a stamp, and which motion sample moved an arm there.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    pub stamp_ns: u64,
    /// Left arm then right arm, SDK order ([`baxter::all_joint_names`]).
    pub positions: [f64; 14],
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

#[derive(Serialize)]
struct SpeedRow<'a> {
    joint: &'a str,
    peak_rad_s: f64,
    limit_rad_s: f64,
    ratio: f64,
}

#[derive(Serialize)]
struct MotionRow<'a> {
    rollout: usize,
    label: &'a str,
    arm: String,
    samples: usize,
    worst_position_error_m: f64,
    worst_position_index: usize,
    worst_axis_error: Option<f64>,
    peak_speeds: Vec<SpeedRow<'a>>,
    too_fast: Vec<&'a str>,
    slowed_by: f64,
    rollout_pace_peak_ratio: f64,
    outside_working_box: usize,
    farthest_from_shoulder_m: f64,
    reach_bound_m: f64,
    ik_iterations: usize,
}

#[derive(Serialize)]
struct RobotRecord<'a> {
    robot: &'static str,
    urdf_sha256: String,
    /// `p_base = scale · R · p_person + translation`, R as a quaternion [w, x, y, z].
    frame_rotation_wxyz: [f64; 4],
    frame_translation: [f64; 3],
    frame_scale: f64,
    /// Initial and first-path configurations and the move between them (the task starts after it).
    approach: &'a Approach,
    /// `within_limits` (motions slowed where needed) or `as_generated`.
    timing: Timing,
    joint_names: Vec<String>,
    motions: Vec<MotionRow<'a>>,
}

impl RobotRun {
    /// The `robot` entry of `cdsp.replay` (JSON).
    pub fn record(&self) -> Result<String, serde_json::Error> {
        let q = self.frame.rotation;
        let motions = self
            .motions
            .iter()
            .map(|m| {
                let r = &m.path.report;
                MotionRow {
                    rollout: m.rollout,
                    label: &m.label,
                    arm: m.side.to_string(),
                    samples: m.stamps_ns.len(),
                    worst_position_error_m: r.worst_position_error,
                    worst_position_index: r.worst_position_index,
                    worst_axis_error: r.worst_axis_error,
                    peak_speeds: r
                        .speeds
                        .iter()
                        .map(|s| SpeedRow {
                            joint: &s.joint,
                            peak_rad_s: s.peak,
                            limit_rad_s: s.limit,
                            ratio: s.ratio(),
                        })
                        .collect(),
                    too_fast: r.too_fast().map(|s| s.joint.as_str()).collect(),
                    slowed_by: m.slowed_by,
                    rollout_pace_peak_ratio: m.rollout_pace_peak_ratio,
                    outside_working_box: m.reach.outside_box.len(),
                    farthest_from_shoulder_m: m.reach.farthest,
                    reach_bound_m: m.reach.radius,
                    ik_iterations: r.iterations,
                }
            })
            .collect();
        serde_json::to_string(&RobotRecord {
            robot: "baxter",
            urdf_sha256: contract::sha256_hex(self.urdf.text().as_bytes()),
            frame_rotation_wxyz: [q.w, q.i, q.j, q.k],
            frame_translation: self.frame.translation.into(),
            frame_scale: self.frame.scale,
            approach: &self.approach,
            timing: self.timing,
            joint_names: baxter::all_joint_names(),
            motions,
        })
    }
}

fn transform(header: &Header, child: &str, iso: &Isometry3<f64>) -> TransformStamped {
    let q = iso.rotation;
    TransformStamped {
        header: header.clone(),
        child_frame_id: child.to_string(),
        translation: iso.translation.vector.into(),
        rotation: [q.i, q.j, q.k, q.w],
    }
}

fn point(stamp_ns: u64, frame: &str, p: &Point3<f64>) -> PointStamped {
    PointStamped {
        header: Header::new(stamp_ns, frame),
        point: [p.x, p.y, p.z],
    }
}

/// Writes the robot channels of `run` into `w`: the description at the first stamp, then per state its joint
/// state, its link transforms and the moving arm's target and gripper positions.
pub fn write_robot<W: Write + Seek>(
    w: &mut Ros2McapWriter<W>,
    run: &RobotRun,
) -> Result<(), SinkError> {
    let states = run.states();
    w.declare::<StringMsg>(topics::ROBOT_DESCRIPTION)?;
    w.declare::<JointState>(topics::JOINT_STATES)?;
    w.declare::<TfMessage>(topics::TF)?;
    for side in Side::BOTH {
        w.declare::<PointStamped>(&target_topic(side))?;
        w.declare::<PointStamped>(&gripper_topic(side))?;
    }
    let first = states.first().map_or(0, |s| s.stamp_ns);
    w.write(
        topics::ROBOT_DESCRIPTION,
        first,
        &StringMsg {
            data: run.urdf.text().to_string(),
        },
    )?;
    let names = baxter::all_joint_names();
    let mut poses: Vec<Vec<Isometry3<f64>>> = run
        .chains
        .iter()
        .map(|c| vec![Isometry3::identity(); c.links().len()])
        .collect();
    for state in &states {
        let t = state.stamp_ns;
        let header = Header::new(t, baxter::BASE_LINK);
        w.write(
            topics::JOINT_STATES,
            t,
            &JointState {
                header: header.clone(),
                name: names.clone(),
                position: state.positions.to_vec(),
                velocity: state.velocities.to_vec(),
                effort: Vec::new(),
            },
        )?;
        let mut transforms = Vec::new();
        for (i, chain) in run.chains.iter().enumerate() {
            chain
                .joint_transforms_into(&state.positions[7 * i..7 * i + 7], &mut poses[i])
                .expect("a Baxter arm chain has 7 joints (checked when it was built)");
            for (link, iso) in chain.links().iter().zip(&poses[i]) {
                transforms.push(transform(&Header::new(t, &link.parent), &link.name, iso));
            }
        }
        w.write(topics::TF, t, &TfMessage { transforms })?;
        let Some((m, s)) = state.sample else {
            continue;
        };
        let motion = &run.motions[m];
        w.write(
            &target_topic(motion.side),
            t,
            &point(t, baxter::BASE_LINK, &motion.path.targets[s]),
        )?;
        w.write(
            &gripper_topic(motion.side),
            t,
            &point(t, baxter::BASE_LINK, &motion.path.reached[s]),
        )?;
    }
    Ok(())
}

/// Writes the replay with the robot channels to `path` atomically, refusing to overwrite any of `inputs`.
pub fn save(
    replay: &Replay,
    run: &RobotRun,
    path: &Path,
    inputs: &[&Path],
) -> Result<(), SinkError> {
    let out = AtomicOutput::create(path, inputs)?;
    let mut w = Ros2McapWriter::new(out)?;
    mcap_sink::write_channels(&mut w, replay)?;
    write_robot(&mut w, run)?;
    let mut meta = mcap_sink::metadata(replay)?;
    meta.insert("robot".into(), run.record()?);
    w.metadata(topics::METADATA_REPLAY, meta)?;
    w.finish()?.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_configurations_parse_and_mirror() {
        assert_eq!("neutral".parse::<Initial>().unwrap(), Initial::neutral());
        let q = "0.1,-0.2,0.3,1.0,-0.5,0.6,0.7".parse::<Initial>().unwrap();
        assert_eq!(q.left, [0.1, -0.2, 0.3, 1.0, -0.5, 0.6, 0.7]);
        assert_eq!(q.right, [-0.1, -0.2, -0.3, 1.0, 0.5, 0.6, -0.7]);
        let both: Vec<String> = (0..14).map(|k| (k as f64 / 10.0).to_string()).collect();
        let q = both.join(",").parse::<Initial>().unwrap();
        assert_eq!(q.right[0], 0.7);
        for bad in ["", "1,2", "a,b,c,d,e,f,g", "0,0,0,0,0,0,NaN", "home"] {
            assert!(bad.parse::<Initial>().is_err(), "{bad:?} accepted");
        }
    }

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
