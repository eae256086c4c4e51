//! The robot run in Rerun (the Baxter layout of `viewer_blueprints`):
//!
//! - `world/robot` is the robot's base frame placed in the model's (person) frame by the inverse of the
//!   person → robot [`Frame`], so the generated rollouts (`world/rollouts`, person frame) lie on the arm's target
//!   paths;
//! - below it, one entity per URDF link, nested along the link tree (`world/robot/base/torso/left_arm_mount/
//!   left_upper_shoulder/...`), each with its link's primitive visuals (static) and its transform relative to its
//!   parent link: static for fixed joints (and for joints no arm chain drives, at q = 0), one row per published
//!   joint state for the arm joints, on the `robot_time` timeline;
//! - `world/robot/paths/<m>/target` and `.../gripper`: per motion, the generated path mapped into the base frame
//!   and where the gripper actually is (forward kinematics of the solved joints), so IK error is visible;
//! - `robot/joints/<joint>`: every joint angle over `robot_time`, with its limits as two constant lines;
//! - `robot/report`: the per-motion report lines as markdown.
//!
//! `robot_time` is the clock of `/robot/joint_states` (stamp − first stamp, i.e. from the start of the
//! approach): task segments run one after another on it, where the rollouts' `step` timeline starts every
//! rollout at 0. Everything large goes out column by column (`send_columns`).

use super::{RobotRun, RobotState};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use re_sdk::{log::TimeColumn, EntityPath, EntityPathPart, RecordingStream, RecordingStreamResult};
use re_sdk_types::archetypes::{
    Boxes3D, Capsules3D, Cylinders3D, Ellipsoids3D, LineStrips3D, Scalars, SeriesLines,
    TextDocument, Transform3D,
};
use re_sdk_types::components::FillMode;
use robot::baxter;
use robot::urdf_rs;
use robot::Frame;
use std::collections::HashMap;
use std::fmt::Write as _;
use viewer_blueprints::entities::{self, timelines};
use viewer_blueprints::logging::color;

/// Parent of the per-motion target and gripper paths (below the robot's base frame).
pub const PATHS: &str = "world/robot/paths";

/// Logs the whole run: link tree with geometry and motion, paths, joint series and the report.
pub fn log_robot(rec: &RecordingStream, run: &RobotRun) -> RecordingStreamResult<()> {
    let states = run.states();
    let origin = states.first().map_or(0, |s| s.stamp_ns);
    let time = || {
        TimeColumn::new_duration_nanos(
            timelines::ROBOT_TIME,
            states.iter().map(|s| (s.stamp_ns - origin) as i64),
        )
    };
    rec.log_static(entities::ROBOT, &base_in_world(&run.frame))?;
    let tree = LinkTree::new(run.urdf.robot());
    let meshes = log_links(rec, &tree, run, &states, &time)?;
    log_paths(rec, run)?;
    log_joint_series(rec, run, &states, &time)?;
    log_report(rec, run, meshes)
}

/// The robot base frame in the world (person) frame: the inverse of `p_base = s·R·p + t`, i.e.
/// `p = (1/s)·R⁻¹·p_base − (1/s)·R⁻¹·t` (Rerun applies scale, then rotation, then translation).
fn base_in_world(frame: &Frame) -> Transform3D {
    let inv = frame.rotation.inverse();
    let t = -(inv * frame.translation) / frame.scale;
    let q = quat(&inv);
    let transform = Transform3D::from_translation_rotation(f32v(&t), q);
    if frame.scale == 1.0 {
        transform
    } else {
        transform.with_scale(re_sdk_types::components::Scale3D::uniform(
            (1.0 / frame.scale) as f32,
        ))
    }
}

