//! End-to-end tests of `cdsp-learn` on synthetic demonstrations written with `formats::write_demos`:
//! fitting, determinism, the model file as read by Python's `mcap`, certify/info/eval, bad input, and the
//! paper's Experiment 2 (unconstrained vs certified convergence).

use contract::{AtomicOutput, Ros2McapWriter};
use formats::{Demonstration, IngestRecord, SourceRef};
use learn::Model;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `count` 3-D reaches to `goal` along arcs that first swing sideways (30 Hz, analytic velocities).
fn arcs(count: usize, samples: usize, goal: [f64; 3]) -> Vec<Demonstration> {
    (0..count)
        .map(|k| {
            let angle = 0.5 + 0.3 * k as f64;
            let start =
                Vector3::new(0.45 * angle.cos(), 0.45 * angle.sin(), 0.25) + Vector3::from(goal);
            let g = Vector3::from(goal);
            let side = Vector3::new(0.0, 0.0, 0.12);
            let total = (samples - 1) as f64 / 30.0;
            let mut positions = Vec::new();
            let mut velocities = Vec::new();
            for j in 0..samples {
                let tau = j as f64 / (samples - 1) as f64;
                // Exponential-like approach with a sideways arc: x = g + (s − g)(1 − φ) + side sin(πφ).
                let phi = 1.0 - (-4.0 * tau).exp() * (1.0 + 4.0 * tau);
                let dphi = 16.0 * tau * (-4.0 * tau).exp() / total;
                let pi = std::f64::consts::PI;
                positions.push(g + (start - g) * (1.0 - phi) + side * (pi * phi).sin());
                velocities.push(-(start - g) * dphi + side * (pi * (pi * phi).cos() * dphi));
            }
            let (positions, velocities) = (
                positions
                    .into_iter()
                    .map(formats::point::from_xyz)
                    .collect(),
                velocities
                    .into_iter()
                    .map(formats::point::from_xyz)
                    .collect(),
            );
            Demonstration {
                frame_id: "openni_depth_frame".into(),
                dim: 3,
                stamps_ns: (0..samples as u64)
                    .map(|j| 1_000_000_000 + j * 33_333_333)
                    .collect(),
                positions,
                velocities,
            }
        })
        .collect()
}

fn record() -> IngestRecord {
    IngestRecord {
        sources: vec![SourceRef {
            path: "synthetic.bag".into(),
            sha256: "ab".repeat(32),
            format: formats::Format::Ros1Bag,
        }],
        user: Some("1".into()),
        ..testkit::placeholder_ingest_record("right_hand", "openni_depth_frame", 3)
    }
}

fn write_demos_file(path: &Path, demos: &[Demonstration]) {
    let out = AtomicOutput::create(path, &[]).unwrap();
    let mut w = Ros2McapWriter::new(out).unwrap();
    formats::write_demos(&mut w, demos, &record()).unwrap();
    w.finish().unwrap().commit().unwrap();
}

