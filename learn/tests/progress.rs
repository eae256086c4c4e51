//! The training-progress channel: records written as `cdsp_msgs/msg/TrainingProgress` messages read back
//! equal (absent margins included), and models written while the channel held JSON still give theirs.

use contract::{topics, AtomicOutput, McapFile, Ros2McapWriter};
use learn::fit::{Phase, ProgressRecord};
use std::path::Path;

fn record(phase: Phase, iteration: usize, margin: Option<f64>) -> ProgressRecord {
    ProgressRecord {
        phase,
        iteration,
        objective: 1.0 / (iteration as f64 + 1.0),
        data_error: 0.5,
        constraint_margin: margin,
        step_size: 1e-3,
        trust_radius: margin.map(|_| 0.25),
        accepted: iteration.is_multiple_of(2),
    }
}

#[test]
fn records_round_trip_through_ros_messages() {
    let records = vec![
        record(Phase::Lm, 0, None),
        record(Phase::Feasible, 0, Some(-1e-3)),
        record(Phase::Step, 1, Some(-2e-6)),
        record(
            Phase::FlowLevel {
                segments: 16,
                start: 2,
            },
            3,
            None,
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("progress.mcap");
    let mut w = Ros2McapWriter::new(AtomicOutput::create(&path, &[]).unwrap()).unwrap();
    model::progress::write(&mut w, &records).unwrap();
    w.finish().unwrap().commit().unwrap();

    let file = McapFile::open(&path).unwrap();
    assert_eq!(
        file.topics()[topics::TRAINING_PROGRESS],
        "cdsp_msgs/msg/TrainingProgress"
    );
    assert_eq!(model::progress::read(&file).unwrap(), records);
}

#[test]
fn a_model_with_the_older_json_channel_still_gives_its_progress() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model_v1.mcap");
    let file = McapFile::open(&path).unwrap();
    assert_eq!(
        file.topics()[topics::TRAINING_PROGRESS],
        "cdsp/TrainingProgress"
    );
    let mut messages = 0;
    file.for_each_message(|topic, _, _| {
        messages += usize::from(topic == topics::TRAINING_PROGRESS);
        Ok(())
    })
    .unwrap();
    let progress = model::progress::read(&file).unwrap();
    assert!(messages > 10);
    assert_eq!(progress.len(), messages);
    assert_eq!(progress[0].phase, Phase::Lm);
    assert!(progress.iter().any(|p| p.constraint_margin.is_some()));
}
