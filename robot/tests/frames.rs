//! `robot_from_person.toml` frames and the reach check of a mapped task.

mod common;

use common::*;
use nalgebra::{Point3, Vector3};
use robot::baxter::{self, Side};
use robot::{check_reach, Frame, FrameError};
use std::path::Path;

fn parse(text: &str) -> Result<Frame, FrameError> {
    Frame::from_toml(text, Path::new("robot_from_person.toml"))
}

#[test]
fn rpy_quaternion_and_matrix_give_the_same_frame() {
    let rpy = parse("translation = [0.6, 0.3, 0.1]\nscale = 0.5\n[rotation]\nrpy = [0.0, 0.0, 1.5707963267948966]\n").unwrap();
    let quat = parse(
        "translation = [0.6, 0.3, 0.1]\nscale = 0.5\n[rotation]\nquaternion = [0.7071067811865476, 0.0, 0.0, 0.7071067811865476]\n",
    )
    .unwrap();
    let matrix =
        parse("translation = [0.6, 0.3, 0.1]\nscale = 0.5\n[rotation]\nmatrix = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]\n").unwrap();
    let p = Point3::new(1.0, 2.0, 3.0);
    // 90° about z takes (1, 2, 3) to (-2, 1, 3); scaled by 0.5 and shifted.
    let expect = Point3::new(0.6 - 1.0, 0.3 + 0.5, 0.1 + 1.5);
    for f in [rpy, quat, matrix] {
        assert!((f.apply(&p) - expect).norm() < 1e-12, "{}", f.apply(&p));
        assert!((f.apply_vector(&Vector3::x()) - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12);
    }
    // Rotation and scale are optional.
    let shift = parse("translation = [1, 2, 3]").unwrap();
    assert_eq!(shift.apply(&Point3::origin()), Point3::new(1.0, 2.0, 3.0));
}

#[test]
fn a_rotation_that_is_not_orthonormal_is_not_a_rigid_transform() {
    let sheared = parse(
        "translation = [0, 0, 0]\n[rotation]\nmatrix = [[1, 0.2, 0], [0, 1, 0], [0, 0, 1]]\n",
    )
    .unwrap_err();
    assert!(matches!(sheared, FrameError::NotRigid { .. }));
    let msg = sheared.to_string();
    assert!(msg.starts_with("frame file robot_from_person.toml: not a rigid transform: rotation matrix is not orthonormal"), "{msg}");
    let scaled =
        parse("translation = [0, 0, 0]\n[rotation]\nmatrix = [[2, 0, 0], [0, 2, 0], [0, 0, 2]]\n")
            .unwrap_err();
    assert!(
        scaled.to_string().contains("not a rigid transform"),
        "{scaled}"
    );
    let mirror =
        parse("translation = [0, 0, 0]\n[rotation]\nmatrix = [[1, 0, 0], [0, -1, 0], [0, 0, 1]]\n")
            .unwrap_err();
    assert!(
        mirror
            .to_string()
            .contains("not a rigid transform: rotation matrix has determinant -1"),
        "{mirror}"
    );
    let quat =
        parse("translation = [0, 0, 0]\n[rotation]\nquaternion = [1, 1, 0, 0]\n").unwrap_err();
    assert!(
        quat.to_string()
            .contains("not a rigid transform: quaternion"),
        "{quat}"
    );
    let scale = parse("translation = [0, 0, 0]\nscale = -1\n").unwrap_err();
    assert!(
        scale
            .to_string()
            .contains("not a rigid transform: scale -1 must be a positive number"),
        "{scale}"
    );
}

#[test]
fn malformed_frame_files_are_clear_errors() {
    let two =
        parse("translation = [0, 0, 0]\n[rotation]\nrpy = [0, 0, 0]\nquaternion = [1, 0, 0, 0]\n")
            .unwrap_err();
    assert!(
        two.to_string()
            .contains("exactly one of rpy, quaternion or matrix"),
        "{two}"
    );
    let typo = parse("translaton = [0, 0, 0]\n").unwrap_err();
    assert!(typo.to_string().contains("translaton"), "{typo}");
    let short = parse("translation = [0, 0]\n").unwrap_err();
    assert!(matches!(short, FrameError::Parse { .. }), "{short}");
    let missing = Frame::load(Path::new("/nonexistent/robot_from_person.toml")).unwrap_err();
    assert!(
        missing
            .to_string()
            .starts_with("cannot read frame file /nonexistent/robot_from_person.toml"),
        "{missing}"
    );
}

#[test]
fn a_frame_file_loads_from_disk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot_from_person.toml");
    std::fs::write(
        &path,
        "translation = [0.6, 0.35, 0.05]\n[rotation]\nrpy = [0, 0, 0]\n",
    )
    .unwrap();
    let f = Frame::load(&path).unwrap();
    assert_eq!(f.apply(&Point3::origin()), Point3::new(0.6, 0.35, 0.05));
}

