//! The `cdsp.learn` record of stored model files (`tests/records/`, and models of formats 1 and 2, which wrote
//! `tool_version` and `demos_sha256` as raw text) read with today's [`LearnRecord`], and a record written now
//! reads back equal.

use contract::{topics, AtomicOutput, McapFile, Ros2McapWriter};
use model::{LearnRecord, ModelError, ModelFile};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn learn_record(path: &Path) -> (LearnRecord, BTreeMap<String, String>) {
    let file = McapFile::open(path).unwrap();
    let map = file.metadata(topics::METADATA_LEARN, "cdsp-learn").unwrap();
    let record = LearnRecord::read(&file).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (record, map)
}

#[test]
fn stored_records_read_and_are_what_the_model_says() {
    for name in ["model.mcap", "unconstrained.mcap"] {
        let path = root().join("tests/records").join(name);
        let (record, map) = learn_record(&path);
        assert_eq!(formats::record::to_map(&record).unwrap(), map, "{name}");
        let model = ModelFile::read(&path).unwrap().model;
        assert_eq!(
            record,
            LearnRecord::of(&model, model.verify().is_ok()),
            "{name}"
        );
    }
    let (flow, _) = learn_record(&root().join("tests/records/model.mcap"));
    assert_eq!((flow.demos_sha256, flow.inputs.len()), (None, 2));
    assert!(flow.certified);
    let (paper, _) = learn_record(&root().join("tests/records/unconstrained.mcap"));
    assert_eq!(paper.stop, model::settings::StopReason::Unconstrained);
    assert_eq!(paper.inputs[0].sha256, paper.demos_sha256.unwrap());
}

#[test]
fn models_before_format_3_read_with_their_raw_text() {
    for (path, format) in [
        (root().join("learn/tests/data/model_v1.mcap"), 1),
        (root().join("learn/tests/data/model_v2_warp.mcap"), 2),
        (root().join("fuzz/corpus-seeds/demos_mcap/model.mcap"), 1),
    ] {
        let (record, map) = learn_record(&path);
        // Raw text, not JSON: what these files hold.
        assert!(serde_json::from_str::<serde_json::Value>(&map["tool_version"]).is_err());
        assert_eq!(record.tool_version, map["tool_version"]);
        assert_eq!(
            record.demos_sha256.as_deref(),
            Some(map["demos_sha256"].as_str())
        );
        assert_eq!(record.format_version, format);
    }
}

/// A copy of `from`'s model file whose `cdsp.learn` record is `change`d.
fn with_learn_record(from: &Path, to: &Path, change: impl FnOnce(&mut BTreeMap<String, String>)) {
    let file = McapFile::open(from).unwrap();
    let mut map = file.metadata(topics::METADATA_LEARN, "cdsp-learn").unwrap();
    change(&mut map);
    let mut w = Ros2McapWriter::new(AtomicOutput::create(to, &[]).unwrap()).unwrap();
    w.metadata(topics::METADATA_LEARN, map).unwrap();
    w.finish().unwrap().commit().unwrap();
}

#[test]
fn raw_text_is_refused_from_format_3_on_and_under_other_keys() {
    let dir = tempfile::tempdir().unwrap();
    let recent = root().join("tests/records/model.mcap");
    let raw_version = dir.path().join("raw_version.mcap");
    with_learn_record(&recent, &raw_version, |m| {
        m.insert("tool_version".into(), "0.1.0".into());
    });
    let err = LearnRecord::read(&McapFile::open(&raw_version).unwrap()).unwrap_err();
    assert!(matches!(err, ModelError::BadRecord { .. }), "{err}");
    assert!(
        err.to_string().contains("tool_version is not JSON text"),
        "{err}"
    );

    let old = root().join("learn/tests/data/model_v1.mcap");
    let raw_stop = dir.path().join("raw_stop.mcap");
    with_learn_record(&old, &raw_stop, |m| {
        m.insert("stop".into(), "converged".into());
    });
    let err = LearnRecord::read(&McapFile::open(&raw_stop).unwrap()).unwrap_err();
    assert!(err.to_string().contains("stop is not JSON text"), "{err}");

    // Models before format 3 wrote `""` for no demos file hash.
    let empty = dir.path().join("empty_sha.mcap");
    with_learn_record(&old, &empty, |m| {
        m.insert("demos_sha256".into(), String::new());
    });
    let record = LearnRecord::read(&McapFile::open(&empty).unwrap()).unwrap();
    assert_eq!(record.demos_sha256, None);
}

#[test]
fn a_record_written_now_reads_back_equal() {
    let dir = tempfile::tempdir().unwrap();
    let stored = ModelFile::read(&root().join("tests/records/model.mcap")).unwrap();
    let path = dir.path().join("again.mcap");
    stored.write(&path, &[]).unwrap();
    let file = McapFile::open(&path).unwrap();
    let record = LearnRecord::read(&file).unwrap();
    assert_eq!(record, LearnRecord::of(&stored.model, true));
    // And the whole file is the same bytes as the stored one: nothing of the model file changed.
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(root().join("tests/records/model.mcap")).unwrap()
    );
}