fn f32v(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quat(q: &UnitQuaternion<f64>) -> re_sdk_types::datatypes::Quaternion {
    re_sdk_types::datatypes::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [roll, pitch, yaw] = p.rpy.0;
    // URDF rpy is extrinsic x-y-z: R = Rz(yaw) Ry(pitch) Rx(roll), nalgebra's from_euler_angles.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

fn transform(iso: &Isometry3<f64>) -> Transform3D {
    Transform3D::from_translation_rotation(f32v(&iso.translation.vector), quat(&iso.rotation))
}

/// Every link's entity path (its chain of ancestors below `world/robot`) and the joint it hangs from.
struct LinkTree<'a> {
    robot: &'a urdf_rs::Robot,
    parent_joint: HashMap<&'a str, &'a urdf_rs::Joint>,
}

impl<'a> LinkTree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Self {
        let parent_joint = robot
            .joints
            .iter()
            .map(|j| (j.child.link.as_str(), j))
            .collect();
        Self {
            robot,
            parent_joint,
        }
    }

    /// `world/robot/<root>/.../<link>`; `None` for a link on a cycle (not a tree: nothing to draw it from).
    fn path(&self, link: &str) -> Option<EntityPath> {
        let mut names = vec![link.to_string()];
        let mut at = link;
        while let Some(j) = self.parent_joint.get(at) {
            if names.len() > self.robot.joints.len() {
                return None;
            }
            at = &j.parent.link;
            names.push(at.to_string());
        }
        let parts = ["world", "robot"]
            .into_iter()
            .map(EntityPathPart::from)
            .chain(names.into_iter().rev().map(EntityPathPart::from))
            .collect::<Vec<_>>();
        Some(EntityPath::from(parts))
    }
}

/// Logs every link's geometry and transform; returns how many mesh visuals were left out (only primitives are
/// drawn: a user's URDF may reference meshes we do not have).
fn log_links(
    rec: &RecordingStream,
    tree: &LinkTree,
    run: &RobotRun,
    states: &[RobotState],
    time: &dyn Fn() -> TimeColumn,
) -> RecordingStreamResult<usize> {
    let materials: HashMap<&str, [f64; 4]> = tree
        .robot
        .materials
        .iter()
        .filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), c.rgba.0)))
        .collect();
    // Links moved by an arm joint: (chain, index in the chain's links) by link name.
    let mut driven: HashMap<&str, (usize, usize)> = HashMap::new();
    for (i, chain) in run.chains.iter().enumerate() {
        for (k, link) in chain.links().iter().enumerate() {
            if chain.joints().iter().any(|j| j.name == link.joint) {
                driven.insert(link.name.as_str(), (i, k));
            }
        }
    }
    let mut meshes = 0;
    for link in &tree.robot.links {
        let Some(path) = tree.path(&link.name) else {
            continue;
        };
        meshes += log_visuals(rec, &path, link, &materials)?;
        match (
            driven.get(link.name.as_str()),
            tree.parent_joint.get(link.name.as_str()),
        ) {
            (Some(_), _) => {} // logged below, one row per state
            (None, Some(joint)) => rec.log_static(path, &transform(&pose(&joint.origin)))?,
            // A root is the robot's base frame itself; the identity gives it an entity like every link.
            (None, None) => rec.log_static(path, &transform(&Isometry3::identity()))?,
        }
    }
    // Per-state transforms of the driven links, parent → child, as on /tf.
    let mut relative: Vec<Vec<Isometry3<f64>>> = run
        .chains
        .iter()
        .map(|c| vec![Isometry3::identity(); c.links().len()])
        .collect();
    let mut rows: HashMap<&str, (Vec<[f32; 3]>, Vec<re_sdk_types::datatypes::Quaternion>)> = driven
        .keys()
        .map(|&name| {
            (
                name,
                (
                    Vec::with_capacity(states.len()),
                    Vec::with_capacity(states.len()),
                ),
            )
        })
        .collect();
    for state in states {
        for (i, chain) in run.chains.iter().enumerate() {
            chain
                .joint_transforms_into(&state.positions[7 * i..7 * i + 7], &mut relative[i])
                .expect("a Baxter arm chain has 7 joints (checked when it was built)");
        }
        for (&name, &(i, k)) in &driven {
            let iso = &relative[i][k];
            let row = rows.get_mut(name).expect("every driven link has rows");
            row.0.push(f32v(&iso.translation.vector));
            row.1.push(quat(&iso.rotation));
        }
    }
    // In file order, so the recording is the same from run to run.
    for link in &tree.robot.links {
        let (Some(path), Some((translations, rotations))) =
            (tree.path(&link.name), rows.remove(link.name.as_str()))
        else {
            continue;
        };
        rec.send_columns(
            path,
            [time()],
            Transform3D::update_fields()
                .with_many_translation(translations)
                .with_many_quaternion(rotations)
                .columns_of_unit_batches()?,
        )?;
    }
    Ok(meshes)
}

