//! Damped-least-squares IK on the Baxter arms: random reachable targets, paths, limits, unreachable targets.

mod common;

use common::*;
use nalgebra::{Point3, Vector3};
use robot::baxter::{self, Side};
use robot::{ArmSolver, AxisTask, IkError, IkOptions};

fn solver(side: Side, options: IkOptions) -> ArmSolver {
    let urdf = baxter::bundled_urdf();
    ArmSolver::new(baxter::arm_chain(&urdf, side).unwrap(), options).unwrap()
}

#[test]
fn reaches_random_reachable_targets_within_1mm_and_within_limits() {
    for side in Side::BOTH {
        let mut ik = solver(side, IkOptions::default());
        let chain = ik.chain().clone();
        let targets: Vec<Point3<f64>> = random_configs(&chain, 300, 42)
            .iter()
            .map(|q| iso_position(&chain.tip_pose(q).unwrap()))
            .collect();
        let (mut failures, mut worst, mut iters) = (0, 0.0_f64, 0);
        for target in &targets {
            // Cold start from the neutral pose: the hard case (no warm start from a nearby point).
            let mut q = baxter::NEUTRAL.to_vec();
            let s = ik.solve(target, &mut q).unwrap();
            assert!(
                chain.within_limits(&q),
                "{side}: solution outside limits: {q:?}"
            );
            // The reported error is the truth: recompute it.
            let err = (iso_position(&chain.tip_pose(&q).unwrap()) - target).norm();
            assert!((err - s.position_error).abs() < 1e-12);
            iters += s.iterations;
            if err <= 1e-3 {
                worst = worst.max(err);
            } else {
                failures += 1;
                assert!(!s.reachable, "a missed target must be flagged");
            }
        }
        println!("{side}: {failures}/300 cold solves from neutral missed; worst error of the rest {worst:.2e} m; mean {} iterations", iters / 300);
        // Random configurations include awkward corners of the joint space (targets behind the robot, near the
        // torso); from a single cold start DLS can settle in a local minimum at a limit ...
        assert!(
            failures <= 6,
            "{side}: {failures} of 300 random reachable targets missed from neutral"
        );
        // ... which the restarts of solve_global (used for a path's first point) get out of: every target reached.
        for target in &targets {
            let mut q = baxter::NEUTRAL.to_vec();
            let s = ik.solve_global(target, &mut q, 32).unwrap();
            assert!(
                s.reachable && s.position_error < 1e-5 && chain.within_limits(&q),
                "{target} missed by {}",
                s.position_error
            );
        }
        assert!(worst < 1e-5);
    }
}

#[test]
fn targets_in_the_working_box_are_all_reached_from_neutral() {
    for side in Side::BOTH {
        let mut ik = solver(side, IkOptions::default());
        let b = side.working_box();
        let mut worst = 0.0_f64;
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..5 {
                    let f = |n: usize| n as f64 / 4.0;
                    let t = Point3::new(
                        b.min.x + f(i) * (b.max.x - b.min.x),
                        b.min.y + f(j) * (b.max.y - b.min.y),
                        b.min.z + f(k) * (b.max.z - b.min.z),
                    );
                    let mut q = baxter::NEUTRAL.to_vec();
                    let s = ik.solve(&t, &mut q).unwrap();
                    assert!(
                        s.reachable && ik.chain().within_limits(&q),
                        "{side}: box corner {t} missed by {}",
                        s.position_error
                    );
                    worst = worst.max(s.position_error);
                }
            }
        }
        assert!(worst < 1e-5, "{worst}");
    }
}

/// A smooth 3-D loop through the left working box, sampled at 100 Hz for 4 s.
fn loop_path(side: Side) -> (Vec<Point3<f64>>, Vec<f64>) {
    let c = side.working_box().center();
    let stamps: Vec<f64> = (0..400).map(|k| k as f64 * 0.01).collect();
    let targets = stamps
        .iter()
        .map(|t| {
            let a = std::f64::consts::TAU * t / 4.0;
            Point3::new(
                c.x + 0.15 * a.cos(),
                c.y + 0.2 * a.sin(),
                c.z + 0.1 * (2.0 * a).sin(),
            )
        })
        .collect();
    (targets, stamps)
}

