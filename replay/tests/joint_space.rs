//! A 7-D joint-space model of Baxter's right arm (a certified flow made from parameters, as the model crate's
//! n-D tests make them) replayed: rollouts as `sensor_msgs/JointState` read back by Rust and by Python `mcap`, the
//! joint states' forward kinematics against an independent numpy implementation, rollouts from the
//! demonstrations' starts inside the URDF's joint and speed limits, the arm driven without IK, a Cartesian goal
//! solved by IK, Cartesian obstacles refused, the per-joint plot, and the record's JSON round trip.

mod common;

use common::run_ok;
use contract::{topics, McapFile};
use formats::{DemoSet, Demonstration, Joint, JointUnit, StateSpace};
use model::certificate::{flow_bounds, Certificate, CertificateMethod};
use model::flow::ShearFlow;
use model::spline::Knots;
use model::{ContractingNet, Model, ModelFile, MAX_DIM};
use replay::generate::{FieldSource, Plan, Request, Settings};
use replay::limits::Limits;
use replay::record::ReplayRecord;
use replay::starts::StartSpec;
use robot::baxter::{self, Side};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

const N: usize = 7;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cdsp-replay"))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The right arm's neutral pose: the model's goal.
fn goal() -> [f64; N] {
    baxter::mirror(&baxter::NEUTRAL)
}

fn space() -> StateSpace {
    StateSpace::Joints {
        joints: (Side::Right.joint_names().into_iter())
            .map(|name| Joint {
                name,
                unit: JointUnit::Radian,
            })
            .collect(),
    }
}

/// Where the demonstrations start: up to 0.45 rad from the goal, every joint inside its limits.
fn starts() -> Vec<[f64; N]> {
    (0..5)
        .map(|k| {
            let mut q = goal();
            for (j, x) in q.iter_mut().enumerate() {
                *x += 0.45 * (((k * 3 + j * 5) % 7) as f64 / 3.0 - 1.0);
            }
            q
        })
        .collect()
}

/// The stored flow model's file, whose progress and settings the joint-space model borrows.
fn stored() -> ModelFile {
    ModelFile::read(&testkit::workspace_root().join("tests/records/model.mcap")).unwrap()
}

/// A certified 7-D flow model towards [`goal`]: wavy ridge shears in front of `g(y) = −K y`.
fn joint_model() -> Model {
    let flow = ShearFlow::on_default_directions(N, 8, Knots::symmetric(1.3, 16), |k, j, i| {
        0.05 * ((i * 5 + k * 11 + j * 3) as f64 * 0.7).sin()
    })
    .unwrap();
    let identity: Vec<f64> = (0..N * N)
        .map(|i| if i % (N + 1) == 0 { 1.0 } else { 0.0 })
        .collect();
    let k: Vec<f64> = (0..N * N)
        .map(|i| match (i / N, i % N) {
            (r, c) if r == c => 1.0,
            (r, c) if c == r + 1 => 0.3,
            (r, c) if r == c + 1 => -0.3,
            _ => 0.0,
        })
        .collect();
    let mut model = stored().model;
    model.dim = N;
    model.goal = goal().to_vec();
    model.scale = 0.5;
    model.net = ContractingNet::linear(N, k).unwrap();
    model.metric = identity.clone();
    model.rate = 0.5;
    model.certificate = Some(Certificate {
        metric: identity.clone(),
        rate: 0.5,
        method: CertificateMethod::Vertex,
    });
    model.flow_bounds = Some(flow_bounds(&flow, &identity).unwrap());
    model.flow = Some(flow);
    model.warp = None;
    model.warp_bounds = None;
    model
}

