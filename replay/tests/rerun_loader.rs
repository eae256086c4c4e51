//! `rerun-loader-cdsp` follows Rerun's external data-loader protocol: an `.rrd` stream on stdout
//! for files it handles (checked with `rerun rrd verify` and rerun-sdk's reader), exit code 66 and
//! no output for files it does not.

use std::process::Command;

fn loader() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rerun-loader-cdsp"))
}

#[test]
fn kinect_bag_streams_an_ingest_recording() {
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let out = loader()
        .arg(&bag)
        .args([
            "--application-id",
            "kinect_reach.bag",
            "--recording-id",
            "shared-id",
            "--entity-path-prefix",
            "x",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.starts_with(b"RRF2"), "an .rrd stream on stdout");
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("bag.rrd");
    std::fs::write(&rrd, &out.stdout).unwrap();
    testkit::rerun_rrd_verify(&[&rrd]);

    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    let d: serde_json::Value =
        serde_json::from_str(&testkit::run_python(&script, &[rrd.to_str().unwrap()])).unwrap();
    let rec = &d["recordings"][0];
    assert_eq!(rec["application_id"], "cdsp-ingest");
    assert_eq!(
        rec["recording_id"], "shared-id",
        "the viewer's recording id is used"
    );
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

#[test]
fn other_files_are_not_ours() {
    let dir = tempfile::tempdir().unwrap();
    let txt = dir.path().join("notes.txt");
    std::fs::write(&txt, "hello").unwrap();
    for file in [txt, testkit::workspace_root().join("Cargo.toml")] {
        let out = loader()
            .arg(&file)
            .args(["--recording-id", "r"])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(rerun::EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE),
            "{}",
            file.display()
        );
        assert!(out.stdout.is_empty());
    }
}
