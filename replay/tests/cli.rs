//! `cdsp-replay` end to end on models learned from the bundled sample (ingest -> learn -> replay):
//! default run, byte-identical reruns, new goals, tasks, obstacles, and every bad input the issue names.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

mod common;
use common::run_ok;

fn bin(name: &str) -> PathBuf {
    // Cargo builds this package's binary for its tests; the other stages' come from the tools' build.
    if name == "cdsp-replay" {
        return PathBuf::from(env!("CARGO_BIN_EXE_cdsp-replay"));
    }
    testkit::build_tools().join(name)
}

/// Certified and unconstrained models of the sample, made once per test process.
struct Models {
    _dir: tempfile::TempDir,
    certified: PathBuf,
    unconstrained: PathBuf,
    dir: PathBuf,
}

fn models() -> &'static Models {
    static M: OnceLock<Models> = OnceLock::new();
    M.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().to_path_buf();
        let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
        let demos = d.join("demos.mcap");
        run_ok(
            Command::new(bin("cdsp-ingest"))
                .arg(&bag)
                .arg("-o")
                .arg(&demos),
        );
        let certified = d.join("model.mcap");
        run_ok(
            Command::new(bin("cdsp-learn"))
                .arg(&demos)
                .arg("-o")
                .arg(&certified),
        );
        let unconstrained = d.join("unconstrained.mcap");
        run_ok(
            Command::new(bin("cdsp-learn"))
                .arg(&demos)
                .arg("-o")
                .arg(&unconstrained)
                .args(["--model", "paper", "--unconstrained"]),
        );
        Models {
            _dir: dir,
            certified,
            unconstrained,
            dir: d,
        }
    })
}

fn replay(args: &[&str]) -> Output {
    testkit::output(Command::new(bin("cdsp-replay")).args(args))
}

