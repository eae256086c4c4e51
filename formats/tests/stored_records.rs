//! Files written by earlier builds (`tests/records/`, model files of formats 1 and 2 in `learn/tests/data/`, the
//! fuzz seed model) read with the typed records of today, and the typed record writes back exactly the JSON text
//! each file stores: the types are the shapes the files have.

use contract::{topics, McapFile};
use formats::ingest_record::report::Segmentation;
use formats::ingest_record::settings::Smoothing;
use formats::ingest_record::Origin;
use formats::rollouts_file::{read_rollouts, Arm, EndReason};
use formats::{read_demonstrations, IngestSummary};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn stored(name: &str) -> PathBuf {
    root().join("tests/records").join(name)
}

/// Every file carrying demonstrations, with the number it carries.
fn demos_files() -> Vec<(PathBuf, usize)> {
    vec![
        (stored("demos_windows.mcap"), 2),
        (stored("demos_merged.mcap"), 10),
        (stored("model.mcap"), 4),
        (stored("unconstrained.mcap"), 2),
        (root().join("learn/tests/data/model_v1.mcap"), 5),
        (root().join("learn/tests/data/model_v2_warp.mcap"), 5),
        (root().join("fuzz/corpus-seeds/demos_mcap/model.mcap"), 1),
    ]
}

#[test]
fn every_stored_ingest_record_reads_and_writes_back_the_same_text() {
    for (path, demos) in demos_files() {
        let set = read_demonstrations(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(set.demos.len(), demos, "{}", path.display());
        let map = McapFile::open(&path)
            .unwrap()
            .metadata(topics::METADATA_INGEST, "cdsp-ingest")
            .unwrap();
        assert_eq!(
            formats::record::to_map(&set.record).unwrap(),
            map,
            "{}",
            path.display()
        );
    }
}

#[test]
fn the_settings_of_a_run_with_options_read_typed() {
    let set = read_demonstrations(&stored("demos_windows.mcap")).unwrap();
    let settings = &set.record.settings;
    assert_eq!(settings.pipeline.smoothing, Smoothing::None);
    assert_eq!(settings.pipeline.max_speed, None);
    assert!(settings.pipeline.keep_all);
    let windows: Vec<(f64, f64)> = (settings.pipeline.windows.iter())
        .map(|w| (w.start_s, w.end_s))
        .collect();
    assert_eq!(windows, [(1.5, 3.2), (5.0, 7.0)]);
    assert_eq!(
        (settings.topic.as_deref(), settings.skeleton),
        (None, false)
    );
    let IngestSummary::Recording(report) = &set.record.summary else {
        panic!("one recording: {:?}", set.record.summary);
    };
    assert_eq!(report.segmentation, Segmentation::Windows);
    assert_eq!(report.demos.len(), 2);
    assert_eq!(report.user_choice.to_string(), "the only user");
}

#[test]
fn merged_summaries_read_as_their_parts_also_nested() {
    let merged = read_demonstrations(&stored("demos_merged.mcap")).unwrap();
    let IngestSummary::Merged { merged: parts } = &merged.record.summary else {
        panic!("merged: {:?}", merged.record.summary);
    };
    let firsts: Vec<(usize, usize)> = parts.iter().map(|p| (p.first_demo, p.demos)).collect();
    assert_eq!(firsts, [(0, 5), (5, 5)]);
    assert_eq!(
        parts[1].origin,
        Origin::Recording(merged.record.sources[1].clone())
    );
    assert!(matches!(parts[0].summary, IngestSummary::Recording(_)));

    // The model was learned from demos.mcap and demos_merged.mcap: its record merges the two files, the second
    // part's own summary being the merge of two recordings.
    let model = read_demonstrations(&stored("model.mcap")).unwrap();
    let IngestSummary::Merged { merged: files } = &model.record.summary else {
        panic!("merged: {:?}", model.record.summary);
    };
    let names: Vec<&str> = files
        .iter()
        .map(|p| match &p.origin {
            Origin::DemosFile { path, .. } => path.as_str(),
            Origin::Recording(source) => panic!("a recording: {source:?}"),
        })
        .collect();
    assert_eq!(names, ["demos.mcap", "demos_merged.mcap"]);
    let IngestSummary::Merged { merged: inner } = &files[1].summary else {
        panic!("nested: {:?}", files[1].summary);
    };
    assert_eq!(inner, parts);
}

#[test]
fn stored_rollouts_read_with_their_rows() {
    let file = read_rollouts(&stored("rollouts.mcap")).unwrap();
    assert_eq!(
        (file.dim, file.frame_id.as_str()),
        (3, "openni_depth_frame")
    );
    assert_eq!(file.rollouts.len(), 3);
    for (k, r) in file.rollouts.iter().enumerate() {
        let row = r.row.as_ref().expect("every rollout has its row");
        assert_eq!((r.index, row.rollout), (k, k));
        assert_eq!(r.label, format!("start {k}"));
        assert_eq!(row.report.samples, r.positions.len());
        assert_eq!(row.report.end, EndReason::Converged);
        assert!(
            row.report.min_clearance.is_some(),
            "the scene has obstacles"
        );
        assert!(!r.events.is_empty(), "each rollout was perturbed");
    }

    let task = read_rollouts(&stored("task.mcap")).unwrap();
    let arms: Vec<Option<Arm>> = (task.rollouts.iter())
        .map(|r| r.row.as_ref().unwrap().arm)
        .collect();
    assert_eq!(
        arms,
        [
            Some(Arm::Left),
            Some(Arm::Left),
            Some(Arm::Left),
            Some(Arm::Right),
            Some(Arm::Right)
        ]
    );
    assert_eq!(task.rollouts[0].label, "left_pick");

    let uncertified = read_rollouts(&stored("uncertified_rollouts.mcap")).unwrap();
    let ends: Vec<EndReason> = (uncertified.rollouts.iter())
        .map(|r| r.row.as_ref().unwrap().report.end)
        .collect();
    assert_eq!(ends.len(), 4);
    assert!(ends.contains(&EndReason::Diverged), "{ends:?}");
}
