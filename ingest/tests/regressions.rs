//! Inputs found by fuzzing and the bad-input corpus (docs/robustness.md) that once got past a reader.

use contract::{AtomicOutput, Ros2McapWriter};
use ingest::{
    read_demonstrations, write_demos, Demonstration, DemosFileError, IngestRecord, SourceRef,
};

/// A demos.mcap whose demonstration 1 has its two channels but no messages (made by rewriting a real
/// demos file without them) was read as an empty demonstration; `cdsp-learn eval` then panicked
/// indexing its first sample. It is now refused when read, naming the demonstration.
#[test]
fn a_demonstration_without_samples_is_refused() {
    let demo = |samples: u64| Demonstration {
        frame_id: "openni_depth_frame".into(),
        dim: 3,
        stamps_ns: (0..samples)
            .map(|i| 1_000_000_000 + i * 33_333_333)
            .collect(),
        positions: (0..samples)
            .map(|i| formats::point::padded(&[i as f64, 0.5, -0.25]))
            .collect(),
        velocities: (0..samples)
            .map(|_| formats::point::padded(&[30.0, 0.0, 0.0]))
            .collect(),
    };
    let record = IngestRecord {
        sources: vec![SourceRef {
            path: "kinect.bag".into(),
            sha256: "00".repeat(32),
            format: ingest::Format::Ros1Bag,
        }],
        ..testkit::placeholder_ingest_record("right_hand", "openni_depth_frame", 3)
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.mcap");
    let out = AtomicOutput::create(&path, &[]).unwrap();
    let mut w = Ros2McapWriter::new(out).unwrap();
    // write_demos declares both channels of every demonstration, so demonstration 1 exists, empty.
    write_demos(&mut w, &[demo(5), demo(0), demo(5)], &record).unwrap();
    w.finish().unwrap().commit().unwrap();
    let err = read_demonstrations(&path).unwrap_err();
    assert!(
        matches!(err, DemosFileError::EmptyDemo { k: 1, .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("demonstration 1 has no samples"),
        "{err}"
    );
}
