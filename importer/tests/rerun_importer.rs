//! `rerun-importer-cdsp` follows Rerun's external importer protocol: an `.rrd` stream on stdout
//! for files it handles (checked with `rerun rrd verify` and rerun-sdk's reader), exit code 66 and
//! no output for files it does not; the recording is named after the stage and the file.

use std::process::Command;

fn importer() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rerun-importer-cdsp"))
}

fn dump(rrd: &std::path::Path) -> serde_json::Value {
    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    serde_json::from_str(&testkit::run_python(&script, &[rrd.to_str().unwrap()])).unwrap()
}

#[test]
fn kinect_bag_streams_an_ingest_recording() {
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let out = testkit::output(importer().arg(&bag).args([
        "--application-id",
        "kinect_reach.bag",
        "--recording-id",
        "shared-id",
        "--entity-path-prefix",
        "x",
    ]));
    let out = testkit::succeeded(out);
    assert!(out.stdout.starts_with(b"RRF2"), "an .rrd stream on stdout");
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("bag.rrd");
    std::fs::write(&rrd, &out.stdout).unwrap();
    testkit::rerun_rrd_verify(&[&rrd]);

    let d = dump(&rrd);
    let rec = &d["recordings"][0];
    assert_eq!(rec["application_id"], "cdsp-ingest");
    assert_eq!(
        rec["recording_id"], "shared-id",
        "the viewer's recording id is used"
    );
    assert_eq!(rec["name"], "cdsp-ingest kinect_reach.bag");
    let e = rec["entities"].as_object().unwrap();
    assert!(
        e["/world/skeleton/joints"]["rows"]
            .as_array()
            .unwrap()
            .len()
            > 100
    );
    assert!(
        e.keys().any(|k| k.starts_with("/world/demos/")),
        "demonstrations were cut: {:?}",
        e.keys().collect::<Vec<_>>()
    );
    assert_eq!(d["blueprints"], serde_json::json!(["cdsp-ingest"]));
}

/// `rerun model.mcap` shows what `cdsp-learn --rrd` showed of the same fit (both draw through
/// `model_viewer::log_model`, learn from the fit in memory and the importer from the file): the same entities
/// with the same contents — training curves, demonstrations, field arrows, certificate — under the learn layout.
#[test]
fn a_model_file_streams_what_cdsp_learn_drew() {
    let tools = testkit::build_tools();
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str| dir.path().join(name);
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    testkit::succeeded(testkit::output(
        Command::new(tools.join("cdsp-ingest"))
            .arg(&bag)
            .arg("-o")
            .arg(file("demos.mcap")),
    ));
    testkit::succeeded(testkit::output(
        Command::new(tools.join("cdsp-learn"))
            .arg(file("demos.mcap"))
            .arg("-o")
            .arg(file("model.mcap"))
            .arg("--rrd")
            .arg(file("train.rrd")),
    ));
    let out = testkit::succeeded(testkit::output(importer().arg(file("model.mcap"))));
    std::fs::write(file("model.rrd"), &out.stdout).unwrap();
    testkit::rerun_rrd_verify(&[&file("model.rrd")]);

    let (fitted, imported) = (dump(&file("train.rrd")), dump(&file("model.rrd")));
    assert_eq!(imported["blueprints"], serde_json::json!(["cdsp-learn"]));
    let recording = &imported["recordings"][0];
    assert_eq!(recording["application_id"], "cdsp-learn");
    assert_eq!(recording["name"], "cdsp-learn model.mcap");
    // The recording's name is a property of its own: the two name different files.
    let drawn = |d: &serde_json::Value| {
        let mut e = d["recordings"][0]["entities"].as_object().unwrap().clone();
        e.remove("/__properties");
        e
    };
    let (fitted, imported) = (drawn(&fitted), drawn(&imported));
    for entity in [
        "/training/objective",
        "/world/field",
        "/world/goal",
        "/learn/certificate",
        "/world/demos/0/path",
    ] {
        assert!(
            imported.contains_key(entity),
            "{entity}: {:?}",
            imported.keys()
        );
    }
    assert_eq!(
        imported.keys().collect::<Vec<_>>(),
        fitted.keys().collect::<Vec<_>>()
    );
    for (entity, drawn) in &imported {
        assert!(drawn == &fitted[entity], "{entity} differs");
    }
}

#[test]
fn other_files_are_not_ours() {
    let dir = tempfile::tempdir().unwrap();
    let txt = dir.path().join("notes.txt");
    std::fs::write(&txt, "hello").unwrap();
    for file in [txt, testkit::workspace_root().join("Cargo.toml")] {
        let out = testkit::output(importer().arg(&file).args(["--recording-id", "r"]));
        assert_eq!(
            out.status.code(),
            // Rerun's external importer protocol (`rerun::EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE`).
            Some(66),
            "{}",
            file.display()
        );
        assert!(out.stdout.is_empty());
    }
}

/// Without an id from the viewer, the recording's id is made of the stage, the file's name and its
/// contents: the same for a copy of the file anywhere else, and without a directory in it.
#[test]
fn without_the_viewers_id_the_id_holds_no_path() {
    let dir = tempfile::tempdir().unwrap();
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let copy = dir.path().join("kinect_reach.bag");
    std::fs::copy(&bag, &copy).unwrap();
    let mut ids = Vec::new();
    for (k, file) in [&bag, &copy].into_iter().enumerate() {
        let out = testkit::succeeded(testkit::output(importer().arg(file)));
        let rrd = dir.path().join(format!("{k}.rrd"));
        std::fs::write(&rrd, &out.stdout).unwrap();
        let d = dump(&rrd);
        ids.push(
            d["recordings"][0]["recording_id"]
                .as_str()
                .unwrap()
                .to_string(),
        );
        assert_eq!(d["recordings"][0]["name"], "cdsp-ingest kinect_reach.bag");
    }
    assert_eq!(ids[0], ids[1]);
    assert!(
        ids[0].starts_with("cdsp-ingest:kinect_reach.bag:"),
        "{}",
        ids[0]
    );
    assert!(!ids[0].contains('/'), "{}", ids[0]);
}
