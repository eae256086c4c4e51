//! The example pipeline (examples/pipeline/Makefile, docs/pipeline.md): run from scratch twice into two
//! directories it gives byte-identical outputs, a rerun does nothing, a changed input or flag reruns what
//! depends on it, and the final outputs' provenance leads back to the sample bag's sha256.

use contract::{topics, McapFile};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn makefile() -> PathBuf {
    testkit::workspace_root().join("examples/pipeline/Makefile")
}

fn sample_bag() -> PathBuf {
    testkit::workspace_root().join("sample_logs/kinect_reach.bag")
}

/// `make -f examples/pipeline/Makefile BIN=<test tools> OUT=<out> args...`; returns the exit code.
fn make(bin: &Path, out: &Path, args: &[&str]) -> i32 {
    // GNU make is needed for the example pipeline.
    let result = testkit::output(
        Command::new("make")
            .arg("-f")
            .arg(makefile())
            .arg(format!("BIN={}", bin.display()))
            .arg(format!("OUT={}", out.display()))
            .args(args)
            .env_remove("RUST_BACKTRACE"),
    );
    if result.status.code() != Some(0) && !args.contains(&"-q") {
        panic!(
            "make {args:?} failed ({}):\n{}\n{}",
            result.status,
            String::from_utf8_lossy(&result.stdout),
            String::from_utf8_lossy(&result.stderr)
        );
    }
    result.status.code().expect("make exits normally")
}

/// Every file of `dir` by name with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

fn metadata(path: &Path, name: &str) -> BTreeMap<String, String> {
    McapFile::open(path)
        .unwrap()
        .metadata(name, "cdsp")
        .unwrap()
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("not JSON ({e}): {s}"))
}

#[test]
fn pipeline_reruns_byte_identically_and_names_the_recording() {
    let bin = testkit::build_tools();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (a, b) = (a.path().join("build"), b.path().join("build"));
    make(&bin, &a, &[]);
    make(&bin, &b, &[]);

    let (fa, fb) = (files(&a), files(&b));
    for expected in [
        "demos.mcap",
        "model.mcap",
        "rollouts.mcap",
        "replay.png",
        "ingest.json",
        "learn.json",
        "replay.json",
        "certify.txt",
        "model-info.txt",
        "lineage.txt",
    ] {
        assert!(
            fa.contains_key(expected),
            "{expected} missing from {a:?}: {:?}",
            fa.keys()
        );
    }
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "both runs write the same files"
    );
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{name} differs between the two runs");
    }

    // The chain: rollouts.mcap names model.mcap's sha256, the model names demos.mcap's, and every stage
    // carries the ingest record naming the recording's.
    let bag_sha = contract::sha256_file(&sample_bag()).unwrap();
    let demos_sha = contract::sha256_file(&a.join("demos.mcap")).unwrap();
    let model_sha = contract::sha256_file(&a.join("model.mcap")).unwrap();
    for file in ["demos.mcap", "model.mcap"] {
        let record = formats::read_demonstrations(&a.join(file)).unwrap().record;
        let shas: Vec<&str> = record.sources.iter().map(|s| s.sha256.as_str()).collect();
        assert_eq!(shas, [bag_sha.as_str()], "{file}'s cdsp.ingest record");
        assert_eq!(record.sources[0].path, sample_bag().display().to_string());
    }
    let learn = metadata(&a.join("model.mcap"), topics::METADATA_LEARN);
    assert_eq!(
        json(&learn["demos_sha256"]),
        serde_json::json!(demos_sha),
        "cdsp.learn names demos.mcap"
    );
    for (key, value) in &learn {
        json(value);
        assert!(!key.is_empty());
    }
    let replay = metadata(&a.join("rollouts.mcap"), topics::METADATA_REPLAY);
    assert_eq!(json(&replay["model_sha256"]), serde_json::json!(model_sha));
    let lineage = json(&replay["lineage"]);
    assert_eq!(
        lineage["cdsp.ingest"]["sources"][0]["sha256"],
        serde_json::json!(bag_sha),
        "the rollouts' lineage reaches the recording: {lineage}"
    );
    assert_eq!(
        lineage["cdsp.learn"]["demos_sha256"],
        serde_json::json!(demos_sha)
    );
    let info = String::from_utf8(fa["model-info.txt"].clone()).unwrap();
    assert!(
        info.contains(&bag_sha) && info.contains(&demos_sha),
        "{info}"
    );
    // The tools' --json summaries (captured by the Makefile) carry the same chain.
    let replayed = json(std::str::from_utf8(&fa["replay.json"]).unwrap());
    assert_eq!(
        replayed["lineage"]["recordings"][0]["sha256"],
        serde_json::json!(bag_sha)
    );
    assert_eq!(
        replayed["lineage"]["model"]["sha256"],
        serde_json::json!(model_sha)
    );
    let rollouts_sha = contract::sha256_file(&a.join("rollouts.mcap")).unwrap();
    assert_eq!(
        replayed["lineage"]["rollouts"]["sha256"],
        serde_json::json!(rollouts_sha)
    );
    let learned = json(std::str::from_utf8(&fa["learn.json"]).unwrap());
    assert_eq!(learned["sha256"], serde_json::json!(model_sha));
    assert_eq!(learned["inputs"][0]["sha256"], serde_json::json!(demos_sha));
    let chain = String::from_utf8(fa["lineage.txt"].clone()).unwrap();
    for sha in [&bag_sha, &demos_sha, &model_sha, &rollouts_sha] {
        assert!(
            chain.contains(sha.as_str()),
            "lineage.txt lacks {sha}:\n{chain}"
        );
    }

    // Up to date: nothing to do. A changed recording reruns everything, changed replay flags only replay.
    assert_eq!(make(&bin, &a, &["-q"]), 0, "a second run has nothing to do");
    let bag = sample_bag();
    assert_eq!(
        make(&bin, &a, &["-q", "-W", bag.to_str().unwrap()]),
        1,
        "a newer recording makes the pipeline out of date"
    );
    let model = a.join("model.mcap");
    assert_eq!(
        make(
            &bin,
            &a,
            &["-q", model.to_str().unwrap(), "REPLAY_FLAGS=--starts demos"]
        ),
        0,
        "replay flags do not touch the model"
    );
    assert_eq!(
        make(&bin, &a, &["-q", "REPLAY_FLAGS=--starts demos"]),
        1,
        "changed replay flags rerun replay"
    );
    make(&bin, &a, &["REPLAY_FLAGS=--starts demos"]);
    let after = files(&a);
    assert_eq!(
        after["model.mcap"], fa["model.mcap"],
        "the model was not refitted"
    );
    assert_ne!(
        after["rollouts.mcap"], fa["rollouts.mcap"],
        "the rollouts were regenerated"
    );
}
