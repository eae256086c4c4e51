//! Forward kinematics of the bundled Baxter URDF against the DH table of docs/robot.md ("Baxter facts") and against Rethink's own
//! URDF, and URDF/chain errors.

mod common;

use common::*;
use nalgebra::{Isometry3, Point3};
use robot::baxter::{self, Side};
use robot::{Urdf, UrdfError};

fn rethink(test: &str) -> Option<Urdf> {
    let path = rethink_urdf_path(test)?;
    Some(Urdf::from_file(&path).expect("Rethink's URDF (with package:// meshes) parses"))
}

#[test]
fn fk_matches_the_dh_table_over_1000_random_configurations() {
    let urdf = baxter::bundled_urdf();
    for side in Side::BOTH {
        let chain = baxter::hand_chain(&urdf, side).unwrap();
        let mut worst_p: f64 = 0.0;
        let mut worst_r: f64 = 0.0;
        for q in random_configs(&chain, 1000, 6) {
            let fk = chain.tip_pose(&q).unwrap().to_homogeneous();
            let dh = dh_hand(side, &q);
            worst_p = worst_p.max((position(&fk) - position(&dh)).norm());
            // The DH frame 7 and the URDF hand frame coincide in orientation too (checked, not assumed).
            worst_r = worst_r.max(
                (fk.fixed_view::<3, 3>(0, 0) - dh.fixed_view::<3, 3>(0, 0))
                    .abs()
                    .max(),
            );
        }
        println!("{side}: worst hand position difference {worst_p:.3e} m, rotation entries {worst_r:.3e}");
        assert!(worst_p < 1e-9, "{side} hand differs from DH by {worst_p} m");
        assert!(
            worst_r < 1e-9,
            "{side} hand orientation differs from DH by {worst_r}"
        );
    }
}

#[test]
fn neutral_pose_puts_each_hand_where_the_facts_say() {
    let urdf = baxter::bundled_urdf();
    let left = baxter::hand_chain(&urdf, Side::Left)
        .unwrap()
        .tip_pose(&baxter::NEUTRAL)
        .unwrap();
    let right = baxter::hand_chain(&urdf, Side::Right)
        .unwrap()
        .tip_pose(&baxter::NEUTRAL)
        .unwrap();
    // DH of docs/robot.md at the neutral pose, computed independently in tests/common.rs ...
    let expect_left = position(&dh_hand(Side::Left, &baxter::NEUTRAL));
    assert!((iso_position(&left) - expect_left).norm() < 1e-9);
    // ... and written out, so a change to the DH helper would show here too.
    assert!(
        (expect_left - Point3::new(0.633928, 0.828931, 0.219351)).norm() < 1e-6,
        "{expect_left}"
    );
    // The neutral right hand is the left one mirrored in the x-z plane (twist joints are 0 at neutral).
    let mirrored = Point3::new(left.translation.x, -left.translation.y, left.translation.z);
    assert!((iso_position(&right) - mirrored).norm() < 1e-12);
    // Gripper end point: 0.025 m along the hand's z axis, which points mostly down at neutral.
    let gripper = baxter::arm_chain(&urdf, Side::Left)
        .unwrap()
        .tip_pose(&baxter::NEUTRAL)
        .unwrap();
    let along = left.rotation * nalgebra::Vector3::z() * 0.025;
    assert!((iso_position(&gripper) - (iso_position(&left) + along)).norm() < 1e-12);
    assert!((left.rotation * nalgebra::Vector3::z()).z < -0.99);
}

#[test]
fn mirroring_a_left_configuration_mirrors_the_right_hand() {
    let urdf = baxter::bundled_urdf();
    let (left, right) = (
        baxter::arm_chain(&urdf, Side::Left).unwrap(),
        baxter::arm_chain(&urdf, Side::Right).unwrap(),
    );
    let mut worst: f64 = 0.0;
    for q in random_configs(&left, 500, 11) {
        let q: [f64; 7] = q.try_into().unwrap();
        let m = baxter::mirror(&q);
        assert!(
            right.within_limits(&m),
            "mirrored configuration leaves the limits"
        );
        let l = left.tip_pose(&q).unwrap().translation.vector;
        let r = right.tip_pose(&m).unwrap().translation.vector;
        worst = worst.max((r - nalgebra::Vector3::new(l.x, -l.y, l.z)).norm());
    }
    // The mounts are mirrored exactly (yaw ±0.7854, y ±0.219645), so only rounding remains.
    assert!(worst < 1e-12, "mirror error {worst}");
}

