//! Ingest's Rerun logging, read back with rerun-sdk's own reader: the skeleton, the selected joint,
//! gaps, segment boundaries and every demonstration's samples equal what the pipeline produced.

use ingest::viewer::{log_ingest, ARROW_TIME_S};
use ingest::{run_pipeline, NaturalSegmentation, Recording, Settings, Track, TrackSample};
use nalgebra::Vector3;
use serde_json::Value;
use std::collections::BTreeMap;
use viewer_blueprints::{Layout, RecordingName, Target, Viewer};

const HZ: f64 = 30.0;
const T0_NS: u64 = 1_700_000_000_000_000_000;

/// Minimum-jerk blend from 0 to 1.
fn mj(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// A person reaching twice from A to G and back, with tracking of the hand lost for half a second
/// while resting at A.
fn recording() -> Recording {
    let a = Vector3::new(0.3, -0.2, 1.0);
    let g = Vector3::new(0.6, 0.1, 1.3);
    // (duration s, from, to)
    let phases = [
        (1.0, a, a),
        (1.2, a, g),
        (1.0, g, g),
        (1.2, g, a),
        (1.5, a, a),
        (1.2, a, g),
        (1.0, g, g),
    ];
    let mut hand = Vec::new();
    let mut t = 0.0;
    for (dur, from, to) in phases {
        let n = (dur * HZ) as usize;
        for i in 0..n {
            hand.push((
                t + i as f64 / HZ,
                from + (to - from) * mj(i as f64 / n as f64),
            ));
        }
        t += dur;
    }
    let stamp = |t: f64| T0_NS + (t * 1e9).round() as u64;
    let lost = |t: f64| (4.6..5.1).contains(&t);
    let track = |joint: &str, f: &dyn Fn(f64, Vector3<f64>) -> Option<Vector3<f64>>| Track {
        joint: joint.into(),
        user: Some("1".into()),
        frame_id: "openni_depth_frame".into(),
        episode: 0,
        samples: hand
            .iter()
            .map(|&(t, p)| TrackSample {
                stamp_ns: stamp(t),
                position: f(t, p),
            })
            .collect(),
    };
    let shoulder = Vector3::new(0.2, -0.3, 1.4);
    Recording {
        format: ingest::Format::Ros1Bag,
        dim: 3,
        tracks: vec![
            track("right_hand", &|t, p| (!lost(t)).then_some(p)),
            track("right_elbow", &|_, p| Some((p + shoulder) / 2.0)),
            track("right_shoulder", &|_, _| Some(shoulder)),
            track("head", &|_, _| Some(Vector3::new(0.2, 0.0, 1.7))),
        ],
        segmentation: NaturalSegmentation::Continuous,
        topics: BTreeMap::new(),
        bones: vec![
            ("right_shoulder".into(), "right_elbow".into()),
            ("right_elbow".into(), "right_hand".into()),
        ],
    }
}

fn dump(rrd: &std::path::Path) -> Value {
    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    serde_json::from_str(&testkit::run_python(&script, &[rrd.to_str().unwrap()])).unwrap()
}

fn pt(v: &Value) -> [f64; 3] {
    [
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    ]
}

fn close(a: [f64; 3], b: &formats::Point) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= 1e-6 * (1.0 + b[i].abs()))
}