/// A link's primitive visuals as Boxes3D / Cylinders3D / Capsules3D / Ellipsoids3D (static, in the link frame);
/// returns the number of mesh visuals skipped.
fn log_visuals(
    rec: &RecordingStream,
    path: &EntityPath,
    link: &urdf_rs::Link,
    materials: &HashMap<&str, [f64; 4]>,
) -> RecordingStreamResult<usize> {
    #[derive(Default)]
    struct Batch {
        centers: Vec<[f32; 3]>,
        rotations: Vec<re_sdk_types::datatypes::Quaternion>,
        sizes: Vec<[f32; 3]>,
        colors: Vec<re_sdk_types::components::Color>,
    }
    let (mut boxes, mut cylinders, mut capsules, mut spheres) = (
        Batch::default(),
        Batch::default(),
        Batch::default(),
        Batch::default(),
    );
    let mut meshes = 0;
    for visual in &link.visual {
        let at = pose(&visual.origin);
        let rgba = visual
            .material
            .as_ref()
            .and_then(|m| {
                m.color
                    .as_ref()
                    .map(|c| c.rgba.0)
                    .or_else(|| materials.get(m.name.as_str()).copied())
            })
            .unwrap_or([0.6, 0.6, 0.6, 1.0]);
        let c = rgba.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
        let color = re_sdk_types::components::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3]);
        let (batch, center, size): (&mut Batch, _, [f64; 3]) = match &visual.geometry {
            urdf_rs::Geometry::Box { size } => {
                let [x, y, z] = size.0;
                (
                    &mut boxes,
                    at.translation.vector,
                    [x / 2.0, y / 2.0, z / 2.0],
                )
            }
            urdf_rs::Geometry::Cylinder { radius, length } => (
                &mut cylinders,
                at.translation.vector,
                [*radius, *radius, *length],
            ),
            // Rerun's capsule runs from its origin along +z; URDF's is centred on the visual origin.
            urdf_rs::Geometry::Capsule { radius, length } => (
                &mut capsules,
                at.translation.vector - at.rotation * Vector3::new(0.0, 0.0, length / 2.0),
                [*radius, *radius, *length],
            ),
            urdf_rs::Geometry::Sphere { radius } => (
                &mut spheres,
                at.translation.vector,
                [*radius, *radius, *radius],
            ),
            urdf_rs::Geometry::Mesh { .. } => {
                meshes += 1;
                continue;
            }
        };
        batch.centers.push(f32v(&center));
        batch.rotations.push(quat(&at.rotation));
        batch.sizes.push(size.map(|v| v as f32));
        batch.colors.push(color);
    }
    if !boxes.centers.is_empty() {
        rec.log_static(
            path.clone(),
            &Boxes3D::from_centers_and_half_sizes(boxes.centers, boxes.sizes)
                .with_quaternions(boxes.rotations)
                .with_colors(boxes.colors)
                .with_fill_mode(FillMode::Solid),
        )?;
    }
    if !cylinders.centers.is_empty() {
        rec.log_static(
            path.clone(),
            &Cylinders3D::from_lengths_and_radii(
                cylinders.sizes.iter().map(|s| s[2]),
                cylinders.sizes.iter().map(|s| s[0]),
            )
            .with_centers(cylinders.centers)
            .with_quaternions(cylinders.rotations)
            .with_colors(cylinders.colors)
            .with_fill_mode(FillMode::Solid),
        )?;
    }
    if !capsules.centers.is_empty() {
        rec.log_static(
            path.clone(),
            &Capsules3D::from_lengths_and_radii(
                capsules.sizes.iter().map(|s| s[2]),
                capsules.sizes.iter().map(|s| s[0]),
            )
            .with_translations(capsules.centers)
            .with_quaternions(capsules.rotations)
            .with_colors(capsules.colors)
            .with_fill_mode(FillMode::Solid),
        )?;
    }
    if !spheres.centers.is_empty() {
        rec.log_static(
            path.clone(),
            &Ellipsoids3D::from_centers_and_half_sizes(spheres.centers, spheres.sizes)
                .with_quaternions(spheres.rotations)
                .with_colors(spheres.colors)
                .with_fill_mode(FillMode::Solid),
        )?;
    }
    Ok(meshes)
}

/// Motion `m`'s target path (the rollout in the base frame) and the gripper path reached.
pub fn motion_path(m: usize, label: &str) -> String {
    // A label is free text ("start 0"); an entity path part keeps letters, digits, `_` and `-`.
    let part: String = (label.chars())
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{PATHS}/{m}_{part}")
}

