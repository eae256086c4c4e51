//! The MCAP sink (profile ros2, docs/contract.md): rollout positions per step, obstacles and goals as
//! `visualization_msgs/msg/MarkerArray`, the demonstrations for comparison, an events channel and the
//! `cdsp.replay` metadata record (model sha256, every setting, the summary table, the lineage).
//!
//! A joint-space model's rollouts and demonstrations are `sensor_msgs/msg/JointState` instead (the joints'
//! names, positions and velocities: `/cdsp/rollouts/<k>/joint_state`, `/cdsp/demos/<k>/joint_state`), and it has
//! no goal markers: its goals are configurations, which the record's rows hold.

use crate::generate::{Event, Replay};
use crate::obstacles::{Scene, Shape};
use contract::msgs::cdsp::ReplayEvent;
use contract::msgs::visualization::{marker_type, ColorRgba, Marker, MarkerArray};
use contract::msgs::{Header, JointState, PointStamped, Pose};
use contract::{topics, AtomicOutput, Ros2McapWriter, WriterError};
use formats::StateSpace;
use nalgebra::UnitQuaternion;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;
use thiserror::Error;

use contract::topics::{EVENTS, GOALS};

/// Why a replay could not be written; no file appears at the output path.
#[derive(Debug, Error)]
pub enum SinkError {
    /// Writing the MCAP file failed (disk full, closed pipe, …).
    #[error(transparent)]
    Write(#[from] WriterError),
    /// The output cannot be created or committed (it names an input, its directory is missing, …).
    #[error(transparent)]
    Output(#[from] contract::OutputError),
    /// An event or a metadata value could not be encoded as JSON.
    #[error("JSON encoding failed: {0}")]
    Json(#[from] serde_json::Error),
}

const OBSTACLE_COLOR: ColorRgba = ColorRgba {
    r: 0.85,
    g: 0.25,
    b: 0.2,
    a: 0.6,
};
const INFLUENCE_COLOR: ColorRgba = ColorRgba {
    r: 0.85,
    g: 0.25,
    b: 0.2,
    a: 0.15,
};
const GOAL_COLOR: ColorRgba = ColorRgba {
    r: 0.1,
    g: 0.7,
    b: 0.2,
    a: 1.0,
};

/// Markers of a scene's obstacles (a point obstacle is drawn as its sphere of influence).
pub fn obstacle_markers(scene: &Scene, frame_id: &str) -> MarkerArray {
    let markers = scene
        .obstacles
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let base = Marker {
                header: Header::new(0, frame_id),
                ns: "obstacles".into(),
                id: k as i32,
                text: o.name.clone(),
                ..Default::default()
            };
            match &o.shape {
                Shape::Point { center } => Marker {
                    marker_type: marker_type::SPHERE,
                    pose: Pose {
                        position: *center,
                        ..Default::default()
                    },
                    scale: [2.0 * o.influence; 3],
                    color: INFLUENCE_COLOR,
                    ..base
                },
                Shape::Sphere { center, radius } => Marker {
                    marker_type: marker_type::SPHERE,
                    pose: Pose {
                        position: *center,
                        ..Default::default()
                    },
                    scale: [2.0 * radius; 3],
                    color: OBSTACLE_COLOR,
                    ..base
                },
                Shape::Box {
                    center,
                    half_size,
                    rpy,
                } => {
                    let q = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
                    Marker {
                        marker_type: marker_type::CUBE,
                        pose: Pose {
                            position: *center,
                            orientation: [q.i, q.j, q.k, q.w],
                        },
                        scale: half_size.map(|h| 2.0 * h),
                        color: OBSTACLE_COLOR,
                        ..base
                    }
                }
            }
        })
        .collect();
    MarkerArray { markers }
}

/// Event `e` of rollout `k` as a ROS message, with the sample it happened at.
fn event_message(k: usize, label: &str, e: &Event) -> (usize, ReplayEvent) {
    let index = |i: usize| u32::try_from(i).unwrap_or(u32::MAX);
    let (kind, sample, start_s, end_s, delta) = match e {
        Event::Perturbation {
            sample,
            time_s,
            delta,
        } => (
            ReplayEvent::PERTURBATION,
            *sample,
            *time_s,
            *time_s,
            delta.clone(),
        ),
        Event::Dwell {
            sample,
            from_s,
            to_s,
        } => (ReplayEvent::DWELL, *sample, *from_s, *to_s, Vec::new()),
    };
    let message = ReplayEvent {
        rollout: index(k),
        label: label.to_string(),
        kind,
        sample: index(sample),
        start_s,
        end_s,
        delta,
    };
    (sample, message)
}

/// Writes the whole replay into `w` (channels in a fixed order, messages rollout by rollout).
pub fn write_replay<W: Write + Seek>(
    w: &mut Ros2McapWriter<W>,
    replay: &Replay,
) -> Result<(), SinkError> {
    write_channels(w, replay)?;
    w.metadata(topics::METADATA_REPLAY, metadata(replay)?)?;
    Ok(())
}

/// Every channel of the replay, without the metadata record (the robot sink adds its entry to that).
pub fn write_channels<W: Write + Seek>(
    w: &mut Ros2McapWriter<W>,
    replay: &Replay,
) -> Result<(), SinkError> {
    if let StateSpace::Joints { .. } = &replay.space {
        return write_joint_channels(w, replay);
    }
    let frame = replay.frame_id.as_str();
    if replay.scene.is_some() {
        w.declare::<MarkerArray>(topics::OBSTACLES)?;
    }
    w.declare::<MarkerArray>(GOALS)?;
    for k in 0..replay.demos.len() {
        w.declare::<PointStamped>(&topics::demo_position(k))?;
    }
    for k in 0..replay.rollouts.len() {
        w.declare::<PointStamped>(&topics::rollout_position(k))?;
    }
    if let Some(scene) = &replay.scene {
        w.write(topics::OBSTACLES, 0, &obstacle_markers(scene, frame))?;
    }
    let goals = MarkerArray {
        markers: replay
            .goals()
            .iter()
            .enumerate()
            .map(|(k, g)| Marker {
                header: Header::new(0, frame),
                ns: "goals".into(),
                id: k as i32,
                marker_type: marker_type::SPHERE,
                pose: Pose {
                    position: [g[0], g[1], g[2]],
                    ..Default::default()
                },
                scale: [replay.settings.stop.goal_tolerance.max(1e-3) * 2.0; 3],
                color: GOAL_COLOR,
                ..Default::default()
            })
            .collect(),
    };
    w.write(GOALS, 0, &goals)?;
    for (k, demo) in replay.demos.iter().enumerate() {
        let topic = topics::demo_position(k);
        for (&t, p) in demo.stamps_ns.iter().zip(&demo.positions) {
            w.write(
                &topic,
                t,
                &PointStamped {
                    header: Header::new(t, &demo.frame_id),
                    point: [p[0], p[1], p[2]],
                },
            )?;
        }
    }
    for (k, r) in replay.rollouts.iter().enumerate() {
        let topic = topics::rollout_position(k);
        for (i, p) in r.positions.iter().enumerate() {
            let t = r.stamp_ns(i);
            w.write(
                &topic,
                t,
                &PointStamped {
                    header: Header::new(t, frame),
                    point: [p[0], p[1], p[2]],
                },
            )?;
        }
        for e in &r.events {
            let (sample, m) = event_message(k, &r.label, e);
            w.write(EVENTS, r.stamp_ns(sample), &m)?;
        }
    }
    Ok(())
}

/// A joint-space replay's channels: the demonstrations' and rollouts' joint states, and the events (a
/// joint-space model has no obstacles; its goals are in the record).
fn write_joint_channels<W: Write + Seek>(
    w: &mut Ros2McapWriter<W>,
    replay: &Replay,
) -> Result<(), SinkError> {
    let names: Vec<String> = (replay.space.joint_names().into_iter())
        .map(String::from)
        .collect();
    let n = replay.dim;
    for k in 0..replay.demos.len() {
        w.declare::<JointState>(&topics::demo_joint_state(k))?;
    }
    for k in 0..replay.rollouts.len() {
        w.declare::<JointState>(&topics::rollout_joint_state(k))?;
    }
    // One message refilled sample after sample: no allocation per message beyond the encoding.
    let mut m = JointState {
        header: Header::new(0, &replay.frame_id),
        name: names,
        position: vec![0.0; n],
        velocity: vec![0.0; n],
        effort: Vec::new(),
    };
    for (k, demo) in replay.demos.iter().enumerate() {
        let topic = topics::demo_joint_state(k);
        m.header.frame_id.clone_from(&demo.frame_id);
        for ((&t, p), v) in demo
            .stamps_ns
            .iter()
            .zip(&demo.positions)
            .zip(&demo.velocities)
        {
            m.header.stamp = contract::msgs::Time::from_nanos(t);
            m.position.copy_from_slice(&p.as_slice()[..n]);
            m.velocity.copy_from_slice(&v.as_slice()[..n]);
            w.write(&topic, t, &m)?;
        }
    }
    m.header.frame_id.clone_from(&replay.frame_id);
    for (k, r) in replay.rollouts.iter().enumerate() {
        let topic = topics::rollout_joint_state(k);
        for (i, (p, v)) in r.positions.iter().zip(&r.velocities).enumerate() {
            let t = r.stamp_ns(i);
            m.header.stamp = contract::msgs::Time::from_nanos(t);
            m.position.copy_from_slice(&p[..n]);
            m.velocity.copy_from_slice(&v[..n]);
            w.write(&topic, t, &m)?;
        }
        for e in &r.events {
            let (sample, event) = event_message(k, &r.label, e);
            w.write(EVENTS, r.stamp_ns(sample), &event)?;
        }
    }
    Ok(())
}

/// The `cdsp.replay` record: each entry is JSON text ([`crate::record::ReplayRecord`]).
pub fn metadata(replay: &Replay) -> Result<BTreeMap<String, String>, serde_json::Error> {
    crate::record::ReplayRecord::of(replay).to_map()
}

/// Writes `replay` to `path` atomically, refusing to overwrite any of `inputs`.
pub fn save(replay: &Replay, path: &Path, inputs: &[&Path]) -> Result<(), SinkError> {
    let out = AtomicOutput::create(path, inputs)?;
    let mut w = Ros2McapWriter::new(out)?;
    write_replay(&mut w, replay)?;
    w.finish()?.commit()?;
    Ok(())
}
