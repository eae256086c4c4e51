//! The bundled sample (`sample_logs/kinect_reach.bag`, written by Python `rosbags`) through ingest's library
//! and `cdsp-learn`: the default certified flow, the paper's certified network from all demonstrations and
//! from one, and the paper's Experiment 2 — the unconstrained model fails to converge from some grid
//! starts, the certified ones from none.

use contract::{AtomicOutput, Ros2McapWriter};
use formats::{IngestRecord, SourceRef};
use std::path::Path;
use std::process::Command;

fn cdsp_learn(args: &[&str]) -> String {
    let out = testkit::output(
        Command::new(testkit::build_tools().join("cdsp-learn"))
            .args(args)
            .env("RUST_LOG", "warn"),
    );
    assert!(
        out.status.success(),
        "{args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn write_sample_demos(out: &Path) -> usize {
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let recording = ingest::sources::open(&bag, &Default::default()).expect("sample bag reads");
    let settings = ingest::Settings::defaults_for(3);
    let outcome = ingest::run_pipeline(&recording, &settings).expect("pipeline runs on the sample");
    let record = IngestRecord {
        tool_version: contract::TOOL_VERSION.into(),
        sources: vec![SourceRef {
            path: "sample_logs/kinect_reach.bag".into(),
            sha256: contract::sha256_file(&bag).unwrap(),
            format: recording.format,
        }],
        joint: "right_hand".into(),
        user: Some("1".into()),
        frame_id: "openni_depth_frame".into(),
        dim: 3,
        space: formats::StateSpace::Cartesian,
        settings: formats::IngestSettings {
            pipeline: settings,
            topic: None,
            skeleton: false,
        },
        summary: formats::IngestSummary::Recording(Box::new(outcome.report.clone())),
    };
    let file = AtomicOutput::create(out, &[]).unwrap();
    let mut w = Ros2McapWriter::new(file).unwrap();
    formats::write_demos(&mut w, &outcome.demos, &record).unwrap();
    w.finish().unwrap().commit().unwrap();
    outcome.demos.len()
}

#[test]
fn sample_reaches_certified_from_all_and_one_and_experiment_2() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let count = write_sample_demos(&dir.path().join("demos.mcap"));
    assert!(count >= 2, "the sample has several reaches");
    let fast = ["--model", "paper", "--iterations", "15", "--restarts", "2"];
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec![p("demos.mcap"), "-o".into(), p(out)];
        args.extend(fast.iter().chain(extra).map(|s| s.to_string()));
        cdsp_learn(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let default = cdsp_learn(&[&p("demos.mcap"), "-o", &p("default.mcap")]);
    assert!(
        default.contains("model: certified flow") && default.contains("chosen: "),
        "{default}"
    );
    assert!(run("all.mcap", &[]).contains("contracting: polynomial certificate verified"));
    assert!(run("single.mcap", &["--demos", "1"])
        .contains("contracting: polynomial certificate verified"));
    assert!(run("free.mcap", &["--unconstrained"]).contains("not certified"));
    let eval = |model: &str| -> serde_json::Value {
        let json = p(&format!("{model}.json"));
        cdsp_learn(&["eval", &p(model), &p("demos.mcap"), "--json", &json]);
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap()
    };
    let (all, single, free) = (eval("all.mcap"), eval("single.mcap"), eval("free.mcap"));
    let flow = eval("default.mcap");
    eprintln!(
        "convergence: flow {} all {} single {} unconstrained {}; DTWD flow {} paper {}",
        flow["convergence"],
        all["convergence"],
        single["convergence"],
        free["convergence"],
        flow["dtwd"],
        all["dtwd"]
    );
    assert_eq!(flow["convergence"], 1.0, "{flow}");
    assert!(flow["max_final_distance"].as_f64().unwrap() <= flow["tolerance"].as_f64().unwrap());
    assert!(
        flow["dtwd"].as_f64().unwrap() < all["dtwd"].as_f64().unwrap(),
        "{flow} {all}"
    );
    assert_eq!(all["convergence"], 1.0, "{all}");
    assert_eq!(single["convergence"], 1.0, "{single}");
    assert!(free["convergence"].as_f64().unwrap() < 1.0, "{free}");
    // The certified models reach the goal from every demonstration's start.
    assert!(all["max_final_distance"].as_f64().unwrap() <= all["tolerance"].as_f64().unwrap());
}
