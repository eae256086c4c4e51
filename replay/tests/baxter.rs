//! `cdsp-replay --robot baxter` end to end on the model learned from the bundled sample: the paper's
//! Experiment 4 (pick and place with both arms from five initial configurations), the MCAP read back by
//! Python `mcap` + `mcap-ros2-support` with an independent numpy forward kinematics, reruns, Rethink's own
//! URDF, one arm only, and every bad input the issue names.

use contract::msgs::{JointState, PointStamped};
use contract::McapFile;
use robot::baxter::{self, Side};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

mod common;
use common::run_ok;

/// A binary of another workspace package, from the tools' build (`testkit::build_tools`).
fn stage(name: &str) -> PathBuf {
    testkit::build_tools().join(name)
}

struct Sample {
    _dir: tempfile::TempDir,
    model: PathBuf,
}

/// The certified model of the bundled sample (ingest -> learn), made once per test process.
fn model() -> &'static Path {
    static M: OnceLock<Sample> = OnceLock::new();
    &M.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let demos = dir.path().join("demos.mcap");
        let model = dir.path().join("model.mcap");
        let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
        run_ok(
            Command::new(stage("cdsp-ingest"))
                .arg(&bag)
                .arg("-o")
                .arg(&demos),
        );
        run_ok(
            Command::new(stage("cdsp-learn"))
                .arg(&demos)
                .arg("-o")
                .arg(&model),
        );
        Sample { _dir: dir, model }
    })
    .model
}

fn task() -> String {
    root("sample_logs/pick_place.toml")
}

fn root(p: &str) -> String {
    testkit::workspace_root().join(p).display().to_string()
}

