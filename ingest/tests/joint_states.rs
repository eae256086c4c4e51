//! Joint states (`sensor_msgs/JointState`, kinesthetic teaching) against bags written by Python `rosbags`
//! (an independent implementation): `tests/py/write_joint_state_bags.py` writes each variant as a ROS 1 bag
//! and as rosbag2 MCAP and sqlite3 bags, with what ingest must make of them; the demos files are read back
//! by the Python `mcap` reader (`tests/py/check_joint_demos_mcap.py`), and the sample's ingest is checked
//! against its ground truth and for reproducible bytes.

use ingest::job::{Ingested, Job, JobError};
use ingest::pipeline::Settings;
use ingest::sources::joint_state::JointStateRequest;
use ingest::sources::SourceOptions;
use serde_json::Value;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The bags of one variant in a directory of their own, removed when the test ends.
struct Variant {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
    spec: Value,
}

fn variant(name: &str) -> Variant {
    let tmp = tempfile::Builder::new()
        .prefix("cdsp-joint-states-")
        .tempdir()
        .unwrap();
    let dir = tmp.path().to_path_buf();
    let script = testkit::workspace_root().join("ingest/tests/py/write_joint_state_bags.py");
    testkit::run_python(&script, &[name, dir.to_str().unwrap()]);
    let text = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
    Variant {
        _tmp: tmp,
        dir,
        spec: serde_json::from_str(&text).unwrap(),
    }
}

impl Variant {
    /// The variant's three recordings: ROS 1, rosbag2 MCAP, rosbag2 sqlite3.
    fn files(&self) -> Vec<PathBuf> {
        ["ros1", "mcap", "sqlite3"]
            .iter()
            .map(|k| self.dir.join(self.spec["files"][k].as_str().unwrap()))
            .collect()
    }

    fn request(&self) -> JointStateRequest {
        JointStateRequest {
            topic: self.spec["topic"].as_str().unwrap().into(),
            joints: strings(&self.spec["joints"]),
            prismatic: Vec::new(),
        }
    }
}

fn strings(v: &Value) -> Vec<String> {
    (v.as_array().unwrap().iter())
        .map(|s| s.as_str().unwrap().to_owned())
        .collect()
}

