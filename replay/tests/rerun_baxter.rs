//! The Baxter run in Rerun, read back with rerun-sdk's own reader (`tests/py/check_rrd_robot.py` composes the
//! link frames through the entity tree with numpy): every URDF link is an entity, the arm links have one
//! transform row per published robot state, the composed link frames equal the robot crate's forward kinematics,
//! the joint series equal the MCAP joint states, and `rerun rrd verify` accepts the file. Also: motions too fast
//! for the joints are slowed to their limits (and are not when asked), and the CLI writes both files.

use contract::msgs::JointState;
use contract::McapFile;
use model::integrate::{Method, StopRule};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use replay::generate::{Plan, Settings};
use replay::robot_sink::{self, RobotRun, RobotSetup, Timing};
use replay::task::Task;
use replay::{LinearField, Replay};
use robot::baxter;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;
use viewer_blueprints::{Layout, RecordingName, Target, Viewer};

mod common;

/// The bundled pick-and-place task, driven by a linear field of the given gain (1/s): the larger, the faster
/// the arm must move.
fn replay(gain: f64) -> Replay {
    let root = testkit::workspace_root();
    let task = Task::load(&root.join("sample_logs/pick_place.toml"), 3).unwrap();
    let a = [gain, 0.0, 0.0, 0.0, gain, 0.0, 0.0, 0.0, gain];
    let field = LinearField::new(3, &a, &[1.7, -0.2, 0.9]);
    let settings = Settings {
        plan: Plan::Task {
            task: Box::new(task),
        },
        method: Method::Rk4 { step_s: 1.0 / 30.0 },
        stop: StopRule {
            goal_tolerance: 1e-3,
            time_limit_s: 20.0,
        },
        seed: 0,
        perturbations: vec![],
        workspace: None,
        start_box: None,
        start_margin: 0.0,
        speed_limits: None,
    };
    common::request(&field, settings, None)
        .generate(&|| {})
        .unwrap()
}

fn run(replay: &Replay, timing: Timing) -> RobotRun {
    let setup = RobotSetup::load(None, None, None, "neutral", false, timing).unwrap();
    robot_sink::solve(replay, &setup).unwrap()
}

fn robot_dump(rrd: &Path) -> Value {
    let script = testkit::workspace_root().join("replay/tests/py/check_rrd_robot.py");
    serde_json::from_str(&testkit::run_python(&script, &[rrd.to_str().unwrap()])).unwrap()
}

fn dump(rrd: &Path, prefix: &str) -> Value {
    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    serde_json::from_str(&testkit::run_python(
        &script,
        &[rrd.to_str().unwrap(), prefix],
    ))
    .unwrap()
}

fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    )
}

/// The entity path of every URDF link, walked up through the joints independently of the logger.
fn link_paths(robot: &robot::urdf_rs::Robot) -> HashMap<String, String> {
    let parent: HashMap<&str, &str> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j.parent.link.as_str()))
        .collect();
    robot
        .links
        .iter()
        .map(|l| {
            let mut names = vec![l.name.as_str()];
            while let Some(p) = parent.get(names.last().unwrap()) {
                names.push(p);
            }
            names.reverse();
            (l.name.clone(), format!("/world/robot/{}", names.join("/")))
        })
        .collect()
}

fn joint_states(mcap: &Path) -> (Vec<u64>, Vec<JointState>) {
    let file = McapFile::open(mcap).unwrap();
    let (mut stamps, mut states) = (Vec::new(), Vec::new());
    file.for_each_message(|topic, t, data| {
        if topic == contract::topics::JOINT_STATES {
            stamps.push(t);
            states.push(file.decode::<JointState>(topic, data)?);
        }
        Ok(())
    })
    .unwrap();
    (stamps, states)
}