fn fails_with(args: &[&str], needle: &str, out_path: &Path) {
    let out = replay(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(
        err.contains(needle),
        "{args:?}: expected {needle:?} in:\n{err}"
    );
    assert!(
        !out_path.exists(),
        "{} written despite the error",
        out_path.display()
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn metadata(path: &Path) -> std::collections::BTreeMap<String, String> {
    contract::McapFile::open(path)
        .unwrap()
        .metadata("cdsp.replay", "cdsp-replay")
        .unwrap()
}

#[test]
fn default_run_converges_from_the_demo_starts_and_reruns_are_byte_identical() {
    let m = models();
    let (a, b) = (m.dir.join("a.mcap"), m.dir.join("b.mcap"));
    for out in [&a, &b] {
        run_ok(Command::new(bin("cdsp-replay")).args([
            s(&m.certified),
            "-o",
            s(out),
            "--starts",
            "random:50",
            "--seed",
            "3",
            "--perturb",
            "step=50,max=0.2",
        ]));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let meta = metadata(&a);
    let summary: serde_json::Value = serde_json::from_str(&meta["summary"]).unwrap();
    assert_eq!(summary["converged"], 50, "{summary}");
    assert_eq!(meta["certified"], "true");
    assert_eq!(
        serde_json::from_str::<String>(&meta["model_sha256"]).unwrap(),
        contract::sha256_file(&m.certified).unwrap()
    );
    let lineage: serde_json::Value = serde_json::from_str(&meta["lineage"]).unwrap();
    assert!(
        lineage["cdsp.ingest"]["sources"][0]["path"]
            .as_str()
            .unwrap()
            .ends_with("kinect_reach.bag"),
        "{lineage}"
    );
    // The demonstrations come along for comparison.
    let topics = contract::McapFile::open(&a).unwrap().topics();
    assert!(
        topics.contains_key("/cdsp/demos/0/position")
            && topics.contains_key("/cdsp/rollouts/49/position")
    );
}

#[test]
fn an_uncertified_model_is_refused_unless_allowed_and_then_marked() {
    let m = models();
    let out = m.dir.join("unc.mcap");
    fails_with(
        &[s(&m.unconstrained), "-o", s(&out)],
        "--allow-uncertified",
        &out,
    );
    run_ok(Command::new(bin("cdsp-replay")).args([
        s(&m.unconstrained),
        "-o",
        s(&out),
        "--allow-uncertified",
    ]));
    let meta = metadata(&out);
    assert_eq!(meta["certified"], "false");
    assert!(
        meta["certification"].contains("uncertified"),
        "{}",
        meta["certification"]
    );
}

#[test]
fn new_goals_tasks_and_obstacles_run_from_the_cli() {
    let m = models();
    let root = testkit::workspace_root();
    let out = m.dir.join("goal.mcap");
    run_ok(Command::new(bin("cdsp-replay")).args([
        s(&m.certified),
        "-o",
        s(&out),
        "--goal",
        "1.7,-0.1,1.0",
    ]));
    let rows: serde_json::Value = serde_json::from_str(&metadata(&out)["rollouts"]).unwrap();
    assert!(
        rows.as_array()
            .unwrap()
            .iter()
            .all(|r| r["converged"] == true && r["goal"] == serde_json::json!([1.7, -0.1, 1.0])),
        "{rows}"
    );

    let out = m.dir.join("task.mcap");
    run_ok(Command::new(bin("cdsp-replay")).args([
        s(&m.certified),
        "-o",
        s(&out),
        "--task",
        s(&root.join("sample_logs/pick_place.toml")),
    ]));
    let rows: serde_json::Value = serde_json::from_str(&metadata(&out)["rollouts"]).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 5);
    assert!(rows.iter().all(|r| r["converged"] == true), "{rows:?}");
    assert_eq!(rows[0]["arm"], "left");
    assert_eq!(rows[4]["arm"], "right");

    for scene in [
        "sample_logs/scenes/sphere_modulation.toml",
        "sample_logs/scenes/sphere_potential.toml",
    ] {
        let out = m.dir.join("obst.mcap");
        run_ok(Command::new(bin("cdsp-replay")).args([
            s(&m.certified),
            "-o",
            s(&out),
            "--obstacles",
            s(&root.join(scene)),
        ]));
        let summary: serde_json::Value = serde_json::from_str(&metadata(&out)["summary"]).unwrap();
        assert_eq!(summary["penetrating"], 0, "{scene}: {summary}");
        std::fs::remove_file(&out).unwrap();
    }
}

#[test]
fn bad_input_is_refused_with_a_clear_message_and_no_output() {
    let m = models();
    let out = m.dir.join("bad.mcap");
    let model = s(&m.certified);
    // NaN starts.
    let csv = m.dir.join("nan.csv");
    std::fs::write(&csv, "1.6,-0.2,0.9\nnan,0,0\n").unwrap();
    fails_with(
        &[model, "-o", s(&out), "--starts", s(&csv)],
        "start 1 is not finite",
        &out,
    );
    // A goal outside the workspace.
    fails_with(
        &[
            model,
            "-o",
            s(&out),
            "--goal",
            "5,5,5",
            "--workspace",
            "1,-1,0,2,1,2",
        ],
        "outside the workspace",
        &out,
    );
    // A start inside an obstacle.
    let scene = m.dir.join("inside.toml");
    std::fs::write(&scene, "method = \"modulation\"\n[[obstacle]]\nname = \"cup\"\nkind = \"sphere\"\ncenter = [1.6, -0.2, 0.9]\nradius = 2.0\n").unwrap();
    fails_with(
        &[model, "-o", s(&out), "--obstacles", s(&scene)],
        "inside obstacle cup",
        &out,
    );
    // A malformed scene: the message names the line and the field.
    std::fs::write(&scene, "method = \"modulation\"\n[[obstacle]]\nkind = \"sphere\"\ncenter = [1, 1, 1]\nradius = \"big\"\n").unwrap();
    fails_with(
        &[model, "-o", s(&out), "--obstacles", s(&scene)],
        "line 5",
        &out,
    );
    // A malformed task.
    let task = m.dir.join("task.toml");
    std::fs::write(&task, "[[segment]]\nname = \"pick\"\narm = \"left\"\ngoal = [1.6, -0.2]\nstart = [1.6, -0.2, 0.9]\n").unwrap();
    fails_with(&[model, "-o", s(&out), "--task", s(&task)], "line 1", &out);
    let err = String::from_utf8_lossy(&replay(&[model, "-o", s(&out), "--task", s(&task)]).stderr)
        .to_string();
    assert!(
        err.contains("`goal`") && err.contains("needs 3 numbers"),
        "{err}"
    );
    // Nonsense options.
    fails_with(
        &[model, "-o", s(&out), "--starts", "random:x"],
        "random:x",
        &out,
    );
    fails_with(
        &[model, "-o", s(&out), "--perturb", "step=5"],
        "max is missing",
        &out,
    );
    // Never over the input.
    fails_with(
        &[model, "-o", model],
        "same file as the input",
        &m.dir.join("nonexistent"),
    );
}

/// The lineage `cdsp-replay --json` prints and `cdsp-replay info` reads back: every link's sha256 is that of
/// the real file (recording → demos → model → rollouts).
#[test]
fn json_summary_and_info_show_the_lineage_back_to_the_recording() {
    let m = models();
    let out = m.dir.join("lineage.mcap");
    let o = run_ok(Command::new(bin("cdsp-replay")).args([
        s(&m.certified),
        "-o",
        s(&out),
        "--starts",
        "random:5",
        "--json",
    ]));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("--json prints JSON");
    let sha = |p: &Path| contract::sha256_file(p).unwrap();
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    assert_eq!(summary["outputs"]["mcap"], s(&out));
    assert_eq!(summary["outputs"]["plot"], serde_json::Value::Null);
    assert_eq!(summary["model"]["sha256"], sha(&m.certified));
    assert_eq!(summary["model"]["certified"], true);
    assert_eq!(summary["summary"]["rollouts"], 5);
    let lineage = &summary["lineage"];
    assert_eq!(lineage["recordings"][0]["sha256"], sha(&bag), "{lineage}");
    assert_eq!(lineage["recordings"][0]["path"], s(&bag));
    assert_eq!(
        lineage["demos"][0]["sha256"],
        sha(&m.dir.join("demos.mcap"))
    );
    assert_eq!(lineage["demos"][0]["path"], s(&m.dir.join("demos.mcap")));
    assert_eq!(lineage["model"]["path"], s(&m.certified));
    assert_eq!(lineage["model"]["sha256"], sha(&m.certified));
    assert_eq!(lineage["rollouts"]["sha256"], sha(&out));

    // Read back from the file alone: the same chain.
    let o = run_ok(Command::new(bin("cdsp-replay")).args(["info", s(&out), "--json"]));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(&info["lineage"], lineage);
    assert_eq!(info["summary"]["rollouts"], 5);
    assert_eq!(info["certified"], true);

    // Text: the summary line and the chain, oldest first.
    let o = run_ok(Command::new(bin("cdsp-replay")).args(["info", s(&out)]));
    let text = String::from_utf8(o.stdout).unwrap();
    let at = |needle: &str| {
        text.find(needle)
            .unwrap_or_else(|| panic!("{needle:?} missing:\n{text}"))
    };
    assert!(
        at("recording") < at("-> demos")
            && at("-> demos") < at("-> model")
            && at("-> model") < at("-> rollouts")
    );
    assert!(
        text.contains(&sha(&bag)) && text.contains("5/5 converged"),
        "{text}"
    );
    let o = run_ok(Command::new(bin("cdsp-replay")).args([
        s(&m.certified),
        "--starts",
        "random:3",
        "-o",
        s(&out),
    ]));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("3/3 converged") && text.contains("lineage:") && text.contains(&sha(&bag)),
        "{text}"
    );

    // Not a rollouts file: a clear error naming the missing record.
    let o = replay(&["info", s(&m.certified)]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("cdsp.replay"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The picture names the model by its file name: the same model in two directories (one of them deep and
/// temporary, as when the docs' images are made) gives the same PNG, byte for byte.
#[test]
fn the_plot_shows_the_models_file_name_not_its_directory() {
    let dir = tempfile::tempdir().unwrap();
    let deep = dir.path().join("a/much/longer/temporary/path");
    std::fs::create_dir_all(&deep).unwrap();
    let pngs: Vec<PathBuf> = [dir.path().to_path_buf(), deep]
        .iter()
        .map(|d| {
            let model = d.join("model.mcap");
            std::fs::copy(&models().certified, &model).unwrap();
            let png = d.join("replay.png");
            run_ok(Command::new(bin("cdsp-replay")).args([
                s(&model),
                "--starts",
                "demos",
                "--plot",
                s(&png),
            ]));
            png
        })
        .collect();
    assert_eq!(
        std::fs::read(&pngs[0]).unwrap(),
        std::fs::read(&pngs[1]).unwrap()
    );
}