fn numbers(v: &Value) -> Vec<f64> {
    (v.as_array().unwrap().iter())
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn defaults(_dim: usize) -> Result<Settings, String> {
    Ok(Settings::defaults_for_joints())
}

fn ingest(path: &Path, request: JointStateRequest) -> Result<Ingested, JobError> {
    let job = Job {
        source: SourceOptions {
            joint_state: Some(request),
            ..SourceOptions::default()
        },
        joint: None,
        skeleton: false,
        settings: &defaults,
        batch: false,
    };
    let content = ingest::sources::content_file(path).unwrap();
    job.ingest(path, &content, false)
}

/// Every variant of the writer, in every format: the demonstrations it expects (reaches found, their
/// stamps and configurations, the goal, sample counts, unwrapped and still joints), or its error.
#[test]
fn every_variant_in_every_format_gives_what_the_writer_expects() {
    for name in [
        "six_joint",
        "baxter",
        "shuffled",
        "missing",
        "nan",
        "duplicate_stamps",
        "conflicting_stamps",
        "backwards_stamps",
        "not_joint_state",
        "no_motion",
        "spread",
        "wrap",
        "still_joint",
    ] {
        let v = variant(name);
        let expect = &v.spec["expect"];
        for path in v.files() {
            let what = format!("{name} {}", path.display());
            match ingest(&path, v.request()) {
                Err(e) => {
                    let kind = expect["error"]
                        .as_str()
                        .unwrap_or_else(|| panic!("{what}: {e}"));
                    let text = format!(
                        "{e}: {}",
                        e.source().map(|s| s.to_string()).unwrap_or_default()
                    );
                    for needle in strings(&expect["needles"]) {
                        assert!(text.contains(&needle), "{what}: {kind}: {text}");
                    }
                    let words = match kind {
                        "conflicting_duplicate" => "duplicate stamps",
                        "backwards_stamp" => "go backwards",
                        "not_joint_state" => "not sensor_msgs/JointState",
                        "no_motion" => "none of the chosen joints moved",
                        "spread" => "end in different configurations",
                        other => panic!("{what}: unknown error kind {other}"),
                    };
                    assert!(text.contains(words), "{what}: {text}");
                }
                Ok(item) => {
                    assert!(expect.get("error").is_none(), "{what}: accepted");
                    check_demos(&what, &v.spec, &item);
                }
            }
        }
    }
}

fn check_demos(what: &str, spec: &Value, item: &Ingested) {
    let expect = &spec["expect"];
    let report = &item.outcome.report;
    let joints = strings(&spec["joints"]);
    let n = joints.len();
    assert_eq!(item.outcome.space.joint_names(), joints, "{what}");
    assert_eq!((item.dim, report.dim), (n, n), "{what}");
    let demos = &item.outcome.demos;
    let reaches = expect["reaches"].as_array().unwrap();
    assert_eq!(
        demos.len(),
        expect["demos"].as_u64().unwrap() as usize,
        "{what}"
    );
    assert_eq!(demos.len(), reaches.len(), "{what}");
    let samples = &spec["samples"];
    let count = |k: &str| samples[k].as_u64().unwrap() as usize;
    assert_eq!(report.samples.total, count("messages"), "{what}");
    assert_eq!(
        report.samples.untracked,
        count("lacking") + count("nan"),
        "{what}"
    );
    assert_eq!(report.samples.duplicates, count("duplicates"), "{what}");
    assert!(
        distance(&report.goal, &numbers(&expect["goal"])) < 0.03,
        "{what}: goal {:?}",
        report.goal
    );
    for (k, (demo, reach)) in demos.iter().zip(reaches).enumerate() {
        let (start, end) = (
            demo.stamps_ns[0] as f64,
            *demo.stamps_ns.last().unwrap() as f64,
        );
        let (want_start, want_end) = (
            reach["start_stamp_ns"].as_f64().unwrap(),
            reach["end_stamp_ns"].as_f64().unwrap(),
        );
        assert!(
            (start - want_start).abs() < 0.3e9,
            "{what} demo {k}: starts at {start}, reach at {want_start}"
        );
        assert!(
            (end - want_end).abs() < 0.3e9,
            "{what} demo {k}: ends at {end}, reach at {want_end}"
        );
        let last = demo.coords(demo.len() - 1);
        assert!(
            distance(last, &numbers(&reach["end"])) < 0.03,
            "{what} demo {k}: ends at {last:?}"
        );
        for (p, v) in demo.positions.iter().zip(&demo.velocities) {
            assert!(
                p.iter().chain(v.iter()).all(|x| x.is_finite()),
                "{what} demo {k}: not finite"
            );
            assert!(
                p.as_slice()[n..].iter().all(|&x| x == 0.0),
                "{what}: padding"
            );
        }
        // Unwrapped: no step between samples is a wrap.
        for w in demo.positions.windows(2) {
            assert!(
                (w[1] - w[0]).amax() < 0.2,
                "{what} demo {k}: a step of {}",
                (w[1] - w[0]).amax()
            );
        }
    }
    for still in strings(&expect["still_joints"]) {
        let j = joints.iter().position(|x| *x == still).unwrap();
        for demo in demos {
            let values: Vec<f64> = demo.positions.iter().map(|p| p[j]).collect();
            let range = values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - values.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(range < 0.01, "{what}: still joint {still} moves by {range}");
        }
    }
}

fn cdsp_ingest(args: &[&dyn AsRef<std::ffi::OsStr>]) -> std::process::Output {
    testkit::output(
        Command::new(env!("CARGO_BIN_EXE_cdsp-ingest"))
            .args(args)
            .env("RUST_LOG", "warn"),
    )
}

/// The command line: `--list` names each JointState topic's joints; `--arm right` writes demonstrations
/// that the Python `mcap` reader decodes as JointState messages with names, as cdsp's own reader does;
/// errors leave no output.
#[test]
fn the_command_lists_writes_joint_states_python_reads_and_refuses_bad_joints() {
    let v = variant("baxter");
    let dir = tempfile::tempdir().unwrap();
    for path in v.files() {
        let listed = cdsp_ingest(&[&"--list", &"--json", &path]);
        assert!(
            listed.status.success(),
            "{}",
            String::from_utf8_lossy(&listed.stderr)
        );
        let listing: Value = serde_json::from_slice(&listed.stdout).unwrap();
        let joints = strings(&listing["topics"]["/robot/joint_states"]["joints"]);
        assert_eq!(
            joints,
            strings(&v.spec["joint_names"]),
            "{}",
            path.display()
        );
        let text = String::from_utf8(cdsp_ingest(&[&"--list", &path]).stdout).unwrap();
        assert!(
            text.contains("joints: head_nod, head_pan, left_e0"),
            "{text}"
        );
        // A bag of joint states only has no skeleton to describe, and says how to ingest it.
        assert!(
            text.contains("no skeleton or point tracks") && text.contains("--joint-state TOPIC"),
            "{text}"
        );
        assert!(!text.contains("-D)"), "{text}");

        let out = dir.path().join("demos.mcap");
        let made = cdsp_ingest(&[
            &path,
            &"--joint-state",
            &"/robot/joint_states",
            &"--arm",
            &"right",
            &"-o",
            &out,
        ]);
        assert!(
            made.status.success(),
            "{}",
            String::from_utf8_lossy(&made.stderr)
        );
        let script = testkit::workspace_root().join("ingest/tests/py/check_joint_demos_mcap.py");
        let python: Value =
            serde_json::from_str(&testkit::run_python(&script, &[out.to_str().unwrap()])).unwrap();
        let set = ingest::read_demonstrations(&out).unwrap();
        assert_eq!(strings(&python["joints"]), set.record.space.joint_names());
        let demos = python["demos"].as_array().unwrap();
        assert_eq!(demos.len(), set.demos.len());
        for (py, demo) in demos.iter().zip(&set.demos) {
            let stamps: Vec<u64> = (py["stamps"].as_array().unwrap().iter())
                .map(|s| s.as_u64().unwrap())
                .collect();
            assert_eq!(stamps, demo.stamps_ns);
            for (i, p) in py["positions"].as_array().unwrap().iter().enumerate() {
                assert_eq!(numbers(p), demo.coords(i));
            }
        }
        std::fs::remove_file(&out).unwrap();

        for (args, needles) in [
            (
                &["--joints", "right_s0,right_x9"][..],
                &["no joint \"right_x9\"", "right_w2", "head_pan"][..],
            ),
            (
                &["--joints", "left_s0,left_s1"][..],
                &["none of the chosen joints moved"][..],
            ),
        ] {
            let mut argv: Vec<&dyn AsRef<std::ffi::OsStr>> =
                vec![&path, &"--joint-state", &"/robot/joint_states", &"-o", &out];
            argv.extend(args.iter().map(|a| a as &dyn AsRef<std::ffi::OsStr>));
            let refused = cdsp_ingest(&argv);
            let err = String::from_utf8_lossy(&refused.stderr);
            assert_eq!(refused.status.code(), Some(1), "{err}");
            for needle in needles {
                assert!(err.contains(needle), "{args:?}: {err}");
            }
            assert!(!out.exists(), "{args:?} left an output");
        }
    }
    let usage = cdsp_ingest(&[
        &v.files()[0],
        &"--arm",
        &"right",
        &"-o",
        &dir.path().join("x.mcap"),
    ]);
    assert_eq!(usage.status.code(), Some(2));
}

/// The sample: the five reaches of its ground truth, in the ROS 1 bag and the rosbag2 MCAP bag alike, and
/// the same bytes every time.
#[test]
fn the_baxter_sample_gives_its_five_reaches_reproducibly() {
    let root = testkit::workspace_root();
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("sample_logs/baxter_teach.truth.json")).unwrap(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = Vec::new();
    for (i, input) in ["baxter_teach.bag", "baxter_teach.bag", "baxter_teach_ros2"]
        .iter()
        .enumerate()
    {
        let out = dir.path().join(format!("{i}.mcap"));
        let made = cdsp_ingest(&[
            &root.join("sample_logs").join(input),
            &"--joint-state",
            &"/robot/joint_states",
            &"--arm",
            &"right",
            &"-o",
            &out,
        ]);
        assert!(
            made.status.success(),
            "{}",
            String::from_utf8_lossy(&made.stderr)
        );
        bytes.push(std::fs::read(&out).unwrap());
        let set = ingest::read_demonstrations(&out).unwrap();
        assert_eq!(set.record.space.joint_names(), strings(&truth["joints"]));
        let reaches = truth["reaches"].as_array().unwrap();
        assert_eq!(set.demos.len(), reaches.len());
        for (k, (demo, reach)) in set.demos.iter().zip(reaches).enumerate() {
            let start = reach
                .get("kept_start_stamp_ns")
                .unwrap_or(&reach["start_stamp_ns"])
                .as_f64()
                .unwrap();
            let end = reach["end_stamp_ns"].as_f64().unwrap();
            assert!(
                (demo.stamps_ns[0] as f64 - start).abs() < 0.3e9,
                "demo {k} starts at {}",
                demo.stamps_ns[0]
            );
            assert!(
                (*demo.stamps_ns.last().unwrap() as f64 - end).abs() < 0.3e9,
                "demo {k} ends late"
            );
            assert!(
                distance(demo.coords(demo.len() - 1), &numbers(&reach["end"])) < 0.03,
                "demo {k}"
            );
        }
    }
    assert_eq!(bytes[0], bytes[1], "the same bag gave different bytes");
}

/// `--prismatic` marks chosen joints as metres in the demos file (the others stay radians); a joint that is not
/// chosen is a usage error that writes nothing.
#[test]
fn prismatic_joints_are_recorded_in_metres() {
    let root = testkit::workspace_root();
    let bag = root.join("sample_logs/baxter_teach.bag");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos.mcap");
    let made = cdsp_ingest(&[
        &bag,
        &"--joint-state",
        &"/robot/joint_states",
        &"--arm",
        &"right",
        &"--prismatic",
        &"right_w2",
        &"-o",
        &out,
    ]);
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let set = ingest::read_demonstrations(&out).unwrap();
    let units: Vec<(String, formats::JointUnit)> = (set.record.space.joints().iter())
        .map(|j| (j.name.clone(), j.unit))
        .collect();
    assert_eq!(units.len(), 7);
    for (name, unit) in &units {
        let want = if name == "right_w2" {
            formats::JointUnit::Metre
        } else {
            formats::JointUnit::Radian
        };
        assert_eq!(*unit, want, "{name}");
    }
    let wrong = dir.path().join("wrong.mcap");
    let refused = cdsp_ingest(&[
        &bag,
        &"--joint-state",
        &"/robot/joint_states",
        &"--arm",
        &"right",
        &"--prismatic",
        &"head_pan",
        &"-o",
        &wrong,
    ]);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--prismatic head_pan is not one of the chosen joints (right_s0"),
        "{err}"
    );
    assert!(!wrong.exists());
}