#[test]
fn agrees_with_rethinks_urdf_on_hand_and_gripper_frames() {
    let ours = baxter::bundled_urdf();
    let Some(theirs) = rethink("agrees_with_rethinks_urdf_on_hand_and_gripper_frames") else {
        return;
    };
    for side in Side::BOTH {
        for tip in [side.hand_link(), side.gripper_link()] {
            let a = ours.chain("base", &tip).unwrap();
            let b = theirs.chain("base", &tip).unwrap();
            assert_eq!(a.joint_names(), b.joint_names());
            let mut worst_p: f64 = 0.0;
            let mut worst_r: f64 = 0.0;
            for q in random_configs(&a, 1000, 21) {
                let (pa, pb): (Isometry3<f64>, Isometry3<f64>) =
                    (a.tip_pose(&q).unwrap(), b.tip_pose(&q).unwrap());
                worst_p = worst_p.max((pa.translation.vector - pb.translation.vector).norm());
                worst_r = worst_r.max(pa.rotation.angle_to(&pb.rotation));
            }
            println!(
                "{tip}: ours vs Rethink worst position {worst_p:.3e} m, rotation {worst_r:.3e} rad"
            );
            // Rethink writes pi/2 as 1.57079632679 (4.9e-12 short); over ~1.3 m of arm that is a few 1e-11 m.
            assert!(worst_p < 1e-10, "{tip}: {worst_p} m");
            assert!(worst_r < 1e-10, "{tip}: {worst_r} rad");
        }
        // Same limits (both print Rethink's values).
        let (a, b) = (
            baxter::arm_chain(&ours, side).unwrap(),
            baxter::arm_chain(&theirs, side).unwrap(),
        );
        for (ja, jb) in a.joints().iter().zip(b.joints()) {
            assert_eq!(ja.limits, jb.limits, "{}", ja.name);
        }
    }
}

#[test]
#[allow(clippy::approx_constant)] // docs/robot.md's table prints -1.5708 for w1's lower limit
fn joint_limits_and_names_follow_design() {
    let urdf = baxter::bundled_urdf();
    let chain = baxter::arm_chain(&urdf, Side::Right).unwrap();
    let names: Vec<String> = chain.joint_names();
    assert_eq!(
        names,
        ["right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2"]
    );
    // docs/robot.md's table (rounded to its printed digits).
    let table = [
        (-1.70168, 1.70168, 1.5),
        (-2.147, 1.047, 1.5),
        (-3.05418, 3.05418, 1.5),
        (-0.05, 2.618, 1.5),
        (-3.059, 3.059, 4.0),
        (-1.5708, 2.094, 4.0),
        (-3.059, 3.059, 4.0),
    ];
    for (j, (lo, hi, v)) in chain.joints().iter().zip(table) {
        assert!(
            (j.limits.lower - lo).abs() < 1e-5 && (j.limits.upper - hi).abs() < 1e-5,
            "{}",
            j.name
        );
        assert_eq!(j.limits.velocity, v, "{}", j.name);
        assert_eq!(j.axis.into_inner(), nalgebra::Vector3::z());
    }
    assert!(chain.within_limits(&baxter::NEUTRAL));
}