#[test]
fn a_path_gives_a_smooth_trajectory_within_limits_with_a_report() {
    for side in Side::BOTH {
        let mut ik = solver(side, IkOptions::default());
        let (targets, stamps) = loop_path(side);
        let path = ik.solve_path(&targets, &stamps, &baxter::NEUTRAL).unwrap();
        assert_eq!(path.names, side.joint_names());
        assert_eq!(path.positions.len(), 400);
        assert!(path.report.unreachable.is_empty());
        assert!(
            path.report.worst_position_error < 1e-5,
            "{}",
            path.report.worst_position_error
        );
        for (q, target) in path.positions.iter().zip(&targets) {
            assert!(ik.chain().within_limits(q));
            assert!((iso_position(&ik.chain().tip_pose(q).unwrap()) - target).norm() < 1e-3);
        }
        // Smooth: after reaching the first point, no joint moves more than 0.05 rad between 10 ms samples
        // (the tip moves about 4 mm per sample).
        let max_step = path.positions[1..]
            .windows(2)
            .flat_map(|w| {
                w[1].iter()
                    .zip(&w[0])
                    .map(|(b, a)| (b - a).abs())
                    .collect::<Vec<_>>()
            })
            .fold(0.0, f64::max);
        assert!(
            max_step < 0.05,
            "{side}: joint jump of {max_step} rad between samples"
        );
        // The speed report is the largest step over its time step, recomputed here.
        for (j, speed) in path.report.speeds.iter().enumerate() {
            let peak = path
                .positions
                .windows(2)
                .map(|w| (w[1][j] - w[0][j]).abs() / 0.01)
                .fold(0.0, f64::max);
            assert!(
                (speed.peak - peak).abs() < 1e-9 * peak.max(1.0),
                "{}",
                speed.joint
            );
            assert_eq!(speed.limit, if j < 4 { 1.5 } else { 4.0 });
            assert!((path.velocities[speed.at][j].abs() - speed.peak).abs() < 1e-12);
        }
        let fastest = path.report.fastest().unwrap();
        println!(
            "{side}: fastest joint {} {:.3} rad/s (limit {}), at sample {}",
            fastest.joint, fastest.peak, fastest.limit, fastest.at
        );
        assert!(
            fastest.ratio() < 0.75,
            "{} {} rad/s",
            fastest.joint,
            fastest.peak
        );
        // A path whose targets jump 0.25 m within 10 ms needs joint speeds beyond the limits: reported, not hidden.
        let mut jumpy = targets.clone();
        for t in &mut jumpy[200..] {
            *t += Vector3::new(0.0, 0.0, -0.25);
        }
        let jump = ik.solve_path(&jumpy, &stamps, &baxter::NEUTRAL).unwrap();
        let j = jump.report.fastest().unwrap();
        assert!(
            j.at == 199 && j.ratio() > 5.0,
            "{} {} rad/s at {}",
            j.joint,
            j.peak,
            j.at
        );
        assert!(jump.report.too_fast().count() > 0);
        let rest = ik
            .solve_path(&targets, &stamps, &path.positions[0].clone())
            .unwrap();
        assert_eq!(rest.velocities.last().unwrap(), &vec![0.0; 7]);
    }
}

#[test]
fn solving_a_path_is_deterministic() {
    let (targets, stamps) = loop_path(Side::Left);
    let a = solver(Side::Left, IkOptions::default())
        .solve_path(&targets, &stamps, &baxter::NEUTRAL)
        .unwrap();
    let b = solver(Side::Left, IkOptions::default())
        .solve_path(&targets, &stamps, &baxter::NEUTRAL)
        .unwrap();
    assert_eq!(a, b);
}