#[test]
fn reach_check_of_a_mapped_task() {
    let urdf = baxter::bundled_urdf();
    let chain = baxter::arm_chain(&urdf, Side::Left).unwrap();
    let b = Side::Left.working_box();
    // A 30 cm person-frame reach, mapped into the middle of the working box: inside, and reachable.
    let task: Vec<Point3<f64>> = (0..=10)
        .map(|k| Point3::new(0.0, 0.03 * k as f64, 0.0))
        .collect();
    let frame = Frame {
        translation: b.center().coords - Vector3::new(0.0, 0.15, 0.0),
        ..Frame::identity()
    };
    let mapped: Vec<Point3<f64>> = task.iter().map(|p| frame.apply(p)).collect();
    let report = check_reach(&chain, &b, &mapped).unwrap();
    assert!(report.outside_box.is_empty() && report.farthest < report.radius);
    // Shifted 0.3 m up it leaves the comfortable box (a warning, with the points named) but stays reachable ...
    let high: Vec<Point3<f64>> = mapped
        .iter()
        .map(|p| p + Vector3::new(0.0, 0.0, 0.3))
        .collect();
    assert_eq!(
        check_reach(&chain, &b, &high).unwrap().outside_box,
        (0..=10).collect::<Vec<_>>()
    );
    // ... while a frame that puts it 2 m away is out of reach, an error naming the first point.
    let far: Vec<Point3<f64>> = mapped
        .iter()
        .map(|p| p + Vector3::new(2.0, 0.0, 0.0))
        .collect();
    let err = check_reach(&chain, &b, &far).unwrap_err();
    assert_eq!(err.beyond.len(), 11);
    assert!(
        err.to_string()
            .starts_with("11 of 11 task points lie beyond the reach of `left_gripper`"),
        "{err}"
    );
    // The bound is sound: no random configuration puts the gripper beyond it.
    let bound = chain.reach_bound();
    let farthest = random_configs(&chain, 2000, 5)
        .iter()
        .map(|q| (iso_position(&chain.tip_pose(q).unwrap()) - bound.center).norm())
        .fold(0.0, f64::max);
    assert!(farthest <= bound.radius, "{farthest} > {}", bound.radius);
}

#[test]
fn working_boxes_mirror_and_names_parse() {
    let (l, r) = (Side::Left.working_box(), Side::Right.working_box());
    assert_eq!(
        (l.min.x, l.max.x, l.min.z, l.max.z),
        (0.40, 0.80, -0.20, 0.30)
    );
    assert_eq!(
        (l.min.y, l.max.y, r.min.y, r.max.y),
        (0.0, 0.70, -0.70, 0.0)
    );
    assert_eq!("left".parse::<Side>().unwrap(), Side::Left);
    assert_eq!(
        "middle".parse::<Side>().unwrap_err().to_string(),
        "unknown Baxter arm `middle`; arms are: left, right"
    );
    assert_eq!(
        baxter::mirror(&baxter::mirror(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7])),
        [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    );
    assert_eq!(
        baxter::mirror(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]),
        [-0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7]
    );
}