fn log_paths(rec: &RecordingStream, run: &RobotRun) -> RecordingStreamResult<()> {
    let strip = |points: &[nalgebra::Point3<f64>]| -> Vec<[f32; 3]> {
        points.iter().map(|p| f32v(&p.coords)).collect()
    };
    for (m, motion) in run.motions.iter().enumerate() {
        let path = motion_path(m, &motion.label);
        rec.log_static(
            format!("{path}/target"),
            &LineStrips3D::new([strip(&motion.path.targets)])
                .with_colors([color(motion.rollout)])
                .with_radii([re_sdk_types::components::Radius::new_ui_points(3.0)])
                .with_labels([format!("{} target", motion.label)]),
        )?;
        rec.log_static(
            format!("{path}/gripper"),
            &LineStrips3D::new([strip(&motion.path.reached)])
                .with_colors([re_sdk_types::components::Color::from_rgb(20, 20, 20)])
                .with_radii([re_sdk_types::components::Radius::new_ui_points(1.5)]),
        )?;
    }
    Ok(())
}

/// Every joint's angle over `robot_time`, and its lower/upper limit as constant lines over the same span.
fn log_joint_series(
    rec: &RecordingStream,
    run: &RobotRun,
    states: &[RobotState],
    time: &dyn Fn() -> TimeColumn,
) -> RecordingStreamResult<()> {
    let (Some(first), Some(last)) = (states.first(), states.last()) else {
        return Ok(());
    };
    let span = TimeColumn::new_duration_nanos(
        timelines::ROBOT_TIME,
        [0, (last.stamp_ns - first.stamp_ns) as i64],
    );
    let names = baxter::all_joint_names();
    let joints = run.chains.iter().flat_map(|c| c.joints());
    for (j, (name, joint)) in names.iter().zip(joints).enumerate() {
        let entity = entities::joint_angle(name);
        rec.log_static(
            entity.as_str(),
            &SeriesLines::new()
                .with_names([name.as_str()])
                .with_colors([color(j % 7)])
                .with_widths([2.0]),
        )?;
        rec.send_columns(
            entity.as_str(),
            [time()],
            Scalars::update_fields()
                .with_scalars(states.iter().map(|s| s.positions[j]))
                .columns_of_unit_batches()?,
        )?;
        let limits = entities::joint_limits(name);
        let faint = re_sdk_types::components::Color::from_unmultiplied_rgba(150, 150, 150, 160);
        rec.log_static(
            limits.as_str(),
            &SeriesLines::new()
                .with_names([format!("{name} lower"), format!("{name} upper")])
                .with_colors([faint, faint])
                .with_widths([1.0, 1.0]),
        )?;
        let (lo, hi) = (joint.limits.lower, joint.limits.upper);
        rec.send_columns(
            limits.as_str(),
            [span.clone()],
            Scalars::update_fields()
                .with_scalars([lo, hi, lo, hi])
                .columns([2, 2])?,
        )?;
    }
    Ok(())
}

/// The run's report as markdown: the approach, one line per motion, and what the drawing leaves out.
fn log_report(rec: &RecordingStream, run: &RobotRun, meshes: usize) -> RecordingStreamResult<()> {
    let mut md = String::from("# Robot run\n\n");
    let _ = writeln!(
        md,
        "- approach from the initial configuration: {:.2} s\n- timing: {}",
        run.approach.duration_s,
        match run.timing {
            super::Timing::WithinLimits =>
                "motions slowed where a joint would exceed its speed limit",
            super::Timing::AsGenerated =>
                "the rollouts' own pace (joints may exceed their speed limits)",
        }
    );
    for m in &run.motions {
        let _ = writeln!(md, "- {}", m.line());
        let reach = &m.reach;
        let _ = writeln!(
            md,
            "  - reach: farthest point {:.3} m from the shoulder (bound {:.3} m), {} of {} points outside the working box",
            reach.farthest,
            reach.radius,
            reach.outside_box.len(),
            reach.points
        );
        for s in m.path.report.too_fast() {
            let _ = writeln!(
                md,
                "  - **joint {} peaks at {:.2} rad/s, beyond its {:.2} rad/s limit**",
                s.joint, s.peak, s.limit
            );
        }
    }
    if meshes > 0 {
        let _ = writeln!(
            md,
            "\n{meshes} mesh visual(s) of the URDF are not drawn (only boxes, cylinders, capsules and spheres are)."
        );
    }
    rec.log_static(entities::ROBOT_REPORT, &TextDocument::from_markdown(md))
}
