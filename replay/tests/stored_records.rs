//! The `cdsp.replay` record of rollouts files written by an earlier build (`tests/records/`): it reads as one
//! [`ReplayRecord`], writes back exactly the JSON text the file stores, `cdsp-replay info` reads it, and the run
//! it records, generated again from nothing but the record and the model, gives the very same file.

use contract::{topics, McapFile};
use replay::generate::{FieldSource, Request};
use replay::record::{ReplayRecord, RolloutsInfo};
use std::path::{Path, PathBuf};

fn stored(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/records")
        .join(name)
}

/// Each stored rollouts file with the model it was made from and whether that model is certified.
const RUNS: [(&str, &str, bool); 3] = [
    ("rollouts.mcap", "model.mcap", true),
    ("task.mcap", "model.mcap", true),
    ("uncertified_rollouts.mcap", "unconstrained.mcap", false),
];

fn record(name: &str) -> (ReplayRecord, std::collections::BTreeMap<String, String>) {
    let map = McapFile::open(&stored(name))
        .unwrap()
        .metadata(topics::METADATA_REPLAY, "cdsp-replay")
        .unwrap();
    let record = ReplayRecord::from_map(&map).unwrap_or_else(|e| panic!("{name}: {e}"));
    (record, map)
}

#[test]
fn stored_records_read_and_write_back_the_same_text() {
    for (name, model, certified) in RUNS {
        let (record, map) = record(name);
        assert_eq!(record.to_map().unwrap(), map, "{name}");
        assert_eq!(record.certified, certified, "{name}");
        assert_eq!(record.model_path.as_deref(), Some(model));
        let lineage = record
            .lineage
            .as_ref()
            .expect("a model's run has its lineage");
        assert_eq!(lineage.learn.certified, certified);
        let info = RolloutsInfo::read(&stored(name)).unwrap();
        assert_eq!(info.summary, record.summary);
        assert_eq!(info.summary.rollouts, record.table.rollouts.len());
        assert!(info.to_string().contains(&format!(
            "{}/{} converged",
            record.summary.converged, record.summary.rollouts
        )));
    }
    let (with_obstacles, _) = record("rollouts.mcap");
    assert_eq!(with_obstacles.scene.expect("a scene").obstacles.len(), 2);
    assert_eq!(with_obstacles.settings.perturbations.len(), 1);
}

#[test]
fn a_stored_run_generated_again_from_its_record_gives_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    for (name, model, certified) in RUNS {
        let (record, _) = record(name);
        let loaded = model::load(&stored(model), !certified).unwrap();
        // The model verifies today as it did then; the record's own words for it are what the run wrote (an
        // uncertified model's reason has been reworded since: issue 22 took the tools' flags out of it).
        assert_eq!(loaded.certification.is_certified(), certified, "{name}");
        let request = Request {
            field: &loaded.model,
            demos: loaded.demos.demos.clone(),
            frame_id: record.table.frame_id.clone(),
            space: formats::StateSpace::Cartesian,
            scene: record.scene.clone(),
            settings: record.settings.clone(),
            source: FieldSource {
                model_path: record.model_path.clone(),
                model_sha256: Some(loaded.sha256.clone()),
                certification: record.certification.clone(),
                lineage: Some(loaded.lineage.clone()),
            },
        };
        let replay = request.generate(&|| ()).unwrap();
        let again = dir.path().join(name);
        replay::mcap_sink::save(&replay, &again, &[]).unwrap();
        assert!(
            std::fs::read(&again).unwrap() == std::fs::read(stored(name)).unwrap(),
            "{name} generated again differs"
        );
    }
}
