//! `cdsp-ingest` as a user runs it: the sample recording gives the true reaches, reruns are
//! byte-identical, Python `mcap` reads every record, and every bad input of issue 2 is refused with a
//! clear message, a non-zero exit and no output file. Bad inputs are written by Python `rosbags`
//! (tests/py/make_cli_inputs.py) or derived from the sample bag by cutting or patching bytes.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    testkit::workspace_root()
}

fn sample_bag() -> PathBuf {
    root().join("sample_logs/kinect_reach.bag")
}

fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cdsp-ingest"));
    cmd.env("RUST_BACKTRACE", "0").env_remove("RUST_LOG");
    for a in args {
        cmd.arg(a);
    }
    testkit::output(&mut cmd)
}

fn stdout(o: &Output) -> String {
    assert!(
        o.status.success(),
        "cdsp-ingest failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// The bags of make_cli_inputs.py, in a directory of the calling test (removed when it ends).
fn inputs() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    testkit::run_python(
        &root().join("ingest/tests/py/make_cli_inputs.py"),
        &[dir.path().to_str().unwrap()],
    );
    dir
}

fn json_run(input: &Path, extra: &[&str]) -> (tempfile::TempDir, PathBuf, Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos.mcap");
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&input, &"-o", &out, &"--json"];
    for e in extra {
        args.push(e);
    }
    let summary: Value = serde_json::from_str(&stdout(&run(&args))).unwrap();
    (dir, out, summary)
}

/// Runs a case that must fail: non-zero exit, every `needle` in the message, no file in the output directory.
fn refused(input: &Path, extra: &[&str], needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demos.mcap");
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&input, &"-o", &out];
    for e in extra {
        args.push(e);
    }
    let o = run(&args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !o.status.success(),
        "{} {extra:?} should fail; stdout:\n{}",
        input.display(),
        String::from_utf8_lossy(&o.stdout)
    );
    for n in needles {
        assert!(
            err.contains(n),
            "message for {} lacks {n:?}:\n{err}",
            input.display()
        );
    }
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "files left behind: {left:?}");
    err
}