#[test]
fn unreachable_points_are_flagged_as_segments_not_jumped_over() {
    let mut ik = solver(Side::Left, IkOptions::default());
    let c = Side::Left.working_box().center();
    // A straight line that leaves the arm's reach (2 m forward) and comes back.
    let stamps: Vec<f64> = (0..201).map(|k| k as f64 * 0.02).collect();
    let targets: Vec<Point3<f64>> = stamps
        .iter()
        .map(|t| {
            let s = 1.0 - (t - 2.0).abs() / 2.0; // 0 -> 1 -> 0
            c + Vector3::new(1.6 * s, 0.0, 0.0)
        })
        .collect();
    let err = ik
        .solve_path(&targets, &stamps, &baxter::NEUTRAL)
        .unwrap_err();
    let IkError::Unreachable { path } = &err else {
        panic!("expected Unreachable, got {err}")
    };
    let segs = &path.report.unreachable;
    assert_eq!(segs.len(), 1, "{segs:?}");
    let s = &segs[0];
    // Exactly the points beyond reach are flagged, and they form the middle of the path.
    for (k, (reached, target)) in path.reached.iter().zip(&targets).enumerate() {
        let err = (reached - target).norm();
        assert_eq!(
            (s.first..=s.last).contains(&k),
            err > 1e-3,
            "point {k}: error {err}"
        );
    }
    assert!(s.first > 20 && s.last < 180 && s.worst_error > 1.0);
    let msg = err.to_string();
    assert!(
        msg.contains(&format!("points {}..={}", s.first, s.last)) && msg.contains("out of reach"),
        "{msg}"
    );
    // The arm keeps following the closest approach and recovers once the line comes back in reach.
    assert!(path.positions.iter().all(|q| ik.chain().within_limits(q)));
    assert!((path.reached[200] - targets[200]).norm() < 1e-5);
}

#[test]
fn a_single_target_far_away_is_unreachable_not_an_error() {
    let mut ik = solver(Side::Right, IkOptions::default());
    let mut q = baxter::NEUTRAL.to_vec();
    let s = ik.solve(&Point3::new(3.0, -1.0, 0.0), &mut q).unwrap();
    assert!(!s.reachable && s.position_error > 1.0);
    assert!(ik.chain().within_limits(&q));
}

#[test]
fn gripper_pointing_down_is_held_when_asked() {
    let options = IkOptions {
        orientation: Some(AxisTask::pointing_down()),
        ..IkOptions::default()
    };
    let mut ik = solver(Side::Left, options);
    let (targets, stamps) = loop_path(Side::Left);
    let path = ik.solve_path(&targets, &stamps, &baxter::NEUTRAL).unwrap();
    let worst_axis = path.report.worst_axis_error.unwrap();
    assert!(worst_axis < 1e-3, "{worst_axis}");
    for q in &path.positions {
        let z = ik.chain().tip_pose(q).unwrap().rotation * Vector3::z();
        assert!(z.z < -0.9999, "gripper axis {z}");
    }
    assert!(path.report.worst_position_error < 1e-5);
    // Without the task the gripper tilts on the same path (the task does something).
    let free = solver(Side::Left, IkOptions::default())
        .solve_path(&targets, &stamps, &baxter::NEUTRAL)
        .unwrap();
    let tilt = free
        .positions
        .iter()
        .map(|q| 1.0 + (ik.chain().tip_pose(q).unwrap().rotation * Vector3::z()).z)
        .fold(0.0, f64::max);
    assert!(tilt > 1e-3, "{tilt}");
}