/// Demonstrations from [`starts`] to the goal (exponential approach, 3 s at 50 Hz).
fn demos() -> Vec<Demonstration> {
    let g = goal();
    starts()
        .iter()
        .map(|q0| {
            let times: Vec<f64> = (0..150).map(|i| i as f64 * 0.02).collect();
            // x(t) = g + (q0 − g) e^{−t}, ẋ(t) = −(q0 − g) e^{−t}.
            let offset =
                |t: f64| -> Vec<f64> { (0..N).map(|j| (q0[j] - g[j]) * (-t).exp()).collect() };
            let position = |t: f64| {
                let d = offset(t);
                formats::point::padded(&(0..N).map(|j| g[j] + d[j]).collect::<Vec<_>>())
            };
            let velocity = |t: f64| formats::point::padded(&offset(t)) * -1.0;
            Demonstration {
                frame_id: "base".into(),
                dim: N,
                stamps_ns: times.iter().map(|t| (t * 1e9).round() as u64).collect(),
                positions: times.iter().map(|&t| position(t)).collect(),
                velocities: times.iter().map(|&t| velocity(t)).collect(),
            }
        })
        .collect()
}

fn record() -> formats::IngestRecord {
    let mut record = testkit::placeholder_ingest_record("right arm", "base", N);
    record.space = space();
    record
}

/// The model file and a CSV of the demonstrations' starts, in `dir`.
fn files(dir: &Path) -> (PathBuf, PathBuf) {
    let model = dir.join("joints.mcap");
    ModelFile {
        model: joint_model(),
        demos: DemoSet {
            demos: demos(),
            record: record(),
            file_sha256: None,
        },
        progress: stored().progress,
    }
    .write(&model, &[])
    .unwrap();
    let csv = dir.join("starts.csv");
    let lines: Vec<String> = (starts().iter())
        .map(|q| q.map(|x| format!("{x}")).join(","))
        .collect();
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    (model, csv)
}

fn right_chain() -> robot::Chain {
    baxter::arm_chain(&baxter::bundled_urdf(), Side::Right).unwrap()
}

fn chains() -> [robot::Chain; 2] {
    let urdf = baxter::bundled_urdf();
    [
        baxter::arm_chain(&urdf, Side::Left).unwrap(),
        baxter::arm_chain(&urdf, Side::Right).unwrap(),
    ]
}

/// Rollouts of `model` from the demonstrations' starts by RK4, slowed to `speed_limits` if given.
fn replay_from_demo_starts(model: &Model, speed_limits: Option<Vec<f64>>) -> replay::Replay {
    let choices = replay::defaults::Choices {
        integrator: replay::defaults::Integrator::Rk4,
        step_s: None,
        goal_tolerance: None,
        time_limit_s: Some(60.0),
    };
    let (method, stop) = replay::defaults::integration(model, &demos(), &choices).unwrap();
    let request = Request {
        field: model,
        demos: demos(),
        frame_id: "base".into(),
        space: space(),
        scene: None,
        settings: Settings {
            plan: Plan::Starts {
                starts: StartSpec::Demos,
                goal: None,
            },
            method,
            stop,
            seed: 0,
            perturbations: Vec::new(),
            workspace: None,
            start_box: None,
            start_margin: 0.25,
            speed_limits,
        },
        source: FieldSource {
            model_path: None,
            model_sha256: None,
            certification: model::Certification::Analytic {
                description: "7-D joint-space test model".into(),
            },
            lineage: None,
        },
    };
    request.generate(&|| {}).unwrap()
}