fn replay(args: &[&str]) -> Output {
    testkit::output(
        Command::new(env!("CARGO_BIN_EXE_cdsp-replay"))
            .arg(model())
            .args(args),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The five starting postures of Experiment 4 (left arm; the right arm mirrors them): the SDK's neutral pose
/// and four others spread over the joint ranges.
const INITIAL: [&str; 5] = [
    "neutral",
    "0.3,-0.8,-0.4,1.2,0.3,0.9,-0.5",
    "-0.5,-0.3,0.6,1.6,-0.6,0.6,1.0",
    "0.8,-1.0,0.0,2.0,0.0,0.3,0.0",
    "-0.2,0.2,-1.0,0.5,1.0,1.5,-1.2",
];

struct Decoded {
    stamps: Vec<u64>,
    states: Vec<JointState>,
    targets: [BTreeMap<u64, [f64; 3]>; 2],
    robot: serde_json::Value,
}

fn decode(path: &Path) -> Decoded {
    let file = McapFile::open(path).unwrap();
    let (mut stamps, mut states) = (Vec::new(), Vec::new());
    let mut targets = [BTreeMap::new(), BTreeMap::new()];
    let target_topics = Side::BOTH.map(replay::robot_sink::target_topic);
    file.for_each_message(|topic, t, data| {
        if topic == contract::topics::JOINT_STATES {
            stamps.push(t);
            states.push(file.decode::<JointState>(topic, data)?);
        } else if let Some(i) = target_topics.iter().position(|x| x == topic) {
            targets[i].insert(t, file.decode::<PointStamped>(topic, data)?.point);
        }
        Ok(())
    })
    .unwrap();
    let meta = file.metadata("cdsp.replay", "cdsp-replay").unwrap();
    let robot = serde_json::from_str(&meta["robot"]).unwrap();
    Decoded {
        stamps,
        states,
        targets,
        robot,
    }
}

/// Every joint state within the URDF limits and never faster than the joint's speed limit between samples
/// (so there is no jump anywhere, including the start); every IK target reached within 1 mm by the Rust FK.
fn check_motion(d: &Decoded) -> f64 {
    let urdf = baxter::bundled_urdf();
    let chains = Side::BOTH.map(|side| baxter::arm_chain(&urdf, side).unwrap());
    let names = baxter::all_joint_names();
    let mut worst_ratio: f64 = 0.0;
    for (k, js) in d.states.iter().enumerate() {
        assert_eq!(js.name, names);
        for (i, chain) in chains.iter().enumerate() {
            let q = &js.position[7 * i..7 * i + 7];
            assert!(
                chain.within_limits(q),
                "state {k}: {q:?} outside the limits"
            );
            if let Some(target) = d.targets[i].get(&d.stamps[k]) {
                let p = chain.tip_pose(q).unwrap().translation.vector;
                let err = (p - nalgebra::Vector3::from(*target)).norm();
                assert!(err < 1e-3, "state {k}: gripper {err} m from its target");
            }
        }
        if k > 0 {
            let dt = (d.stamps[k] - d.stamps[k - 1]) as f64 * 1e-9;
            assert!(dt > 0.0, "stamps must increase");
            for (j, (a, b)) in d.states[k - 1]
                .position
                .iter()
                .zip(&js.position)
                .enumerate()
            {
                let limit = chains[j / 7].joints()[j % 7].limits.velocity;
                worst_ratio = worst_ratio.max((b - a).abs() / dt / limit);
            }
        }
    }
    // A switch of IK branch between two samples 33 ms apart would show as tens of times the limit.
    assert!(
        worst_ratio < 2.0,
        "a joint moves at {worst_ratio} x its speed limit between two published states: a jump"
    );
    worst_ratio
}

/// The largest peak-speed ratio the report gives, checking that `too_fast` lists exactly the joints above 1.
fn reported_ratio(robot: &serde_json::Value) -> f64 {
    let mut worst: f64 = 0.0;
    for m in robot["motions"].as_array().unwrap() {
        let mut over = Vec::new();
        for sp in m["peak_speeds"].as_array().unwrap() {
            let ratio = sp["peak_rad_s"].as_f64().unwrap() / sp["limit_rad_s"].as_f64().unwrap();
            assert!((ratio - sp["ratio"].as_f64().unwrap()).abs() < 1e-12);
            if ratio > 1.0 {
                over.push(sp["joint"].clone());
            }
            worst = worst.max(ratio);
        }
        assert_eq!(m["too_fast"].as_array().unwrap(), &over, "{}", m["label"]);
    }
    worst
}

#[test]
fn pick_and_place_runs_for_both_arms_from_five_initial_configurations() {
    let dir = tempfile::tempdir().unwrap();
    let mut trajectories = Vec::new();
    for (n, initial) in INITIAL.iter().enumerate() {
        let out = dir.path().join(format!("baxter{n}.mcap"));
        run_ok(
            Command::new(env!("CARGO_BIN_EXE_cdsp-replay"))
                .arg(model())
                .args([
                    "--robot",
                    "baxter",
                    "--task",
                    &task(),
                    "--initial",
                    initial,
                    "-o",
                ])
                .arg(&out),
        );
        let d = decode(&out);
        let ratio = check_motion(&d);
        let motions = d.robot["motions"].as_array().unwrap();
        let arms: Vec<&str> = motions.iter().map(|m| m["arm"].as_str().unwrap()).collect();
        assert_eq!(
            arms,
            ["left", "left", "left", "right", "right"],
            "initial {initial}"
        );
        for m in motions {
            let err = m["worst_position_error_m"].as_f64().unwrap();
            assert!(err < 1e-3, "{initial}: {} missed by {err} m", m["label"]);
            assert_eq!(m["peak_speeds"].as_array().unwrap().len(), 7);
        }
        // The report tells what the published states do: the fastest step between two states is the
        // fastest step the report names (the approach stays at half the limits).
        let reported = reported_ratio(&d.robot);
        assert!(
            (reported.max(0.5) - ratio).abs() < 1e-3,
            "{initial}: report says {reported}, the states show {ratio}"
        );
        // The first published state is the initial configuration itself (the approach starts there).
        let q0: Vec<f64> = d.states[0].position.clone();
        let expected = d.robot["approach"]["from"].clone();
        let from: Vec<f64> = serde_json::from_value::<Vec<f64>>(expected["left"].clone())
            .unwrap()
            .into_iter()
            .chain(serde_json::from_value::<Vec<f64>>(expected["right"].clone()).unwrap())
            .collect();
        assert_eq!(q0, from);
        eprintln!(
            "initial {initial}: {} states, peak joint speed {:.0} % of its limit, approach {} s",
            d.states.len(),
            100.0 * ratio,
            d.robot["approach"]["duration_s"]
        );
        trajectories.push(d.states.last().unwrap().position.clone());
    }
    // The starting posture matters: the five runs do not all end in the same configuration.
    assert!(trajectories.windows(2).any(|w| w[0] != w[1]));
}

#[test]
fn python_reads_the_joint_states_back_and_its_own_fk_reaches_the_targets() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("baxter.mcap");
    run_ok(
        Command::new(env!("CARGO_BIN_EXE_cdsp-replay"))
            .arg(model())
            .args(["--robot", "baxter", "--task", &task(), "-o"])
            .arg(&out),
    );
    let script = testkit::workspace_root().join("replay/tests/py/check_baxter.py");
    let summary = testkit::run_python(&script, &[s(&out), "--tol", "1e-3"]);
    let v: serde_json::Value = serde_json::from_str(summary.trim()).unwrap();
    assert!(v["checked"].as_u64().unwrap() > 150, "{v}");
    assert!(v["max_error"].as_f64().unwrap() < 1e-3, "{v}");
    // The check measures: at a tolerance below the IK's own (1 µm) it must fail.
    let strict = testkit::output(Command::new(testkit::python()).arg(&script).args([
        s(&out),
        "--tol",
        "1e-8",
    ]));
    assert!(!strict.status.success(), "a 10 nm tolerance should fail");
}

#[test]
fn reruns_are_byte_identical_and_one_arm_works() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    let png = |k: usize| dir.path().join(format!("joints{k}.png"));
    for (k, out) in [&a, &b].into_iter().enumerate() {
        let o = replay(&[
            "--robot",
            "baxter",
            "--task",
            &task(),
            "-o",
            s(out),
            "--joints-plot",
            s(&png(k)),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(
        std::fs::read(png(0)).unwrap(),
        std::fs::read(png(1)).unwrap()
    );
    let picture = image::open(png(0)).unwrap();
    assert_eq!(
        (picture.width(), picture.height()),
        replay::robot_sink::plot::SIZE
    );

    let left = dir.path().join("left.mcap");
    let o = replay(&[
        "--robot",
        "baxter",
        "--arm",
        "left",
        "--task",
        &task(),
        "-o",
        s(&left),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = decode(&left);
    check_motion(&d);
    let arms: Vec<&str> = d.robot["motions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["arm"].as_str().unwrap())
        .collect();
    assert_eq!(arms, ["left"; 3]);
    let right_neutral = baxter::mirror(&baxter::NEUTRAL);
    for js in &d.states {
        assert_eq!(
            js.position[7..],
            right_neutral,
            "the right arm must stay still"
        );
    }
    assert!(d.targets[1].is_empty());
}

fn fails_with(args: &[&str], needle: &str, out: &Path) {
    let o = replay(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(
        err.contains(needle),
        "{args:?}: expected {needle:?} in:\n{err}"
    );
    assert!(!out.exists(), "{} written despite the error", out.display());
}

#[test]
fn bad_robot_input_is_refused_with_a_clear_message_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    let o = s(&out);
    let t = task();
    fails_with(
        &["--robot", "pr2", "--task", &t, "-o", o],
        "invalid value 'pr2' for '--robot <ROBOT>'",
        &out,
    );
    fails_with(
        &[
            "--robot", "baxter", "--arm", "middle", "--task", &t, "-o", o,
        ],
        "unknown Baxter arm `middle`; arms are: left, right",
        &out,
    );
    // A URDF with only the left arm: the right arm's chain is missing.
    let urdf = baxter::URDF;
    let one_arm: String = {
        let doc = urdf_without_right_arm(urdf);
        let p = dir.path().join("left_only.urdf");
        std::fs::write(&p, doc).unwrap();
        p.display().to_string()
    };
    fails_with(
        &[
            "--robot", "baxter", "--urdf", &one_arm, "--task", &t, "-o", o,
        ],
        "URDF has no link `right_gripper`",
        &out,
    );
    let frame = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let sheared = frame(
        "shear.toml",
        "translation = [-1.2, 0.16, -0.85]\n[rotation]\nmatrix = [[1, 0.2, 0], [0, 1, 0], [0, 0, 1]]\n",
    );
    fails_with(
        &[
            "--robot", "baxter", "--frame", &sheared, "--task", &t, "-o", o,
        ],
        "not a rigid transform",
        &out,
    );
    let far = frame("far.toml", "translation = [1.0, 0.16, -0.85]\n");
    fails_with(
        &["--robot", "baxter", "--frame", &far, "--task", &t, "-o", o],
        "lie beyond the reach of `left_gripper`",
        &out,
    );
    // Inside the reach bound but not reachable along the path (close to the torso): the IK names the points.
    let near = frame("near.toml", "translation = [-1.6, 0.16, -0.5]\n");
    fails_with(
        &["--robot", "baxter", "--frame", &near, "--task", &t, "-o", o],
        "path points are out of reach of the arm from its warm start",
        &out,
    );
    fails_with(
        &[
            "--robot",
            "baxter",
            "--initial",
            "0,1,2",
            "--task",
            &t,
            "-o",
            o,
        ],
        "3 numbers",
        &out,
    );
    fails_with(
        &[
            "--robot",
            "baxter",
            "--initial",
            "0,0,0,0,0,0,9",
            "--task",
            &t,
            "-o",
            o,
        ],
        "outside its limits",
        &out,
    );
    // Several rollouts from different starts at once cannot be one arm's motion.
    fails_with(
        &["--robot", "baxter", "-o", o],
        "one arm follows one motion at a time",
        &out,
    );
}

/// The bundled URDF with every link and joint of the right arm removed.
fn urdf_without_right_arm(text: &str) -> String {
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        let start = line.trim_start();
        if !skipping
            && (start.starts_with("<link name=\"right_")
                || start.starts_with("<joint name=\"right_"))
        {
            skipping = !start.ends_with("/>");
            continue;
        }
        if skipping {
            if start.starts_with("</link>") || start.starts_with("</joint>") {
                skipping = false;
            }
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    assert!(
        !out.contains("right_gripper"),
        "the right arm was not removed"
    );
    out
}

/// Rethink's own URDF (meshes not needed) drives the arms like the bundled one.
#[test]
fn rethinks_urdf_gives_the_same_joint_motion() {
    let Some(rethink) = testkit::shared_fixture(
        "rethinks_urdf_gives_the_same_joint_motion",
        "baxter_common/baxter.urdf",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (a, r) = (dir.path().join("a.mcap"), dir.path().join("rethink.mcap"));
    let task = task();
    for (out, urdf) in [(&a, None), (&r, Some(&rethink))] {
        let mut args = vec!["--robot", "baxter", "--task", &task, "-o", s(out)];
        if let Some(urdf) = urdf {
            args.extend(["--urdf", s(urdf)]);
        }
        let o = replay(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (ours, theirs) = (decode(&a), decode(&r));
    check_motion(&theirs);
    // The time scaling follows the joint speeds, so the two kinematics' last-bit differences can move a
    // stamp by a nanosecond.
    assert_eq!(ours.stamps.len(), theirs.stamps.len());
    for (a, b) in ours.stamps.iter().zip(&theirs.stamps) {
        assert!(a.abs_diff(*b) <= 1, "stamps {a} and {b}");
    }
    let worst = ours
        .states
        .iter()
        .zip(&theirs.states)
        .flat_map(|(x, y)| {
            x.position
                .iter()
                .zip(&y.position)
                .map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-3,
        "Rethink's URDF gives joints {worst} rad apart"
    );
}