#[test]
fn malformed_input_is_an_error() {
    let mut ik = solver(Side::Left, IkOptions::default());
    let t = [Point3::new(0.6, 0.3, 0.0), Point3::new(0.6, 0.31, 0.0)];
    assert!(matches!(
        ik.solve_path(&t, &[0.0], &baxter::NEUTRAL),
        Err(IkError::StampCount {
            targets: 2,
            stamps: 1
        })
    ));
    let e = ik
        .solve_path(&t, &[0.0, 0.0], &baxter::NEUTRAL)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "time stamps must increase strictly: stamp 1 is 0 s after 0 s"
    );
    assert!(matches!(
        ik.solve_path(&[], &[], &baxter::NEUTRAL),
        Err(IkError::EmptyPath)
    ));
    let nan = [Point3::new(0.6, f64::NAN, 0.0)];
    assert!(matches!(
        ik.solve_path(&nan, &[0.0], &baxter::NEUTRAL),
        Err(IkError::NonFiniteTarget { index: 0, .. })
    ));
    let e = ik.solve_path(&t, &[0.0, 0.1], &[0.0; 6]).unwrap_err();
    assert!(
        e.to_string().contains("has 7 actuated joints, got 6"),
        "{e}"
    );
    let e = ik
        .solve_path(&t, &[0.0, 0.1], &[0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "start configuration: joint `left_e1` = 3 is outside its limits [-0.05, 2.618]"
    );
    let e = ik
        .solve(&t[0], &mut [0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "start configuration: joint `left_s1` = NaN is not a finite number"
    );
    let urdf = baxter::bundled_urdf();
    let chain = baxter::arm_chain(&urdf, Side::Left).unwrap();
    let e = ArmSolver::new(
        chain.clone(),
        IkOptions {
            rest: Some(vec![0.0; 3]),
            ..IkOptions::default()
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "the rest posture has 3 values, the chain has 7 joints"
    );
    let e = ArmSolver::new(
        chain,
        IkOptions {
            damping: 0.0,
            ..IkOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("damping = 0 is invalid"), "{e}");
}

#[test]
fn limits_hold_even_when_the_target_pulls_beyond_them() {
    // e1 cannot bend backwards (lower limit -0.05): targets that would need it are approached at the limit.
    let mut ik = solver(Side::Left, IkOptions::default());
    let chain = ik.chain().clone();
    for q in random_configs(&chain, 100, 9) {
        let target = iso_position(&chain.tip_pose(&q).unwrap()) + Vector3::new(0.0, 0.0, 0.4);
        let mut sol = q.clone();
        ik.solve(&target, &mut sol).unwrap();
        assert!(chain.within_limits(&sol), "{sol:?}");
    }
}

#[test]
fn a_reach_sequence_works_from_five_initial_configurations() {
    // The paper repeated its Baxter task five times; replay will do the same from five initial arm configurations.
    // Here: the neutral pose and four seeded random configurations, each arm, a sequence of straight reaches
    // between points of the working box (100 Hz, 2 s each).
    for side in Side::BOTH {
        let mut ik = solver(side, IkOptions::default());
        let b = side.working_box();
        let at = |fx: f64, fy: f64, fz: f64| {
            Point3::new(
                b.min.x + fx * (b.max.x - b.min.x),
                b.min.y + fy * (b.max.y - b.min.y),
                b.min.z + fz * (b.max.z - b.min.z),
            )
        };
        let waypoints = [
            at(0.2, 0.8, 0.8),
            at(0.8, 0.5, 0.1),
            at(0.5, 0.2, 0.9),
            at(0.3, 0.9, 0.2),
        ];
        let (mut targets, mut stamps) = (Vec::new(), Vec::new());
        for w in waypoints.windows(2) {
            for k in 0..200 {
                let s = k as f64 / 200.0;
                targets.push(w[0] + (w[1] - w[0]) * (3.0 * s * s - 2.0 * s * s * s));
                stamps.push(stamps.len() as f64 * 0.01);
            }
        }
        let mut starts = vec![baxter::NEUTRAL.to_vec()];
        starts.extend(random_configs(ik.chain(), 4, 2015));
        for start in &starts {
            let path = ik
                .solve_path(&targets, &stamps, start)
                .unwrap_or_else(|e| panic!("{side} from {start:?}: {e}"));
            assert!(path.report.worst_position_error < 1e-3);
            assert!(path.positions.iter().all(|q| ik.chain().within_limits(q)));
            let fastest = path.report.fastest().unwrap();
            println!(
                "{side} from {:?}: worst error {:.1e} m, fastest {} {:.2} rad/s of {}",
                start
                    .iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                path.report.worst_position_error,
                fastest.joint,
                fastest.peak,
                fastest.limit
            );
            assert!(
                path.report.too_fast().count() == 0,
                "{side}: {} at {} rad/s",
                fastest.joint,
                fastest.peak
            );
        }
    }
}