#[test]
fn ingest_recording_reads_back() {
    let rec = recording();
    let outcome = run_pipeline(&rec, &Settings::defaults_for(3)).unwrap();
    assert!(
        !outcome.demos.is_empty(),
        "the synthetic reaches give demonstrations:\n{}",
        outcome.report
    );
    assert!(
        !outcome.report.gaps.is_empty(),
        "the tracking loss is a gap:\n{}",
        outcome.report
    );

    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("demos.rrd");
    let viewer = Viewer::open(
        &Target::Rrd(rrd.clone()),
        Layout::Ingest,
        &RecordingName::new("ingest-test", "ingest-test"),
        &[],
    )
    .unwrap();
    log_ingest(viewer.stream(), &rec, &outcome).unwrap();
    viewer.finish().unwrap();
    testkit::rerun_rrd_verify(&[&rrd]);

    let d = dump(&rrd);
    assert_eq!(d["blueprints"], serde_json::json!(["cdsp-ingest"]));
    let e = &d["recordings"][0]["entities"];
    let t0 = outcome.report.recording_start_ns;
    let secs_ns = |stamp: u64| (stamp - t0) as i64;

    // Skeleton: one row per stamp with every tracked joint; bones only where both ends are tracked.
    let joints = e["/world/skeleton/joints"]["rows"].as_array().unwrap();
    assert_eq!(joints.len(), rec.tracks[0].samples.len());
    for (i, row) in joints.iter().enumerate() {
        let tracked = rec
            .tracks
            .iter()
            .filter(|t| t.samples[i].position.is_some())
            .count();
        assert_eq!(
            row["components"]["Points3D:positions"]
                .as_array()
                .unwrap()
                .len(),
            tracked,
            "row {i}"
        );
        assert_eq!(
            row["times"]["sample_time"],
            secs_ns(rec.tracks[0].samples[i].stamp_ns)
        );
    }
    let bones = e["/world/skeleton/bones"]["rows"].as_array().unwrap();
    let hand_lost = rec.tracks[0]
        .samples
        .iter()
        .filter(|s| s.position.is_none())
        .count();
    let with_two_bones = bones
        .iter()
        .filter(|r| {
            r["components"]["LineStrips3D:strips"]
                .as_array()
                .unwrap()
                .len()
                == 2
        })
        .count();
    assert_eq!(with_two_bones, joints.len() - hand_lost);

    // The selected joint: every tracked hand sample, in order.
    let sel = e["/world/skeleton/selected"]["rows"].as_array().unwrap();
    let tracked: Vec<_> = rec.tracks[0]
        .samples
        .iter()
        .filter_map(|s| s.position.map(|p| (s.stamp_ns, p)))
        .collect();
    assert_eq!(sel.len(), tracked.len());
    for (row, (stamp, p)) in sel.iter().zip(&tracked) {
        assert_eq!(row["times"]["sample_time"], secs_ns(*stamp));
        assert!(close(
            pt(&row["components"]["Points3D:positions"][0]),
            &formats::point::from_xyz(*p)
        ));
    }

    // Gaps and segment boundaries.
    let gaps = e["/world/gaps"]["static"]["LineStrips3D:strips"]
        .as_array()
        .unwrap();
    assert_eq!(gaps.len(), outcome.report.gaps.len());
    let ends = e["/world/segments"]["static"]["Points3D:positions"]
        .as_array()
        .unwrap();
    assert_eq!(ends.len(), 2 * outcome.demos.len());
    for (k, demo) in outcome.demos.iter().enumerate() {
        assert!(close(pt(&ends[2 * k]), &demo.positions[0]));
        assert!(close(pt(&ends[2 * k + 1]), demo.positions.last().unwrap()));
    }

    // Demonstrations: path, positions, velocity arrows and speed, sample by sample.
    for (k, demo) in outcome.demos.iter().enumerate() {
        let path = &e[&format!("/world/demos/{k}/path")]["static"]["LineStrips3D:strips"][0];
        assert_eq!(path.as_array().unwrap().len(), demo.len());
        let pos = e[&format!("/world/demos/{k}/position")]["rows"]
            .as_array()
            .unwrap();
        let vel = e[&format!("/world/demos/{k}/velocity")]["rows"]
            .as_array()
            .unwrap();
        let speed = e[&format!("/plots/speed/demo_{k}")]["rows"]
            .as_array()
            .unwrap();
        assert_eq!(
            (pos.len(), vel.len(), speed.len()),
            (demo.len(), demo.len(), demo.len())
        );
        for i in 0..demo.len() {
            assert_eq!(pos[i]["times"]["sample_time"], secs_ns(demo.stamps_ns[i]));
            assert!(close(
                pt(&pos[i]["components"]["Points3D:positions"][0]),
                &demo.positions[i]
            ));
            assert!(close(
                pt(&vel[i]["components"]["Arrows3D:origins"][0]),
                &demo.positions[i]
            ));
            assert!(close(
                pt(&vel[i]["components"]["Arrows3D:vectors"][0]),
                &(demo.velocities[i] * ARROW_TIME_S)
            ));
            let s = speed[i]["components"]["Scalars:scalars"][0]
                .as_f64()
                .unwrap();
            assert!((s - demo.velocities[i].norm()).abs() < 1e-12);
        }
    }
    let summary = e["/ingest/summary"]["static"]["TextDocument:text"][0]
        .as_str()
        .unwrap();
    assert!(summary.contains(&outcome.report.to_string()));
}