#[test]
fn baxter_recording_reads_back_and_matches_the_kinematics_and_the_mcap() {
    let replay = replay(1.5);
    let run = run(&replay, Timing::WithinLimits);
    let states = run.states();
    let dir = tempfile::tempdir().unwrap();
    let (rrd, mcap) = (dir.path().join("b.rrd"), dir.path().join("b.mcap"));
    robot_sink::save(&replay, &run, &mcap, &[]).unwrap();
    let viewer = Viewer::open(
        &Target::Rrd(rrd.clone()),
        Layout::Baxter,
        &RecordingName::new("baxter-test", "baxter-test"),
        &[],
    )
    .unwrap();
    replay::viewer::log_replay(viewer.stream(), &replay).unwrap();
    robot_sink::viewer::log_robot(viewer.stream(), &run).unwrap();
    viewer.finish().unwrap();
    testkit::rerun_rrd_verify(&[&rrd]);

    let d = robot_dump(&rrd);
    let entities: Vec<&str> = d["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    let paths = link_paths(run.urdf.robot());
    for (link, path) in &paths {
        assert!(
            entities.contains(&path.as_str()),
            "link {link}: no entity {path}"
        );
    }
    assert!(paths["left_gripper"]
        .starts_with("/world/robot/base/torso/left_arm_mount/left_upper_shoulder/"));

    // The arm links move: one transform row per published state; everything else is static.
    let links = &d["links"];
    let mut moving = 0;
    for chain in &run.chains {
        for link in chain.links() {
            let rows = links[&paths[&link.name]]["rows"].as_u64().unwrap() as usize;
            let driven = chain.joints().iter().any(|j| j.name == link.joint);
            assert_eq!(rows, if driven { states.len() } else { 0 }, "{}", link.name);
            moving += usize::from(driven);
        }
    }
    assert_eq!(moving, 14);

    // The frames numpy composes through the tree at the last state equal the robot crate's FK (f32 storage).
    let last = states.last().unwrap();
    let mut worst: f64 = 0.0;
    for (i, chain) in run.chains.iter().enumerate() {
        let q = &last.positions[7 * i..7 * i + 7];
        for (link, pose) in chain.links().iter().zip(chain.link_poses(q).unwrap()) {
            let got = vec3(&links[&paths[&link.name]]["translation"]);
            let err = (got - pose.translation.vector).norm();
            worst = worst.max(err);
            assert!(err < 1e-6, "{}: {err} m from FK", link.name);
        }
        let tip = chain.tip_pose(q).unwrap().translation.vector;
        assert!((vec3(&links[&paths[chain.tip()]]["translation"]) - tip).norm() < 1e-6);
    }
    eprintln!("worst composed link position error {worst:.2e} m");

    // world/robot places the base in the person frame: each motion's last target, mapped back, is where its
    // rollout ends.
    let root = &d["root"];
    let q = &root["quaternion"];
    let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[3].as_f64().unwrap(),
        q[0].as_f64().unwrap(),
        q[1].as_f64().unwrap(),
        q[2].as_f64().unwrap(),
    ));
    let translation = vec3(&root["translation"]);
    for m in &run.motions {
        let target: &Point3<f64> = m.path.targets.last().unwrap();
        let in_world = rotation * target.coords + translation;
        let end = replay.rollouts[m.rollout].positions.last().unwrap();
        assert!(
            (in_world - Vector3::new(end[0], end[1], end[2])).norm() < 1e-5,
            "{}",
            m.label
        );
    }

    // Joint series equal the MCAP's joint states, at the same times (from the first state).
    let (stamps, js) = joint_states(&mcap);
    assert_eq!(js.len(), states.len());
    let names = baxter::all_joint_names();
    let joints: Vec<_> = run.chains.iter().flat_map(|c| c.joints()).collect();
    for (j, name) in names.iter().enumerate() {
        let series = &d["joints"][format!("/robot/joints/{name}")];
        let times: Vec<u64> = serde_json::from_value(series["times_ns"].clone()).unwrap();
        let values: Vec<f64> = serde_json::from_value(series["values"].clone()).unwrap();
        let expected_times: Vec<u64> = stamps.iter().map(|t| t - stamps[0]).collect();
        assert_eq!(times, expected_times, "{name}");
        let expected: Vec<f64> = js.iter().map(|s| s.position[j]).collect();
        assert_eq!(values, expected, "{name}");
        let limits: Vec<[f64; 2]> = serde_json::from_value(d["limits"][name].clone()).unwrap();
        assert_eq!(limits.len(), 2, "{name}: limits at the first and last time");
        for l in limits {
            assert_eq!(
                l,
                [joints[j].limits.lower, joints[j].limits.upper],
                "{name}"
            );
        }
    }

    // Target and gripper paths, the visuals, the report and the blueprint.
    let p = dump(&rrd, "/world/robot/paths");
    let e = &p["recordings"][0]["entities"];
    for (m, motion) in run.motions.iter().enumerate() {
        let base = format!("/world/robot/paths/{m}_{}", motion.label);
        for (what, points) in [
            ("target", &motion.path.targets),
            ("gripper", &motion.path.reached),
        ] {
            let strip = &e[format!("{base}/{what}")]["static"]["LineStrips3D:strips"][0];
            let got: Vec<[f32; 3]> = serde_json::from_value(strip.clone()).unwrap();
            let want: Vec<[f32; 3]> = points
                .iter()
                .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                .collect();
            assert_eq!(got, want, "{base}/{what}");
        }
    }
    let v = dump(&rrd, "/world/robot/base/torso");
    let torso = &v["recordings"][0]["entities"]["/world/robot/base/torso"]["static"];
    // The bundled torso: a 0.3 x 0.36 x 0.6 box and a pedestal cylinder of radius 0.12, length 0.8.
    assert_eq!(
        torso["Boxes3D:half_sizes"],
        json!([[0.15f32, 0.18f32, 0.3f32]])
    );
    assert_eq!(torso["Cylinders3D:radii"], json!([0.12f32]));
    assert_eq!(torso["Cylinders3D:lengths"], json!([0.8f32]));
    let r = dump(&rrd, "/robot/report");
    assert_eq!(r["blueprints"], json!(["cdsp-replay"]));
    let report = r["recordings"][0]["entities"]["/robot/report"]["static"]["TextDocument:text"][0]
        .as_str()
        .unwrap()
        .to_string();
    for m in &run.motions {
        assert!(report.contains(&m.line()), "{report}");
    }
}

