//! Writing a [`RobotRun`] into the replay's MCAP: the robot channels and the `robot` entry of the
//! `cdsp.replay` metadata.

use super::{gripper_topic, target_topic, Approach, RobotRun, Timing};
use crate::generate::Replay;
use crate::mcap_sink::{self, SinkError};
use contract::msgs::{Header, JointState, PointStamped, StringMsg, TfMessage, TransformStamped};
use contract::{topics, AtomicOutput, Ros2McapWriter};
use nalgebra::{Isometry3, Point3};
use robot::baxter::{self, Side};
use serde::Serialize;
use std::io::{Seek, Write};
use std::path::Path;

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