#[test]
fn link_poses_cover_every_link_and_end_at_the_tip() {
    let urdf = baxter::bundled_urdf();
    let chain = baxter::arm_chain(&urdf, Side::Left).unwrap();
    let names: Vec<&str> = chain.links().iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "torso",
            "left_arm_mount",
            "left_upper_shoulder",
            "left_lower_shoulder",
            "left_upper_elbow",
            "left_lower_elbow",
            "left_upper_forearm",
            "left_lower_forearm",
            "left_wrist",
            "left_hand",
            "left_gripper_base",
            "left_gripper"
        ]
    );
    for q in random_configs(&chain, 50, 3) {
        let poses = chain.link_poses(&q).unwrap();
        let tip = chain.tip_pose(&q).unwrap();
        assert!((poses.last().unwrap().translation.vector - tip.translation.vector).norm() < 1e-14);
        // Each link pose relative to its parent's is the URDF joint transform: check the wrist -> hand offset.
        let (wrist, hand) = (poses[8], poses[9]);
        let rel = wrist.inverse() * hand;
        assert!(
            (rel.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 0.11355)).norm() < 1e-12
        );
        // The s1 joint frame does not depend on s1 itself (it moves its child): upper_shoulder pose depends on s0 only.
        let mut q2 = q.clone();
        q2[1] += 0.3;
        let poses2 = chain.link_poses(&q2).unwrap();
        assert!((poses2[2].translation.vector - poses[2].translation.vector).norm() < 1e-15);
        assert!((poses2[3].translation.vector - poses[3].translation.vector).norm() < 1e-15);
    }
    // Parent -> child transforms, as /tf carries them: the s0 joint is its origin times Rz(q0), the hand is 0.11355
    // above the wrist, and composing them all gives back the tip.
    let q = random_configs(&chain, 1, 4).remove(0);
    let mut local = vec![nalgebra::Isometry3::identity(); chain.links().len()];
    chain.joint_transforms_into(&q, &mut local).unwrap();
    let s0 = nalgebra::Isometry3::translation(0.055695, 0.0, 0.011038)
        * nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), q[0]);
    assert!(
        (local[2].to_homogeneous() - s0.to_homogeneous())
            .abs()
            .max()
            < 1e-15
    );
    assert!(
        (local[9].translation.vector - nalgebra::Vector3::new(0.0, 0.0, 0.11355)).norm() < 1e-15
    );
    let composed = local
        .iter()
        .fold(nalgebra::Isometry3::identity(), |acc, t| acc * t);
    assert!(
        (composed.translation.vector - chain.tip_pose(&q).unwrap().translation.vector).norm()
            < 1e-14
    );
    assert_eq!(baxter::all_joint_names()[..7], Side::Left.joint_names());
    assert_eq!(baxter::all_joint_names()[7..], Side::Right.joint_names());
    let wrong = chain.tip_pose(&[0.0; 6]).unwrap_err();
    assert_eq!(
        wrong.to_string(),
        "chain `base` -> `left_gripper` has 7 actuated joints, got 6 joint values"
    );
}

#[test]
fn missing_link_lists_what_exists() {
    let urdf = baxter::bundled_urdf();
    let err = urdf.chain("base", "left_grip").unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, UrdfError::MissingLink { .. }));
    assert!(
        msg.starts_with(
            "URDF has no link `left_grip`; links are: base, torso, head, left_arm_mount"
        ),
        "{msg}"
    );
    assert!(msg.contains("left_gripper"));
}