/// Largest |Δq|/Δt over the limit between consecutive published states.
fn worst_speed_ratio(run: &RobotRun) -> f64 {
    let joints: Vec<_> = run.chains.iter().flat_map(|c| c.joints()).collect();
    run.states()
        .windows(2)
        .flat_map(|w| {
            let dt = (w[1].stamp_ns - w[0].stamp_ns) as f64 * 1e-9;
            (0..14)
                .map(|j| {
                    (w[1].positions[j] - w[0].positions[j]).abs() / dt / joints[j].limits.velocity
                })
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

#[test]
fn too_fast_motions_are_slowed_to_the_joint_limits_unless_asked_not_to() {
    let replay = replay(6.0);
    let fast = run(&replay, Timing::AsGenerated);
    let slowed = run(&replay, Timing::WithinLimits);
    // The test means something: at the rollouts' pace some joint is beyond its limit.
    assert!(
        worst_speed_ratio(&fast) > 1.2,
        "{}",
        worst_speed_ratio(&fast)
    );
    assert!(fast.motions.iter().all(|m| m.slowed_by == 1.0));
    assert!(fast
        .motions
        .iter()
        .any(|m| m.path.report.too_fast().count() > 0));

    let worst = worst_speed_ratio(&slowed);
    assert!(
        worst <= 1.0,
        "a published step is at {worst} x its joint's limit"
    );
    assert_eq!(fast.motions.len(), slowed.motions.len());
    let mut any = false;
    for (a, b) in fast.motions.iter().zip(&slowed.motions) {
        // The same configurations, at other times.
        assert_eq!(a.path.positions, b.path.positions, "{}", a.label);
        assert_eq!(b.path.report.too_fast().count(), 0, "{}", b.label);
        assert_eq!(a.rollout_pace_peak_ratio, b.rollout_pace_peak_ratio);
        let needed = a.path.slowdown_needed();
        if needed > 1.0 {
            // Stretched by what its fastest joint needs (plus the rounding margin); the task's segments do not
            // overlap, so by nothing more.
            let expected = needed / robot_sink::timing::SLOWED_PEAK_SHARE;
            assert!(
                (b.slowed_by - expected).abs() < 1e-6 * expected,
                "{} {} {expected}",
                b.label,
                b.slowed_by
            );
            assert!(b.line().contains("slowed x"), "{}", b.line());
            any = true;
        } else {
            assert_eq!(b.slowed_by, 1.0, "{}", b.label);
        }
    }
    assert!(any);
    // Later, not reordered: the run takes longer and the motions keep their order.
    let end = |r: &RobotRun| r.states().last().unwrap().stamp_ns;
    assert!(end(&slowed) > end(&fast));
    for w in slowed.motions.windows(2) {
        assert!(w[0].stamps_ns[0] < w[1].stamps_ns[0]);
    }
    // The MCAP says so.
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("slowed.mcap");
    robot_sink::save(&replay, &slowed, &mcap, &[]).unwrap();
    let meta = McapFile::open(&mcap)
        .unwrap()
        .metadata("cdsp.replay", "cdsp-replay")
        .unwrap();
    let robot: Value = serde_json::from_str(&meta["robot"]).unwrap();
    assert_eq!(robot["timing"], "within_limits");
    for (m, row) in slowed
        .motions
        .iter()
        .zip(robot["motions"].as_array().unwrap())
    {
        assert_eq!(row["slowed_by"].as_f64().unwrap(), m.slowed_by);
        for s in row["peak_speeds"].as_array().unwrap() {
            assert!(s["ratio"].as_f64().unwrap() <= 1.0, "{}", row["label"]);
        }
    }
}

#[test]
fn cli_writes_the_mcap_and_the_robot_recording() {
    let tools = testkit::build_tools();
    let dir = tempfile::tempdir().unwrap();
    let root = testkit::workspace_root();
    let (demos, model) = (dir.path().join("demos.mcap"), dir.path().join("model.mcap"));
    let ok = |cmd: &mut Command| {
        let out = testkit::output(cmd);
        assert!(
            out.status.success(),
            "{cmd:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    ok(Command::new(tools.join("cdsp-ingest"))
        .arg(root.join("sample_logs/kinect_reach.bag"))
        .arg("-o")
        .arg(&demos));
    ok(Command::new(tools.join("cdsp-learn"))
        .arg(&demos)
        .arg("-o")
        .arg(&model));
    let (mcap, rrd) = (dir.path().join("b.mcap"), dir.path().join("b.rrd"));
    ok(Command::new(env!("CARGO_BIN_EXE_cdsp-replay"))
        .arg(&model)
        .args(["--robot", "baxter", "--task"])
        .arg(root.join("sample_logs/pick_place.toml"))
        .arg("-o")
        .arg(&mcap)
        .arg("--rrd")
        .arg(&rrd));
    assert!(mcap.is_file() && rrd.is_file());
    testkit::rerun_rrd_verify(&[&rrd]);
    let d = robot_dump(&rrd);
    let (_, js) = joint_states(&mcap);
    for name in baxter::all_joint_names() {
        let series = &d["joints"][format!("/robot/joints/{name}")]["values"];
        let values: Vec<f64> = serde_json::from_value(series.clone()).unwrap();
        assert_eq!(values.len(), js.len(), "{name}");
    }
    let last = js.last().unwrap();
    let i = baxter::all_joint_names()
        .iter()
        .position(|n| n == "right_w2")
        .unwrap();
    let values: Vec<f64> =
        serde_json::from_value(d["joints"]["/robot/joints/right_w2"]["values"].clone()).unwrap();
    assert_eq!(*values.last().unwrap(), last.position[i]);
    assert!(d["entities"].as_array().unwrap().iter().any(|e| e
        .as_str()
        .unwrap()
        .ends_with("/left_wrist/left_hand/left_gripper_base/left_gripper")));
}