fn cdsp_learn(args: &[&str]) -> Output {
    testkit::output(
        Command::new(env!("CARGO_BIN_EXE_cdsp-learn"))
            .args(args)
            .env("RUST_LOG", "warn"),
    )
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "failed:\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "unexpected success:\n{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

struct Files {
    _dir: tempfile::TempDir,
    root: PathBuf,
}

impl Files {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        Files { _dir: dir, root }
    }
    fn path(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
    fn s(&self, name: &str) -> String {
        self.path(name).to_string_lossy().into_owned()
    }
}

/// The paper's network, quickly: the tests that check its certificate and its Experiment 2.
const FAST: &[&str] = &["--model", "paper", "--iterations", "12", "--restarts", "2"];
/// A small flow, quickly: for the tests where the family does not matter.
const SMALL_FLOW: &[&str] = &[
    "--model",
    "flow",
    "--flow-layers",
    "4",
    "--flow-segments",
    "8",
    "--flow-levels",
    "2",
];

#[test]
fn fit_is_certified_deterministic_and_readable_by_python_mcap() {
    let f = Files::new();
    write_demos_file(&f.path("demos.mcap"), &arcs(4, 120, [0.1, -0.2, 1.5]));
    let mut args = vec![f.s("demos.mcap"), "-o".into(), f.s("a.mcap")];
    args.extend(FAST.iter().map(|s| s.to_string()));
    let args_a: Vec<&str> = args.iter().map(String::as_str).collect();
    let stdout = ok(&cdsp_learn(&args_a));
    assert!(
        stdout.contains("contracting: polynomial certificate verified"),
        "{stdout}"
    );
    args[2] = f.s("b.mcap");
    let args_b: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&cdsp_learn(&args_b));
    assert_eq!(
        std::fs::read(f.path("a.mcap")).unwrap(),
        std::fs::read(f.path("b.mcap")).unwrap(),
        "same seed, same bytes"
    );

    let model = Model::load(&f.path("a.mcap")).unwrap();
    let report = model.verify().unwrap();
    assert!(report.margin < 0.0);
    assert_eq!(model.goal().len(), 3);
    let mut v = [1.0; 3];
    model.velocity(model.goal(), model.goal(), &mut v);
    assert_eq!(v, [0.0; 3], "the goal is an equilibrium exactly");
    // A model file is also a demos file: the training demonstrations travel with the model.
    let back = formats::read_demonstrations(&f.path("a.mcap")).unwrap();
    assert_eq!(back.demos.len(), 4);
    assert_eq!(back.record, record());

    let json = testkit::run_python(
        &testkit::workspace_root().join("learn/tests/py/check_model.py"),
        &[&f.s("a.mcap")],
    );
    let summary: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(summary["profile"], "ros2");
    let attachment = &summary["attachments"]["cdsp-model.json"];
    assert_eq!(attachment["media_type"], "application/json");
    assert_eq!(
        attachment["model"]["format_version"],
        model::file::FORMAT_VERSION
    );
    assert_eq!(attachment["model"]["certificate"]["method"], "polynomial");
    let meta = &summary["metadata"]["cdsp.learn"];
    assert_eq!(
        meta["demos_sha256"],
        contract::sha256_file(&f.path("demos.mcap")).unwrap()
    );
    assert_eq!(meta["certified"], true);
    assert_eq!(meta["tool_version"], contract::TOOL_VERSION);
    assert_eq!(meta["settings"]["hidden"], 6);
    let progress = summary["progress"].as_array().unwrap();
    assert!(progress.len() >= 3, "{progress:?}");
    assert_eq!(progress[0]["phase"], "lm");
    assert!(progress
        .iter()
        .any(|p| p["phase"] == "step" && p["accepted"] == true));
    for key in [
        "iteration",
        "objective",
        "data_error",
        "constraint_margin",
        "step_size",
    ] {
        assert!(
            progress[1].get(key).is_some(),
            "progress record lacks {key}"
        );
    }
    assert_eq!(summary["topics"]["/cdsp/demos/0/position"], 120);

    let certify = ok(&cdsp_learn(&["certify", &f.s("a.mcap")]));
    assert!(
        certify.contains("margin") && certify.contains("vertex check"),
        "{certify}"
    );
    let info = ok(&cdsp_learn(&["info", &f.s("a.mcap")]));
    assert!(
        info.contains("h = 6") && info.contains("synthetic.bag") && info.contains(&"ab".repeat(32)),
        "{info}"
    );
}

#[test]
fn experiment_2_unconstrained_fails_somewhere_certified_converges_everywhere() {
    let f = Files::new();
    write_demos_file(&f.path("demos.mcap"), &arcs(4, 150, [0.0, 0.0, 1.2]));
    let mut base: Vec<String> = vec![f.s("demos.mcap"), "-o".into()];
    base.extend(FAST.iter().map(|s| s.to_string()));
    let run = |out: &str, extra: &[&str]| {
        let mut args = base.clone();
        args.insert(2, f.s(out));
        args.extend(extra.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&cdsp_learn(&refs));
    };
    run("certified.mcap", &[]);
    run("free.mcap", &["--unconstrained"]);
    run("single.mcap", &["--demos", "2"]);
    let eval = |model: &str| -> serde_json::Value {
        let json = f.s(&format!("{model}.json"));
        ok(&cdsp_learn(&[
            "eval",
            &f.s(model),
            &f.s("demos.mcap"),
            "--json",
            &json,
        ]));
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap()
    };
    let certified = eval("certified.mcap");
    let free = eval("free.mcap");
    let single = eval("single.mcap");
    eprintln!(
        "certified {} free {} single {}",
        certified["convergence"], free["convergence"], single["convergence"]
    );
    assert_eq!(certified["convergence"], 1.0, "{certified}");
    assert_eq!(single["convergence"], 1.0, "{single}");
    assert!(free["convergence"].as_f64().unwrap() < 1.0, "{free}");
    assert!(Model::load(&f.path("free.mcap")).unwrap().verify().is_err());
    let certify_free = fails(&cdsp_learn(&["certify", &f.s("free.mcap")]));
    assert!(
        certify_free.contains("no contraction certificate"),
        "{certify_free}"
    );
    assert!(Model::load(&f.path("single.mcap"))
        .unwrap()
        .verify()
        .is_ok());
}

#[test]
fn bad_input_is_refused_without_output() {
    let f = Files::new();
    let mut far = arcs(2, 60, [0.0, 0.0, 1.0]);
    far.extend(arcs(1, 60, [0.4, 0.4, 1.0]));
    write_demos_file(&f.path("far.mcap"), &far);
    let err = fails(&cdsp_learn(&[&f.s("far.mcap"), "-o", &f.s("out.mcap")]));
    assert!(
        err.contains("--goal") && err.contains("End points"),
        "{err}"
    );
    assert!(!f.path("out.mcap").exists());

    let mut nan = arcs(1, 60, [0.0, 0.0, 1.0]);
    nan[0].velocities[5][0] = f64::NAN;
    write_demos_file(&f.path("nan.mcap"), &nan);
    let err = fails(&cdsp_learn(&[&f.s("nan.mcap"), "-o", &f.s("out.mcap")]));
    assert!(err.contains("not finite"), "{err}");

    let err = fails(&cdsp_learn(&[&f.s("nan.mcap"), "-o", &f.s("nan.mcap")]));
    assert!(
        err.contains("not finite") || err.contains("same file"),
        "{err}"
    );
    let err = fails(&cdsp_learn(&[
        &f.s("far.mcap"),
        "--demos",
        "7",
        "-o",
        &f.s("out.mcap"),
    ]));
    assert!(err.contains("index 7") && err.contains("0..3"), "{err}");
    assert!(!f.path("out.mcap").exists());

    let err = fails(&cdsp_learn(&["certify", &f.s("far.mcap")]));
    assert!(err.contains("cdsp-model.json"), "{err}");
}

/// A demos file like `write_demos_file`'s, but made from the recording `source` (path and sha256).
fn write_demos_from(path: &Path, demos: &[Demonstration], source: &str) {
    let mut r = record();
    r.sources[0].path = format!("{source}.bag");
    r.sources[0].sha256 = contract::sha256_hex(source.as_bytes());
    let out = AtomicOutput::create(path, &[]).unwrap();
    let mut w = Ros2McapWriter::new(out).unwrap();
    formats::write_demos(&mut w, demos, &r).unwrap();
    w.finish().unwrap().commit().unwrap();
}

fn json_of(out: &Output) -> serde_json::Value {
    serde_json::from_str(&ok(out)).expect("--json prints one JSON object")
}

#[test]
fn several_demos_files_are_learned_together_and_each_is_named() {
    let f = Files::new();
    let goal = [0.1, -0.2, 1.5];
    let all = arcs(4, 120, goal);
    write_demos_from(&f.path("a.mcap"), &all[..2], "first");
    write_demos_from(&f.path("b.mcap"), &all[2..], "second");
    write_demos_file(&f.path("all.mcap"), &all);
    let fit = |inputs: &[String], out: &str| {
        let mut args: Vec<String> = inputs.to_vec();
        args.extend(["-o".into(), f.s(out), "--json".into()]);
        args.extend(SMALL_FLOW.iter().map(|s| s.to_string()));
        json_of(&cdsp_learn(
            &args.iter().map(String::as_str).collect::<Vec<_>>(),
        ))
    };
    let summary = fit(&[f.s("a.mcap"), f.s("b.mcap")], "ab.model.mcap");
    fit(&[f.s("all.mcap")], "all.model.mcap");

    // The same demonstrations in two files or in one give the same field.
    let ab = Model::load(&f.path("ab.model.mcap")).unwrap();
    let one = Model::load(&f.path("all.model.mcap")).unwrap();
    assert_eq!(ab.net, one.net);
    assert_eq!(ab.flow, one.flow);
    assert!(ab.flow.is_some());
    assert_eq!(ab.goal, one.goal);
    assert_eq!(ab.provenance.demos_used, [0, 1, 2, 3]);

    let sha = |name: &str| contract::sha256_file(&f.path(name)).unwrap();
    let inputs: Vec<(String, String, usize)> = ab
        .provenance
        .inputs
        .iter()
        .map(|i| (i.path.clone(), i.sha256.clone(), i.demos))
        .collect();
    assert_eq!(
        inputs,
        [
            (f.s("a.mcap"), sha("a.mcap"), 2),
            (f.s("b.mcap"), sha("b.mcap"), 2)
        ]
    );
    assert_eq!(
        ab.provenance.demos_sha256, None,
        "several files: no single demos sha256"
    );
    let recordings: Vec<&str> = ab
        .provenance
        .sources
        .iter()
        .map(|s| s.path.as_str())
        .collect();
    assert_eq!(recordings, ["first.bag", "second.bag"]);
    assert_eq!(one.provenance.demos_sha256, Some(sha("all.mcap")));

    // The --json summary and the cdsp.learn record name the same files.
    assert_eq!(summary["output"], f.s("ab.model.mcap"));
    assert_eq!(summary["sha256"], sha("ab.model.mcap"));
    assert_eq!(summary["inputs"][1]["sha256"], sha("b.mcap"));
    assert_eq!(summary["inputs"][1]["demos"], 2);
    assert_eq!(summary["certified"], true);
    assert!(summary["certificate"]["margin"].as_f64().unwrap() < 0.0);
    assert_eq!(summary["vrmse"].as_f64().unwrap(), ab.fit.vrmse);
    let stored =
        model::LearnRecord::read(&contract::McapFile::open(&f.path("ab.model.mcap")).unwrap())
            .unwrap();
    assert_eq!(
        serde_json::to_value(&stored.inputs).unwrap(),
        summary["inputs"]
    );
    assert_eq!(stored.demos_sha256, None, "learned from two files");
    // The model carries all four demonstrations and a record naming both recordings and both files.
    let carried = formats::read_demonstrations(&f.path("ab.model.mcap")).unwrap();
    assert_eq!(carried.demos, all);
    let part = carried
        .record
        .summary
        .part_of(2)
        .expect("demonstration 2 is of a part");
    assert_eq!(
        part.origin,
        formats::merge::Origin::DemosFile {
            path: f.s("b.mcap"),
            sha256: sha("b.mcap")
        }
    );
    assert_eq!(part.first_demo, 2);

    // info: the lineage from both recordings through both files to the model.
    let info = json_of(&cdsp_learn(&["info", &f.s("ab.model.mcap"), "--json"]));
    let lineage = &info["lineage"];
    assert_eq!(lineage["recordings"][1]["path"], "second.bag");
    assert_eq!(lineage["demos"][0]["path"], f.s("a.mcap"));
    assert_eq!(lineage["demos"][1]["sha256"], sha("b.mcap"));
    assert_eq!(lineage["model"]["sha256"], sha("ab.model.mcap"));
    assert_eq!(info["sha256"], sha("ab.model.mcap"));
    assert!(
        info["family"]
            .as_str()
            .unwrap()
            .starts_with("certified flow: 4 ridge shears"),
        "{info}"
    );
    assert_eq!(info["certified"], true);
    let text = ok(&cdsp_learn(&["info", &f.s("ab.model.mcap")]));
    let at = |needle: &str| {
        text.find(needle)
            .unwrap_or_else(|| panic!("{needle:?} missing:\n{text}"))
    };
    assert!(
        at("recording first.bag") < at("-> demos") && at("-> demos") < at("-> model"),
        "{text}"
    );
    assert!(
        text.contains(&sha("a.mcap")) && text.contains(&sha("b.mcap")),
        "{text}"
    );
}

#[test]
fn demos_files_with_different_goals_or_frames_are_not_learned_together() {
    let f = Files::new();
    write_demos_from(&f.path("a.mcap"), &arcs(2, 120, [0.1, -0.2, 1.5]), "a");
    write_demos_from(&f.path("far.mcap"), &arcs(2, 120, [0.4, 0.1, 1.5]), "far");
    let mut other_frame = arcs(2, 120, [0.1, -0.2, 1.5]);
    other_frame
        .iter_mut()
        .for_each(|d| d.frame_id = "camera".into());
    let out = AtomicOutput::create(&f.path("frame.mcap"), &[]).unwrap();
    let mut w = Ros2McapWriter::new(out).unwrap();
    let mut r = record();
    r.frame_id = "camera".into();
    formats::write_demos(&mut w, &other_frame, &r).unwrap();
    w.finish().unwrap().commit().unwrap();

    let err = fails(&cdsp_learn(&[
        &f.s("a.mcap"),
        &f.s("far.mcap"),
        "-o",
        &f.s("m.mcap"),
    ]));
    assert!(
        err.contains("different goals") && err.contains("a.mcap") && err.contains("far.mcap"),
        "{err}"
    );
    let err = fails(&cdsp_learn(&[
        &f.s("a.mcap"),
        &f.s("frame.mcap"),
        "-o",
        &f.s("m.mcap"),
    ]));
    assert!(err.contains("frame") && err.contains("\"camera\""), "{err}");
    let err = fails(&cdsp_learn(&[
        &f.s("a.mcap"),
        &f.s("missing.mcap"),
        "-o",
        &f.s("m.mcap"),
    ]));
    assert!(err.contains("missing.mcap"), "{err}");
    assert!(!f.path("m.mcap").exists(), "no model after a refused input");
}

#[test]
fn certify_and_eval_print_json_summaries() {
    let f = Files::new();
    write_demos_file(&f.path("demos.mcap"), &arcs(3, 120, [0.1, -0.2, 1.5]));
    let mut args = vec![f.s("demos.mcap"), "-o".into(), f.s("m.mcap")];
    args.extend(FAST.iter().map(|s| s.to_string()));
    ok(&cdsp_learn(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
    ));

    let c = json_of(&cdsp_learn(&["certify", &f.s("m.mcap"), "--json"]));
    let report = Model::load(&f.path("m.mcap")).unwrap().verify().unwrap();
    assert_eq!(c["certified"], true);
    assert_eq!(c["method"], report.method.to_string());
    assert_eq!(c["margin"].as_f64().unwrap(), report.margin);
    assert!(c["vertex_margin"].as_f64().unwrap() < 0.0, "{c}");
    assert!(c["witness_margin"].as_f64().unwrap() < 0.0, "{c}");
    assert_eq!(
        c["witness_points"],
        model::certificate::witness_points(3, 500, 0).len()
    );

    // eval: the stdout object equals the file `--json FILE` writes.
    let e = json_of(&cdsp_learn(&[
        "eval",
        &f.s("m.mcap"),
        &f.s("demos.mcap"),
        "--grid",
        "3",
        "--json",
    ]));
    ok(&cdsp_learn(&[
        "eval",
        &f.s("m.mcap"),
        &f.s("demos.mcap"),
        "--grid",
        "3",
        &format!("--json={}", f.s("eval.json")),
    ]));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(f.path("eval.json")).unwrap()).unwrap();
    assert_eq!(e, file);
    assert!(
        e["vrmse"].as_f64().unwrap() > 0.0 && e["per_demo"].as_array().unwrap().len() == 3,
        "{e}"
    );

    // An unconstrained model: certify --json says so, and still exits non-zero.
    let mut args = vec![
        f.s("demos.mcap"),
        "-o".into(),
        f.s("u.mcap"),
        "--unconstrained".into(),
    ];
    args.extend(FAST.iter().map(|s| s.to_string()));
    ok(&cdsp_learn(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
    ));
    let out = cdsp_learn(&["certify", &f.s("u.mcap"), "--json"]);
    assert!(!out.status.success());
    let c: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(c["certified"], false);
    assert!(
        c["error"]
            .as_str()
            .unwrap()
            .contains("no contraction certificate"),
        "{c}"
    );
}