#[test]
fn a_non_serial_path_is_refused() {
    let urdf = baxter::bundled_urdf();
    // left_hand -> right_hand would go up to the torso and down again.
    let err = urdf.chain("left_hand", "right_hand").unwrap_err();
    assert!(matches!(err, UrdfError::NoChain { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("`left_hand` is not an ancestor of `right_hand`"),
        "{msg}"
    );
    assert!(
        msg.contains("right_wrist") && msg.contains("torso, base"),
        "{msg}"
    );
    // Upwards is not a chain either.
    assert!(matches!(
        urdf.chain("left_hand", "base"),
        Err(UrdfError::NoChain { .. })
    ));
}

#[test]
fn a_urdf_without_the_arm_chain_is_refused() {
    // A plausible robot without Baxter's arm names.
    let text = r#"<robot name="two_link">
      <link name="base"/><link name="l1"/><link name="left_gripper"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="j2" type="fixed"><parent link="l1"/><child link="left_gripper"/><origin xyz="0.5 0 0"/></joint>
    </robot>"#;
    let urdf = Urdf::parse(text).unwrap();
    let err = baxter::arm_chain(&urdf, Side::Left).unwrap_err();
    assert!(
        err.to_string()
            .contains("does not have Baxter's left arm joints"),
        "{err}"
    );
    let err = baxter::arm_chain(&urdf, Side::Right).unwrap_err();
    assert!(err.to_string().contains("no link `right_gripper`"), "{err}");
    // The generic chain works: a 0.5 m link turning about z.
    let chain = urdf.chain("base", "left_gripper").unwrap();
    let p = chain.tip_pose(&[std::f64::consts::FRAC_PI_2]).unwrap();
    assert!((p.translation.vector - nalgebra::Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-15);
}

#[test]
fn bad_urdf_files_are_clear_errors() {
    assert!(matches!(
        Urdf::parse("<robot name=\"x\"><link name="),
        Err(UrdfError::Parse(_))
    ));
    assert!(matches!(
        Urdf::parse("not xml at all"),
        Err(UrdfError::Parse(_))
    ));
    let missing = Urdf::from_file(std::path::Path::new("/nonexistent/baxter.urdf")).unwrap_err();
    assert!(
        missing
            .to_string()
            .starts_with("cannot read URDF /nonexistent/baxter.urdf"),
        "{missing}"
    );
    let two_parents = r#"<robot name="x"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="ja" type="fixed"><parent link="a"/><child link="c"/></joint>
      <joint name="jb" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#;
    let err = Urdf::parse(two_parents)
        .unwrap()
        .chain("a", "c")
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "URDF is not a tree: link `c` is the child of several joints (ja, jb)"
    );
    let floating = r#"<robot name="x"><link name="a"/><link name="b"/>
      <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>"#;
    let err = Urdf::parse(floating).unwrap().chain("a", "b").unwrap_err();
    assert!(
        err.to_string()
            .contains("joint `free` on the chain is floating"),
        "{err}"
    );
    let zero_axis = r#"<robot name="x"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let err = Urdf::parse(zero_axis).unwrap().chain("a", "b").unwrap_err();
    assert_eq!(err.to_string(), "joint `j`: axis is the zero vector");
    let inverted = r#"<robot name="x"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
      <limit lower="1" upper="-1" effort="1" velocity="1"/></joint></robot>"#;
    let err = Urdf::parse(inverted).unwrap().chain("a", "b").unwrap_err();
    assert!(err.to_string().contains("do not form a range"), "{err}");
}

#[test]
fn prismatic_and_continuous_joints() {
    let text = r#"<robot name="x"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="slide" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="0 0 2"/>
        <limit lower="0" upper="0.5" effort="1" velocity="0.1"/></joint>
      <joint name="spin" type="continuous"><parent link="b"/><child link="c"/><origin xyz="1 0 0"/>
        <axis xyz="0 0 1"/></joint></robot>"#;
    let chain = Urdf::parse(text).unwrap().chain("a", "c").unwrap();
    assert_eq!(chain.joints()[1].limits.lower, f64::NEG_INFINITY);
    let p = chain.tip_pose(&[0.25, 10.0]).unwrap();
    // The slide moves b (and the spin axis) up; the spin turns c's frame, not its origin.
    assert!((p.translation.vector - nalgebra::Vector3::new(1.0, 0.0, 0.25)).norm() < 1e-15);
    let spin = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), 10.0);
    assert!(p.rotation.angle_to(&spin) < 1e-12);
}

#[test]
fn the_bundled_urdf_renders_without_meshes() {
    let urdf = baxter::bundled_urdf();
    let robot = urdf.robot();
    let mut with_geometry = 0;
    for link in &robot.links {
        for visual in &link.visual {
            assert!(
                !matches!(visual.geometry, urdf_rs::Geometry::Mesh { .. }),
                "{} uses a mesh",
                link.name
            );
            with_geometry += 1;
        }
    }
    // Every moving link of both arms carries geometry (housing and segment).
    for side in Side::BOTH {
        for link in [
            "upper_shoulder",
            "lower_shoulder",
            "upper_elbow",
            "lower_elbow",
            "upper_forearm",
            "lower_forearm",
            "wrist",
        ] {
            let name = format!("{side}_{link}");
            let l = robot.links.iter().find(|l| l.name == name).unwrap();
            assert_eq!(l.visual.len(), 2, "{name}");
        }
    }
    assert!(with_geometry > 30);
    assert_eq!(urdf.text(), baxter::URDF);
}