/// The distance from `p` to the polyline through `path` (the first N coordinates).
fn distance_to_path(p: &[f64; MAX_DIM], path: &[[f64; MAX_DIM]]) -> f64 {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    (path.windows(2))
        .map(|w| {
            let d: Vec<f64> = (0..N).map(|i| w[1][i] - w[0][i]).collect();
            let r: Vec<f64> = (0..N).map(|i| p[i] - w[0][i]).collect();
            let t = (dot(&r, &d) / dot(&d, &d).max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
            (0..N)
                .map(|i| (r[i] - t * d[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn rollouts_slowed_to_tight_speed_limits_keep_the_path_and_stay_within_them() {
    let model = joint_model();
    let free = replay_from_demo_starts(&model, None);
    let limits = Limits::of(&space(), &chains()).unwrap();
    let peak = limits.assess(&free.rollouts).peak_speed_ratio;
    // Limits at a third of the free rollouts' peak: every rollout must be slowed somewhere.
    let tight: Vec<f64> = limits.speeds(peak / 3.0);
    let slowed = replay_from_demo_starts(&model, Some(tight.clone()));
    assert_eq!(slowed.summary.converged, 5, "{}", slowed.summary.line());
    for (f, s) in free.rollouts.iter().zip(&slowed.rollouts) {
        // Within to rounding (`limit / |v| · v`); the CLI asks for 99.9 % of the URDF's limits for this.
        assert!(
            (s.velocities.iter()).all(|v| (0..N).all(|j| v[j].abs() <= tight[j] * (1.0 + 1e-12)))
        );
        let fastest = |r: &replay::Rollout| {
            (r.velocities.iter())
                .map(|v| (0..N).map(|j| v[j].abs() / tight[j]).fold(0.0, f64::max))
                .fold(0.0, f64::max)
        };
        assert!(
            fastest(f) > 1.5,
            "the free rollout exceeds the tight limits"
        );
        assert!(
            fastest(s) > 0.999,
            "the slowed rollout runs at its limit somewhere"
        );
        let (tf, ts) = (f.times_s.last().unwrap(), s.times_s.last().unwrap());
        assert!(ts > tf, "slowed arrives later: {ts} s vs {tf} s");
        // The same path: every slowed sample lies on the free rollout's polyline (to the integrator's error).
        let span = (0..N)
            .map(|i| (f.start[i] - f.goal[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let off = (s.positions.iter())
            .map(|p| distance_to_path(p, &f.positions))
            .fold(0.0, f64::max);
        assert!(off < 2e-3 * span, "{off} rad off a path of {span} rad");
    }
}

#[test]
fn rollouts_from_the_demonstrations_starts_converge_inside_the_joint_and_speed_limits() {
    let model = joint_model();
    model.verify().unwrap();
    let replay = replay_from_demo_starts(&model, None);
    assert_eq!(replay.summary.converged, 5, "{}", replay.summary.line());
    let limits = Limits::of(&space(), &chains()).unwrap();
    let report = limits.assess(&replay.rollouts);
    println!("{}", report.line());
    assert_eq!(report.within(), 5, "{}", report.line());
    assert_eq!(
        report.samples,
        replay
            .rollouts
            .iter()
            .map(|r| r.positions.len())
            .sum::<usize>()
    );
    assert!(
        report.peak_speed_ratio > 0.05 && report.peak_speed_ratio < 1.0,
        "{}",
        report.line()
    );
    // The published velocities are the field's at each sample.
    for r in &replay.rollouts {
        assert_eq!(r.velocities.len(), r.positions.len());
        let mut v = [0.0; N];
        model::GoalField::eval_towards(&model, &r.positions[3][..N], &goal(), &mut v);
        assert_eq!(v[..], r.velocities[3][..N]);
        assert!(r.velocities[3][N..].iter().all(|&x| x == 0.0));
    }
}

/// Runs `cdsp-replay` and returns its `--json` summary.
fn replay_json(args: &[&str]) -> Value {
    let out = run_ok(bin().args(args).arg("--json"));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn joint_states_read_back_by_rust_and_python_have_the_fk_of_an_independent_implementation() {
    let dir = tempfile::tempdir().unwrap();
    let (model, csv) = files(dir.path());
    let out = dir.path().join("rollouts.mcap");
    let summary = replay_json(&[s(&model), "--starts", s(&csv), "-o", s(&out)]);
    let limits = &summary["joint_limits"];
    assert_eq!(limits["rollouts"], 5, "{summary}");
    assert_eq!(limits["rollouts_outside"], 0, "{summary}");
    assert_eq!(limits["rollouts_too_fast"], 0, "{summary}");
    assert_eq!(summary["summary"]["converged"], 5, "{summary}");

    // Rust reads them back: names, positions, velocities, the space and the rows.
    let file = formats::rollouts_file::read_rollouts(&out).unwrap();
    assert_eq!((file.dim, file.space.clone()), (N, space()));
    assert_eq!(file.rollouts.len(), 5);
    let names = Side::Right.joint_names().to_vec();
    let chain = right_chain();
    let mut expected =
        json!({"names": names, "side": "right", "counts": {}, "lasts": {}, "tips": {}});
    for (k, r) in file.rollouts.iter().enumerate() {
        assert_eq!(r.joint_names, names);
        assert_eq!(r.velocities.len(), r.positions.len());
        assert_eq!(r.positions[0][..N], starts()[k][..]);
        let row = r.row.as_ref().unwrap();
        assert!(row.report.converged);
        assert_eq!(row.goal, goal().to_vec());
        let tips: Vec<[f64; 3]> = (r.positions.iter())
            .map(|p| chain.tip_pose(&p[..N]).unwrap().translation.vector.into())
            .collect();
        let key = k.to_string();
        expected["counts"][&key] = json!(r.positions.len());
        let last = |v: &[[f64; MAX_DIM]]| v.last().unwrap()[..N].to_vec();
        expected["lasts"][&key] =
            json!({"position": last(&r.positions), "velocity": last(&r.velocities)});
        expected["tips"][&key] = json!(tips);
    }
    // Python reads them with `mcap`, checks the same numbers and computes the tips with its own numpy FK.
    let expected_path = dir.path().join("expected.json");
    std::fs::write(&expected_path, expected.to_string()).unwrap();
    let script = testkit::workspace_root().join("replay/tests/py/check_joint_rollouts.py");
    let checked = testkit::run_python(&script, &[s(&out), s(&expected_path), "--tol", "1e-9"]);
    let checked: Value = serde_json::from_str(checked.trim()).unwrap();
    println!("python: {checked}");
    assert_eq!(checked["rollouts"], 5);
    assert!(checked["max_error"].as_f64().unwrap() < 1e-9, "{checked}");
    // The check measures: a tip moved by a tenth of a millimetre fails it.
    expected["tips"]["2"][10][0] = json!(expected["tips"]["2"][10][0].as_f64().unwrap() + 1e-4);
    std::fs::write(&expected_path, expected.to_string()).unwrap();
    let failed = testkit::output(Command::new(testkit::python()).arg(&script).args([
        s(&out),
        s(&expected_path),
        "--tol",
        "1e-6",
    ]));
    assert!(!failed.status.success(), "a moved tip passed the check");

    // The record: every key parses into the typed record and writes back to the same JSON.
    let mcap = McapFile::open(&out).unwrap();
    let map = mcap
        .metadata(topics::METADATA_REPLAY, "cdsp-replay")
        .unwrap();
    let record = ReplayRecord::from_map(&map).unwrap();
    let report = record.joint_limits.as_ref().unwrap();
    assert_eq!((report.rollouts, report.within()), (5, 5));
    assert_eq!(record.table.space, space());
    let again = record.to_map().unwrap();
    for (key, text) in &map {
        let a: Value = serde_json::from_str(text).unwrap();
        let b: Value = serde_json::from_str(&again[key]).unwrap();
        assert_eq!(a, b, "{key}");
    }
    assert_eq!(
        again.keys().collect::<Vec<_>>(),
        map.keys().collect::<Vec<_>>()
    );
    // The same run again writes the same bytes.
    let twice = dir.path().join("twice.mcap");
    replay_json(&[s(&model), "--starts", s(&csv), "-o", s(&twice)]);
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&twice).unwrap());
}

#[test]
fn baxter_follows_the_model_s_configurations_and_python_fk_reaches_the_tips() {
    let dir = tempfile::tempdir().unwrap();
    let (model, _) = files(dir.path());
    let one = dir.path().join("one.csv");
    let q0 = starts()[1];
    std::fs::write(&one, q0.map(|x| format!("{x}")).join(",") + "\n").unwrap();
    let out = dir.path().join("baxter.mcap");
    let png = dir.path().join("joints.png");
    let summary = replay_json(&[
        s(&model),
        "--starts",
        s(&one),
        "--robot",
        "baxter",
        "-o",
        s(&out),
        "--joints-plot",
        s(&png),
    ]);
    assert_eq!(summary["joint_limits"]["rollouts_outside"], 0, "{summary}");
    // The arm's published configuration after the approach is the model's, sample for sample.
    let file = formats::rollouts_file::read_rollouts(&out).unwrap();
    let rollout = &file.rollouts[0];
    let mcap = McapFile::open(&out).unwrap();
    let mut published: Vec<Vec<f64>> = Vec::new();
    mcap.for_each_message(|topic, _, data| {
        if topic == topics::JOINT_STATES {
            let m: contract::msgs::JointState = mcap.decode(topic, data)?;
            published.push(m.position[7..].to_vec());
        }
        Ok(())
    })
    .unwrap();
    let tail = &published[published.len() - rollout.positions.len()..];
    for (p, q) in tail.iter().zip(&rollout.positions) {
        assert_eq!(p[..], q[..N]);
    }
    // Python recomputes the gripper from every published joint state and finds the tip path.
    let script = testkit::workspace_root().join("replay/tests/py/check_baxter.py");
    let checked = testkit::run_python(&script, &[s(&out), "--tol", "1e-9"]);
    let checked: Value = serde_json::from_str(checked.trim()).unwrap();
    println!("python: {checked}");
    assert_eq!(
        checked["checked"].as_u64().unwrap(),
        rollout.positions.len() as u64
    );
    assert!(png.exists());
}

#[test]
fn a_cartesian_goal_is_solved_once_into_a_configuration_the_rollouts_reach() {
    let dir = tempfile::tempdir().unwrap();
    let (model, csv) = files(dir.path());
    let chain = right_chain();
    // A reachable point: the tip of a configuration near the training goal.
    let mut q = goal();
    q[0] += 0.2;
    q[3] -= 0.2;
    let p = chain.tip_pose(&q).unwrap().translation.vector;
    let xyz = format!("{},{},{}", p.x, p.y, p.z);
    let out = dir.path().join("goal.mcap");
    let summary = replay_json(&[
        s(&model),
        "--starts",
        s(&csv),
        "--goal-xyz",
        &xyz,
        "-o",
        s(&out),
    ]);
    assert_eq!(summary["summary"]["converged"], 5, "{summary}");
    let file = formats::rollouts_file::read_rollouts(&out).unwrap();
    let g = &file.rollouts[0].row.as_ref().unwrap().goal;
    let reached = chain.tip_pose(g).unwrap().translation.vector;
    assert!((reached - p).norm() < 1e-3, "{reached:?} vs {p:?}");
    for r in &file.rollouts {
        let end = chain.tip_pose(&r.positions.last().unwrap()[..N]).unwrap();
        assert!((end.translation.vector - p).norm() < 0.02, "{}", r.label);
    }
    // Out of reach: a clear refusal and no output.
    let far = dir.path().join("far.mcap");
    let refused = testkit::output(bin().args([s(&model), "--goal-xyz", "3,0,0", "-o", s(&far)]));
    assert_eq!(refused.status.code(), Some(1));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("out of reach of the right arm"), "{err}");
    assert!(!far.exists());
}

#[test]
fn cartesian_obstacles_are_refused_and_the_plot_has_a_panel_per_joint() {
    let dir = tempfile::tempdir().unwrap();
    let (model, csv) = files(dir.path());
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "method = \"modulation\"\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0.5, 0.0, 0.0]\nradius = 0.1\n",
    )
    .unwrap();
    let out = dir.path().join("o.mcap");
    let refused = testkit::output(bin().args([s(&model), "--obstacles", s(&scene), "-o", s(&out)]));
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("joint space") && err.contains("right_s0"),
        "{err}"
    );
    assert!(!out.exists());

    let png = dir.path().join("joints.png");
    run_ok(bin().args([s(&model), "--starts", s(&csv), "--plot", s(&png)]));
    let (w, h) = image::image_dimensions(&png).unwrap();
    let (pw, ph) = replay::plot::JOINT_PANEL;
    assert_eq!((w, h), (pw, 70 + ph * N as u32));
}

#[test]
fn a_task_of_joint_space_segments_drives_the_model_s_arm_and_refuses_the_other() {
    let dir = tempfile::tempdir().unwrap();
    let (model, _) = files(dir.path());
    let list = |q: [f64; N]| q.map(|x| format!("{x}")).join(", ");
    let (home, g) = (starts()[0], goal());
    let mut near = g;
    near[1] += 0.2;
    near[5] -= 0.3;
    let task = |arm: &str| {
        format!(
            "[home]\n{arm} = [{}]\n[[segment]]\nname = \"reach\"\narm = \"{arm}\"\ngoal = [{}]\ndwell_s = 0.5\n\
             [[segment]]\nname = \"shift\"\narm = \"{arm}\"\ngoal = [{}]\n",
            list(home),
            list(g),
            list(near)
        )
    };
    let path = dir.path().join("task.toml");
    std::fs::write(&path, task("right")).unwrap();
    let out = dir.path().join("task.mcap");
    let summary = replay_json(&[
        s(&model),
        "--task",
        s(&path),
        "--robot",
        "baxter",
        "-o",
        s(&out),
    ]);
    assert_eq!(summary["summary"]["converged"], 2, "{summary}");
    assert_eq!(summary["joint_limits"]["rollouts_outside"], 0, "{summary}");
    let file = formats::rollouts_file::read_rollouts(&out).unwrap();
    let (a, b) = (&file.rollouts[0], &file.rollouts[1]);
    // The second segment continues from where the first ended, after its dwell.
    assert_eq!(b.positions[0], *a.positions.last().unwrap());
    assert!(b.stamps_ns[0] >= *a.stamps_ns.last().unwrap());

    std::fs::write(&path, task("left")).unwrap();
    let left = dir.path().join("left.mcap");
    let refused = testkit::output(bin().args([
        s(&model),
        "--task",
        s(&path),
        "--robot",
        "baxter",
        "-o",
        s(&left),
    ]));
    assert_eq!(refused.status.code(), Some(1));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("is for the left arm, but the model's joints are the right arm's"),
        "{err}"
    );
    assert!(!left.exists());
}

/// Without a robot, `--rrd` of a joint-space replay plots every joint of the demonstrations and rollouts (the
/// `joint_replay` layout), read back by the Rerun SDK: the rollouts' values are the MCAP's, from t = 0.
#[test]
fn the_rerun_recording_plots_every_joint_of_the_demonstrations_and_rollouts() {
    let dir = tempfile::tempdir().unwrap();
    let (model, csv) = files(dir.path());
    let (out, rrd) = (dir.path().join("rollouts.mcap"), dir.path().join("run.rrd"));
    run_ok(bin().args([
        s(&model),
        "--starts",
        s(&csv),
        "-o",
        s(&out),
        "--rrd",
        s(&rrd),
    ]));
    testkit::rerun_rrd_verify(&[&rrd]);
    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    let dump: Value = serde_json::from_str(&testkit::run_python(
        &script,
        &[s(&rrd), "/plots/coordinates"],
    ))
    .unwrap();
    assert_eq!(dump["blueprints"], json!(["cdsp-replay"]));
    let entities = &dump["recordings"][0]["entities"];
    let file = formats::rollouts_file::read_rollouts(&out).unwrap();
    let names = Side::Right.joint_names();
    for (k, r) in file.rollouts.iter().enumerate() {
        for (c, name) in names.iter().enumerate() {
            let e = &entities[format!("/plots/coordinates/{c}/rollout_{k}")];
            let rows = e["rows"].as_array().unwrap();
            assert_eq!(rows.len(), r.positions.len());
            for (row, p) in rows.iter().zip(&r.positions) {
                assert_eq!(row["components"]["Scalars:scalars"], json!([p[c]]));
            }
            let label = e["static"]["SeriesLines:names"].to_string();
            assert!(label.contains(name.as_str()), "{label}");
        }
    }
    let demos = (0..5)
        .flat_map(|k| (0..N).map(move |c| format!("/plots/coordinates/{c}/demo_{k}")))
        .filter(|e| {
            entities[e]["rows"]
                .as_array()
                .is_some_and(|r| !r.is_empty())
        })
        .count();
    assert_eq!(demos, 5 * N);
}
