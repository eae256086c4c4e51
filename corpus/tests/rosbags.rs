//! docs/contract.md promises that every file cdsp writes is a valid rosbag2 MCAP bag. Python rosbags'
//! `AnyReader` (an independent ROS 2 bag reader) opens each kind the tools write — demos with the skeleton,
//! the model with its training progress, rollouts with obstacles, perturbations and task dwells, the Baxter
//! run — and deserialises every message the bag declares; cdsp's own messages decode to what cdsp reads back.

use contract::msgs::cdsp::ReplayEvent;
use contract::McapFile;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn run(tool: &Path, args: &[&str]) {
    testkit::succeeded(testkit::output(Command::new(tool).args(args)));
}

/// `x` or JSON null for NaN, as the reader script prints an absent number.
fn number(x: Option<f64>) -> Value {
    x.map_or(Value::Null, Value::from)
}

#[test]
fn rosbags_deserialises_every_message_of_every_file_the_tools_write() {
    let tools = testkit::build_tools();
    let root = testkit::workspace_root();
    let sample = |p: &str| root.join("sample_logs").join(p).display().to_string();
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let (ingest, learn, replay) = (
        tools.join("cdsp-ingest"),
        tools.join("cdsp-learn"),
        tools.join("cdsp-replay"),
    );
    run(
        &ingest,
        &[
            &sample("kinect_reach.bag"),
            "--skeleton",
            "-o",
            &p("demos.mcap"),
        ],
    );
    run(&learn, &[&p("demos.mcap"), "-o", &p("model.mcap")]);
    run(
        &replay,
        &[
            &p("model.mcap"),
            "--starts",
            "random:10",
            "--perturb",
            "step=20,max=0.05",
            "--obstacles",
            &sample("scenes/sphere_modulation.toml"),
            "-o",
            &p("rollouts.mcap"),
        ],
    );
    run(
        &replay,
        &[
            &p("model.mcap"),
            "--robot",
            "baxter",
            "--task",
            &sample("pick_place.toml"),
            "-o",
            &p("baxter.mcap"),
        ],
    );
    let files = ["demos.mcap", "model.mcap", "rollouts.mcap", "baxter.mcap"].map(p);
    let script = root.join("corpus/tests/py/read_with_rosbags.py");
    let args: Vec<&str> = files.iter().map(String::as_str).collect();
    let read: Value = serde_json::from_str(&testkit::run_python(&script, &args)).unwrap();

    for (file, types) in files.iter().zip([
        &[
            "geometry_msgs/msg/PointStamped",
            "geometry_msgs/msg/Vector3Stamped",
            "tf2_msgs/msg/TFMessage",
        ][..],
        &[
            "geometry_msgs/msg/PointStamped",
            "cdsp_msgs/msg/TrainingProgress",
        ],
        &[
            "geometry_msgs/msg/PointStamped",
            "visualization_msgs/msg/MarkerArray",
            "cdsp_msgs/msg/ReplayEvent",
        ],
        &[
            "sensor_msgs/msg/JointState",
            "tf2_msgs/msg/TFMessage",
            "std_msgs/msg/String",
            "cdsp_msgs/msg/ReplayEvent",
        ],
    ]) {
        let r = &read[file.as_str()];
        let declared = r["declared"].as_u64().unwrap();
        assert!(declared > 0, "{file}: {r}");
        assert_eq!(r["deserialised"].as_u64(), Some(declared), "{file}: {r}");
        for t in types {
            assert!(r["types"][t].as_u64() > Some(0), "{file} lacks {t}: {r}");
        }
    }

    // What rosbags decoded from cdsp's own definitions is what cdsp reads back.
    let model = McapFile::open(Path::new(&files[1])).unwrap();
    let progress = model::progress::read(&model).unwrap();
    let first = &progress[0];
    assert_eq!(
        read[files[1].as_str()]["first"]["cdsp_msgs/msg/TrainingProgress"],
        serde_json::json!({
            "phase": first.phase,
            "iteration": first.iteration,
            "objective": first.objective,
            "data_error": first.data_error,
            "constraint_margin": number(first.constraint_margin),
            "step_size": first.step_size,
            "trust_radius": number(first.trust_radius),
            "accepted": first.accepted,
        })
    );
    assert_eq!(
        read[files[1].as_str()]["types"]["cdsp_msgs/msg/TrainingProgress"].as_u64(),
        Some(progress.len() as u64)
    );
    let rollouts = McapFile::open(&PathBuf::from(&files[2])).unwrap();
    let mut events = Vec::new();
    rollouts
        .for_each_message(|topic, _, data| {
            if topic == contract::topics::EVENTS {
                events.push(rollouts.decode::<ReplayEvent>(topic, data)?);
            }
            Ok(())
        })
        .unwrap();
    let e = &events[0];
    assert_eq!(e.kind, ReplayEvent::PERTURBATION);
    assert_eq!(
        read[files[2].as_str()]["first"]["cdsp_msgs/msg/ReplayEvent"],
        serde_json::json!({
            "rollout": e.rollout, "label": e.label, "kind": e.kind, "sample": e.sample,
            "start_s": e.start_s, "end_s": e.end_s, "delta": e.delta,
        })
    );
}

/// The other direction: cdsp decodes what rosbags serialises from the same `.msg` definitions (the seeds
/// `fuzz/make_seeds.py` writes with rosbags, behind the fuzz target's one-byte type selector).
#[test]
fn cdsp_decodes_rosbags_serialisation_of_its_own_types() {
    use contract::msgs::cdsp::TrainingProgress;
    use contract::RosMessage;
    let seed = |name: &str| {
        let path = testkit::workspace_root()
            .join("fuzz/corpus-seeds/cdr_messages")
            .join(name);
        std::fs::read(&path).unwrap()[1..].to_vec()
    };
    // Debug text compares NaN with NaN, which `==` does not.
    assert_eq!(
        format!(
            "{:?}",
            TrainingProgress::from_cdr(&seed("extra_TrainingProgress")).unwrap()
        ),
        format!(
            "{:?}",
            TrainingProgress {
                phase: "step".into(),
                iteration: 12,
                objective: 0.25,
                data_error: 0.5,
                constraint_margin: -2e-6,
                step_size: 1e-3,
                trust_radius: f64::NAN,
                accepted: true,
            }
        )
    );
    assert_eq!(
        ReplayEvent::from_cdr(&seed("extra_ReplayEvent")).unwrap(),
        ReplayEvent {
            rollout: 3,
            label: "start 3".into(),
            kind: ReplayEvent::PERTURBATION,
            sample: 51,
            start_s: 0.5,
            end_s: 0.5,
            delta: vec![0.1, -0.2, 0.0],
        }
    );
}