#[test]
fn the_sample_recording_gives_exactly_the_true_reaches() {
    let truth: Value = serde_json::from_slice(
        &std::fs::read(root().join("sample_logs/kinect_reach.truth.json")).unwrap(),
    )
    .unwrap();
    let (_dir, _out, summary) = json_run(&sample_bag(), &[]);
    let report = &summary["report"];
    let origin = report["recording_start_ns"].as_u64().unwrap();
    let at = |v: &Value| (v.as_u64().unwrap() - origin) as f64 * 1e-9;
    let reaches = truth["reaches"].as_array().unwrap();
    let demos = report["demos"].as_array().unwrap();
    assert_eq!(demos.len(), reaches.len(), "{report:#}");
    for (d, r) in demos.iter().zip(reaches) {
        let (start, end) = (d["start_s"].as_f64().unwrap(), d["end_s"].as_f64().unwrap());
        assert!(
            (start - at(&r["start_stamp_ns"])).abs() < 0.15,
            "start {start} vs truth {}",
            at(&r["start_stamp_ns"])
        );
        assert!(
            (end - at(&r["end_stamp_ns"])).abs() < 0.15,
            "end {end} vs truth {}",
            at(&r["end_stamp_ns"])
        );
        let dist = |key: &str, p: &Value| {
            (0..3)
                .map(|i| (d[key][i].as_f64().unwrap() - p[i].as_f64().unwrap()).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        assert!(
            dist("start", &r["start"]) < 0.02 && dist("end", &r["end"]) < 0.02,
            "{d}"
        );
    }
    let goal_error = (0..3)
        .map(|i| (report["goal"][i].as_f64().unwrap() - truth["goal"][i].as_f64().unwrap()).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        goal_error < 0.03,
        "goal {} vs truth {}",
        report["goal"],
        truth["goal"]
    );
    // Every return stroke is among the dropped segments, with a reason.
    let dropped = report["dropped"].as_array().unwrap();
    for r in truth["returns"].as_array().unwrap() {
        let (a, b) = (at(&r["start_stamp_ns"]), at(&r["end_stamp_ns"]));
        assert!(
            dropped.iter().any(|d| d["start_s"].as_f64().unwrap() < b
                && d["end_s"].as_f64().unwrap() > a
                && d["reason"]["kind"].is_string()),
            "return {a}-{b} not reported as dropped: {dropped:#?}"
        );
    }
    assert_eq!(report["user"], "1");
    assert_eq!(report["frame_id"], truth["frame_id"]);
    assert_eq!(report["samples"]["untracked"], 3, "the three zero frames");
}

#[test]
fn the_ros2_copy_gives_the_same_demonstrations() {
    let (_a, ros1, _) = json_run(&sample_bag(), &[]);
    let (_b, ros2, _) = json_run(&root().join("sample_logs/kinect_reach_ros2"), &[]);
    let (ros1, ros2) = (
        ingest::read_demonstrations(&ros1).unwrap(),
        ingest::read_demonstrations(&ros2).unwrap(),
    );
    assert_eq!(ros1.demos, ros2.demos);
    assert_eq!(ros2.record.sources[0].format, ingest::Format::Rosbag2Mcap);
}

#[test]
fn reruns_are_byte_identical_and_python_mcap_reads_every_record() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    stdout(&run(&[&sample_bag(), &"-o", &a]));
    stdout(&run(&[&sample_bag(), &"-o", &b]));
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "reruns differ"
    );

    let python: Value = serde_json::from_str(&testkit::run_python(
        &root().join("ingest/tests/py/check_demos_mcap.py"),
        &[a.to_str().unwrap()],
    ))
    .unwrap();
    let ours = ingest::read_demonstrations(&a).unwrap();
    let demos = python["demos"].as_array().unwrap();
    assert_eq!(demos.len(), ours.demos.len());
    assert_eq!(
        python["messages"].as_u64().unwrap() as usize,
        2 * ours.demos.iter().map(|d| d.len()).sum::<usize>()
    );
    for (py, demo) in demos.iter().zip(&ours.demos) {
        let stamps: Vec<u64> = serde_json::from_value(py["stamps_ns"].clone()).unwrap();
        assert_eq!(stamps, demo.stamps_ns);
        let positions: Vec<[f64; 3]> = serde_json::from_value(py["positions"].clone()).unwrap();
        let velocities: Vec<[f64; 3]> = serde_json::from_value(py["velocities"].clone()).unwrap();
        for ((p, v), (q, w)) in positions
            .iter()
            .zip(&velocities)
            .zip(demo.positions.iter().zip(&demo.velocities))
        {
            assert_eq!(p, &[q[0], q[1], q[2]]);
            assert_eq!(v, &[w[0], w[1], w[2]]);
        }
    }
    let record = &python["record"];
    assert_eq!(
        record["sources"][0]["sha256"],
        contract::sha256_file(&sample_bag()).unwrap()
    );
    assert_eq!(record["sources"][0]["format"], "ros1-bag");
    assert_eq!(
        record["settings"]["smoothing"],
        serde_json::json!({"kind": "savitzky_golay", "window": 9, "order": 3})
    );
    assert_eq!(serde_json::to_value(&ours.record).unwrap(), *record);
}

#[test]
fn the_raw_skeleton_rides_along_on_tf_when_asked() {
    let (_a, plain, _) = json_run(&sample_bag(), &[]);
    let (_b, with, _) = json_run(&sample_bag(), &["--skeleton"]);
    let python: Value = serde_json::from_str(&testkit::run_python(
        &root().join("ingest/tests/py/check_demos_mcap.py"),
        &[with.to_str().unwrap()],
    ))
    .unwrap();
    // 623 frames of 15 joints, less the three frames where the hand was reported at zero (untracked).
    assert_eq!(python["skeleton_transforms"], 623 * 15 - 3);
    assert_eq!(python["record"]["settings"]["skeleton"], true);
    let (a, b) = (
        ingest::read_demonstrations(&plain).unwrap(),
        ingest::read_demonstrations(&with).unwrap(),
    );
    assert_eq!(a.demos, b.demos);
}

#[test]
fn list_shows_topics_frames_users_joints_and_spans() {
    let text = stdout(&run(&[&"--list", &sample_bag()]));
    for needle in [
        "ros1-bag",
        "/tf",
        "9345",
        "frames: openni_depth_frame",
        "users: 1",
        "right_hand",
        "left_foot",
    ] {
        assert!(text.contains(needle), "--list lacks {needle:?}:\n{text}");
    }
    let listing: Value =
        serde_json::from_str(&stdout(&run(&[&"--list", &"--json", &sample_bag()]))).unwrap();
    assert_eq!(listing["topics"]["/tf"]["messages"], 9345);
    assert_eq!(listing["joints"].as_array().unwrap().len(), 15);
    let hand = listing["tracks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["joint"] == "right_hand")
        .unwrap()
        .clone();
    assert_eq!(
        (hand["samples"].as_u64(), hand["tracked"].as_u64()),
        (Some(623), Some(620))
    );
    assert!(hand["end_s"].as_f64().unwrap() > 20.0);
}

#[test]
fn help_explains_every_option() {
    let help = stdout(&run(&[&"--help"]));
    for option in [
        "--output",
        "--list",
        "--joint",
        "--user",
        "--topic",
        "--segment",
        "--keep-all",
        "--smooth",
        "--rest-speed",
        "--move-speed",
        "--min-duration",
        "--max-speed",
        "--max-gap",
        "--goal-radius",
        "--json",
        "--verbose",
    ] {
        let line = help
            .lines()
            .position(|l| l.trim_start().starts_with(option) || l.contains(&format!(", {option}")))
            .unwrap_or_else(|| panic!("{option} missing:\n{help}"));
        let explained = help
            .lines()
            .nth(line + 1)
            .is_some_and(|l| l.trim().len() > 20);
        assert!(explained, "{option} has no explanation:\n{help}");
    }
}

#[test]
fn windows_keep_all_and_the_default_user() {
    let inputs = inputs();
    let (_d, _o, windows) = json_run(
        &sample_bag(),
        &["--segment", "0.5:2.5", "--segment", "4.6:6.5"],
    );
    let demos = windows["report"]["demos"].as_array().unwrap();
    assert_eq!(demos.len(), 2);
    assert!(
        demos[0]["start_s"].as_f64().unwrap() >= 0.5 && demos[0]["end_s"].as_f64().unwrap() <= 2.5
    );
    assert_eq!(windows["report"]["segmentation"], "windows");

    let (_d, _o, all) = json_run(&sample_bag(), &["--keep-all"]);
    // 5 reaches and the 4 returns that are tracked from rest to rest (the dropout cuts the fifth).
    assert_eq!(
        all["report"]["demos"].as_array().unwrap().len(),
        9,
        "{:#}",
        all["report"]
    );

    let (_d, _o, two) = json_run(&inputs.path().join("two_users.bag"), &[]);
    assert_eq!(two["report"]["user"], "2");
    assert!(two["report"]["user_choice"]
        .as_str()
        .unwrap()
        .contains("tracked longest"));
    refused(
        &inputs.path().join("two_users.bag"),
        &["--user", "3"],
        &["no user \"3\"", "1, 2"],
    );
}

#[test]
fn files_that_are_not_valid_bags_are_refused() {
    let inputs = inputs();
    let dir = tempfile::tempdir().unwrap();
    let bag = std::fs::read(sample_bag()).unwrap();

    let text = dir.path().join("notes.bag");
    std::fs::write(&text, "this is not a bag\n").unwrap();
    refused(&text, &[], &["notes.bag", "unrecognised file format"]);

    let truncated = dir.path().join("truncated.bag");
    std::fs::write(&truncated, &bag[..bag.len() * 3 / 5]).unwrap();
    refused(&truncated, &[], &["truncated.bag", "truncated"]);

    let unknown = dir.path().join("zstd.bag");
    let patched = replace_all(&bag, b"compression=none", b"compression=zstd");
    assert_ne!(patched, bag);
    std::fs::write(&unknown, patched).unwrap();
    refused(&unknown, &[], &["zstd.bag", "zstd"]);

    // Overwrite bytes in the middle of a bz2 chunk: decompression must fail.
    let bz2 = std::fs::read(inputs.path().join("bz2.bag")).unwrap();
    let start = find(&bz2, b"BZh").expect("a bz2 stream");
    let mut corrupt = bz2.clone();
    for b in &mut corrupt[start + 40..start + 140] {
        *b ^= 0x5a;
    }
    let corrupt_path = dir.path().join("corrupt.bag");
    std::fs::write(&corrupt_path, corrupt).unwrap();
    refused(&corrupt_path, &[], &["corrupt.bag", "bz2"]);
}

#[test]
fn missing_topics_joints_and_users_list_what_exists() {
    let inputs = inputs();
    refused(
        &inputs.path().join("not_tf.bag"),
        &[],
        &["no topic /tf", "/camera/points"],
    );
    refused(&sample_bag(), &["--topic", "/nope"], &["/nope", "/tf"]);
    refused(
        &sample_bag(),
        &["--joint", "left_wrist"],
        &["no joint \"left_wrist\"", "right_hand", "left_foot"],
    );
    refused(
        &sample_bag(),
        &["--user", "7"],
        &["no user \"7\"", "users that exist: 1"],
    );
}

#[test]
fn unusable_samples_are_refused() {
    let inputs = inputs();
    refused(
        &inputs.path().join("all_zero.bag"),
        &[],
        &["right_hand of user 1", "none of its 60 samples is tracked"],
    );
    refused(
        &inputs.path().join("all_nan.bag"),
        &[],
        &["none of its 60 samples is tracked", "NaN"],
    );
    refused(
        &inputs.path().join("backwards.bag"),
        &[],
        &["backwards at sample 12"],
    );
    refused(
        &inputs.path().join("duplicate.bag"),
        &[],
        &["samples 11 and 12 share the time stamp", "duplicate"],
    );
    refused(
        &inputs.path().join("short.bag"),
        &[],
        &["5 samples", "smoothing window 9,3"],
    );
    // Without smoothing 5 samples are enough to work with; the refusal is then for the next reason (rest only).
    refused(
        &inputs.path().join("short.bag"),
        &["--smooth", "none"],
        &["never moved"],
    );
    refused(&sample_bag(), &["--smooth", "8,3"], &["odd"]);
}

#[test]
fn outputs_that_would_overwrite_the_input_or_cannot_be_written_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.bag");
    std::fs::copy(sample_bag(), &input).unwrap();
    let before = contract::sha256_file(&input).unwrap();
    let o = run(&[&input, &"-o", &dir.path().join("./in.bag")]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("same file as the input"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        contract::sha256_file(&input).unwrap(),
        before,
        "input changed"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the input remains"
    );

    let o = run(&[&input, &"-o", &dir.path().join("no/such/dir/demos.mcap")]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("does not exist"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = run(&[&input, &"-o", &input.join("demos.mcap")]);
    assert!(!o.status.success(), "a file is not a directory");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "nothing written"
    );
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn replace_all(hay: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let mut out = hay.to_vec();
    let mut i = 0;
    while let Some(k) = find(&out[i..], from) {
        out[i + k..i + k + from.len()].copy_from_slice(to);
        i += k + from.len();
    }
    out
}

#[test]
fn a_lasa_file_gives_its_seven_demonstrations_with_the_source_positions() {
    let mat = testkit::lasa_dir().join("Angle.mat");
    let (_d, out, summary) = json_run(&mat, &["--smooth", "none"]);
    assert_eq!(summary["report"]["segmentation"], "one-per-episode");
    assert_eq!(
        summary["report"]["joint"], "pen",
        "the only joint is the default"
    );
    let set = ingest::read_demonstrations(&out).unwrap();
    assert_eq!((set.demos.len(), set.record.dim), (7, 2));
    // scipy reads the same file independently; positions must equal the source's.
    let script = "import json, sys\nfrom scipy.io import loadmat\nm = loadmat(sys.argv[1], simplify_cells=True)\nprint(json.dumps([d['pos'].T.tolist() for d in m['demos']]))";
    let o = testkit::output(
        Command::new(testkit::python())
            .arg("-c")
            .arg(script)
            .arg(&mat),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let scipy: Vec<Vec<[f64; 2]>> = serde_json::from_slice(&o.stdout).unwrap();
    for (demo, pos) in set.demos.iter().zip(&scipy) {
        assert_eq!(demo.len(), pos.len());
        for (p, q) in demo.positions.iter().zip(pos) {
            assert!(
                (p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9 && p[2] == 0.0,
                "{p:?} vs {q:?}"
            );
        }
    }
    testkit::run_python(
        &root().join("ingest/tests/py/check_demos_mcap.py"),
        &[out.to_str().unwrap()],
    );
}

/// Copies `from` (a file or a rosbag2 directory) to `to`, creating parent directories.
fn copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    if from.is_dir() {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    } else {
        std::fs::copy(from, to).unwrap();
    }
}

/// A directory of recordings: `a.bag`, `nested/b.bag` and the rosbag2 bag `nested/run_ros2/` (copies of the
/// sample), and a README that is not a recording.
fn recordings_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    copy(&sample_bag(), &d.join("in/a.bag"));
    copy(&sample_bag(), &d.join("in/nested/b.bag"));
    copy(
        &root().join("sample_logs/kinect_reach_ros2"),
        &d.join("in/nested/run_ros2"),
    );
    std::fs::write(d.join("in/README.txt"), "not a recording\n").unwrap();
    dir
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

#[test]
fn batch_ingest_writes_one_file_per_recording_exactly_as_single_runs_do() {
    let dir = recordings_dir();
    let d = dir.path();
    let input = d.join("in");
    let out = d.join("out/");
    let o = run(&[&input, &"-o", &out, &"--json"]);
    let summary: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(summary["mode"], "per-input");
    assert_eq!(summary["succeeded"], 3);
    assert_eq!(summary["failed"], 0);
    assert_eq!(
        files_in(&out),
        ["a.demos.mcap", "b.demos.mcap", "run_ros2.demos.mcap"]
    );
    let files = summary["files"].as_array().unwrap();
    // Directory entries sorted by name: a.bag, nested/b.bag, nested/run_ros2.
    let inputs: Vec<&str> = files.iter().map(|f| f["input"].as_str().unwrap()).collect();
    let expected = [
        input.join("a.bag"),
        input.join("nested/b.bag"),
        input.join("nested/run_ros2"),
    ];
    assert_eq!(
        inputs,
        expected
            .iter()
            .map(|p| p.to_str().unwrap())
            .collect::<Vec<_>>()
    );
    for (file, recording) in files.iter().zip(&expected) {
        assert_eq!(file["ok"], true);
        assert_eq!(file["demos"], 5, "{file}");
        // Each output is byte for byte what a single-file run on that recording writes.
        let single = d.join("single.mcap");
        stdout(&run(&[recording, &"-o", &single]));
        let batch = PathBuf::from(file["output"].as_str().unwrap());
        assert_eq!(
            std::fs::read(&batch).unwrap(),
            std::fs::read(&single).unwrap(),
            "{}",
            batch.display()
        );
        std::fs::remove_file(&single).unwrap();
    }
    assert_eq!(
        files[0]["source"]["sha256"],
        contract::sha256_file(&sample_bag()).unwrap()
    );

    // One thread or two: the same bytes and the same summary.
    let out1 = d.join("one");
    let o1 = run(&[&input, &"--output-dir", &out1, &"--jobs", &"1", &"--json"]);
    let s1: Value = serde_json::from_str(&stdout(&o1)).unwrap();
    for name in files_in(&out) {
        assert_eq!(
            std::fs::read(out.join(&name)).unwrap(),
            std::fs::read(out1.join(&name)).unwrap(),
            "{name}"
        );
    }
    let strip = |s: &Value| -> Vec<Value> {
        s["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| json_without(f, "output"))
            .collect()
    };
    assert_eq!(strip(&s1), strip(&summary));
    // A recording named twice (directly and inside a directory) is refused.
    let twice = run(&[&input, &d.join("in/nested/b.bag"), &"-o", &out]);
    let err = String::from_utf8_lossy(&twice.stderr);
    assert!(
        !twice.status.success() && err.contains("same recording"),
        "{err}"
    );
    // Outputs inside the searched directory are not read back as recordings on a rerun.
    let inside = input.join("demos/");
    for _ in 0..2 {
        let s: Value =
            serde_json::from_str(&stdout(&run(&[&input, &"-o", &inside, &"--json"]))).unwrap();
        assert_eq!(
            (s["succeeded"].as_u64(), s["failed"].as_u64()),
            (Some(3), Some(0)),
            "{s}"
        );
    }

    // Text mode: one line per recording and a total.
    let text = stdout(&run(&[&input, &"-o", &d.join("out3/")]));
    assert!(
        text.contains("3 of 3 recordings ingested")
            && text.contains("b.demos.mcap (5 demonstrations)"),
        "{text}"
    );
}

fn json_without(v: &Value, key: &str) -> Value {
    let mut v = v.clone();
    v.as_object_mut().unwrap().remove(key);
    v
}

#[test]
fn batch_ingest_reports_each_failure_by_name_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    copy(&sample_bag(), &d.join("in/good.bag"));
    let bytes = std::fs::read(sample_bag()).unwrap();
    std::fs::write(d.join("in/broken.bag"), &bytes[..bytes.len() / 3]).unwrap();
    let out = d.join("out");
    let o = run(&[&d.join("in"), &"--output-dir", &out, &"--json"]);
    assert_eq!(o.status.code(), Some(1), "some recordings failed");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("broken.bag"), "{err}");
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (summary["succeeded"].as_u64(), summary["failed"].as_u64()),
        (Some(1), Some(1))
    );
    let failed = &summary["files"][0];
    assert_eq!(failed["ok"], false);
    assert!(failed["input"].as_str().unwrap().ends_with("broken.bag"));
    assert!(
        failed["error"].as_str().unwrap().contains("broken.bag"),
        "{failed}"
    );
    assert_eq!(
        files_in(&out),
        ["good.demos.mcap"],
        "the good recording is written, the broken one is not"
    );

    // Two recordings that would get the same output name: refused before anything is read or written.
    copy(&sample_bag(), &d.join("x/a.bag"));
    copy(&sample_bag(), &d.join("y/a.bag"));
    let clash = d.join("clash");
    let o = run(&[
        &d.join("x/a.bag"),
        &d.join("y/a.bag"),
        &"-o",
        &d.join("clash/"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("a.demos.mcap"), "{err}");
    assert!(err.contains("x/a.bag") && err.contains("y/a.bag"), "{err}");
    assert!(!clash.exists(), "nothing created");

    // Several recordings but one output file and no --merge: say what to do instead.
    let o = run(&[
        &d.join("x/a.bag"),
        &d.join("in/good.bag"),
        &"-o",
        &d.join("one.mcap"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--merge") && err.contains("-o DIR/"),
        "{err}"
    );
    assert!(!d.join("one.mcap").exists());
    // A directory without recordings, and a missing path.
    std::fs::create_dir_all(d.join("empty")).unwrap();
    for (input, needle) in [
        (d.join("empty"), "holds no recording"),
        (d.join("nope.bag"), "does not exist"),
    ] {
        let o = run(&[&input, &d.join("x/a.bag"), &"-o", &d.join("o/")]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle), "{err}");
    }
    assert!(!d.join("o").exists());
}

#[test]
fn merged_ingest_holds_every_recordings_demonstrations_and_names_every_input() {
    let dir = recordings_dir();
    let d = dir.path();
    let (a, b) = (d.join("in/a.bag"), d.join("in/nested/b.bag"));
    let merged = d.join("merged.mcap");
    let summary: Value = serde_json::from_str(&stdout(&run(&[
        &a, &b, &"-o", &merged, &"--merge", &"--json",
    ])))
    .unwrap();
    let set = ingest::read_demonstrations(&merged).unwrap();
    let single = d.join("single.mcap");
    stdout(&run(&[&a, &"-o", &single]));
    let one = ingest::read_demonstrations(&single).unwrap();
    assert_eq!(set.demos.len(), 10);
    assert_eq!(set.demos[..5], one.demos[..]);
    assert_eq!(set.demos[5..], one.demos[..]);
    let bag_sha = contract::sha256_file(&sample_bag()).unwrap();
    let sources: Vec<(&str, &str)> = set
        .record
        .sources
        .iter()
        .map(|s| (s.path.as_str(), s.sha256.as_str()))
        .collect();
    assert_eq!(
        sources,
        [
            (a.to_str().unwrap(), bag_sha.as_str()),
            (b.to_str().unwrap(), bag_sha.as_str())
        ]
    );
    assert_eq!(set.record.joint, "right_hand");
    assert_eq!(set.record.user.as_deref(), Some("1"));
    let stored = serde_json::to_value(&set.record.summary).unwrap();
    let parts = stored["merged"].as_array().unwrap();
    assert_eq!(parts[1]["first_demo"], 5);
    assert_eq!(parts[1]["demos"], 5);
    assert_eq!(parts[1]["source"]["path"], b.to_str().unwrap());
    assert_eq!(
        parts[0]["summary"],
        serde_json::to_value(&one.record.summary).unwrap()
    );
    assert_eq!(summary["mode"], "merged");
    assert_eq!(summary["demos"], 10);
    assert_eq!(summary["sources"][1]["sha256"], bag_sha);
    // Python mcap reads the merged file and its record too.
    let python: Value = serde_json::from_str(&testkit::run_python(
        &root().join("ingest/tests/py/check_demos_mcap.py"),
        &[merged.to_str().unwrap()],
    ))
    .unwrap();
    assert_eq!(python["demos"].as_array().unwrap().len(), 10);
    assert_eq!(python["record"]["sources"][1]["path"], b.to_str().unwrap());

    // Rerun with two threads or one: the same bytes.
    let again = d.join("again.mcap");
    stdout(&run(&[&a, &b, &"-o", &again, &"--merge", &"--jobs", &"1"]));
    assert_eq!(
        std::fs::read(&merged).unwrap(),
        std::fs::read(&again).unwrap()
    );

    // One broken recording: nothing is written, and the message names it.
    let bytes = std::fs::read(sample_bag()).unwrap();
    std::fs::write(d.join("broken.bag"), &bytes[..bytes.len() / 3]).unwrap();
    let out = d.join("never.mcap");
    let o = run(&[&a, &d.join("broken.bag"), &"-o", &out, &"--merge"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err.contains("broken.bag") && err.contains("1 of 2 recordings failed"),
        "{err}"
    );
    assert!(!out.exists());

    // Recordings of different joints cannot be merged.
    let lasa = testkit::lasa_dir().join("Angle.mat");
    let o = run(&[&a, &lasa, &"-o", &out, &"--merge"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("cannot merge") && err.contains("Angle.mat"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn help_documents_batch_use_and_exit_codes() {
    let help = stdout(&run(&[&"--help"]));
    for needle in [
        "--merge",
        "--output-dir",
        "--jobs",
        "Exit status: 0",
        "1 when any failed",
        "130",
    ] {
        assert!(help.contains(needle), "--help lacks {needle:?}:\n{help}");
    }
}
