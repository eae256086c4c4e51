//! The committed `.rbl` files are what the code builds, load in Rerun 0.36.3, and are the blueprints
//! the tools embed in their recordings. Blueprints are compared by meaning (see
//! `tests/py/check_rrd_blueprint.py`): their bytes change on every write.

use serde_json::Value;
use std::path::{Path, PathBuf};
use viewer_blueprints::{write_rbl, Layout, RecordingName, Target, Viewer};

fn canonical(file: &Path, app: &str) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/check_rrd_blueprint.py");
    let out = testkit::run_python(&script, &[file.to_str().unwrap(), app]);
    serde_json::from_str(&out).expect("canonical blueprint is JSON")
}

fn committed(layout: Layout) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(layout.file_name())
}

/// The views of a canonical blueprint as (class, name, origin), sorted.
fn views(bp: &Value) -> Vec<(String, String, String)> {
    let first = |v: &Value, key: &str| {
        v.get(key)
            .and_then(|x| x[0].as_str())
            .unwrap_or("")
            .to_string()
    };
    let mut out: Vec<_> = bp["entities"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(path, c)| {
            path.starts_with("view/") && c.get("ViewBlueprint:class_identifier").is_some()
        })
        .map(|(_, c)| {
            (
                first(c, "ViewBlueprint:class_identifier"),
                first(c, "ViewBlueprint:display_name"),
                first(c, "ViewBlueprint:space_origin"),
            )
        })
        .collect();
    out.sort();
    out
}

fn owned(v: &[(&str, &str, &str)]) -> Vec<(String, String, String)> {
    let mut v: Vec<_> = v
        .iter()
        .map(|(a, b, c)| (a.to_string(), b.to_string(), c.to_string()))
        .collect();
    v.sort();
    v
}

#[test]
fn committed_blueprints_match_the_code_and_verify() {
    let dir = tempfile::tempdir().unwrap();
    for layout in Layout::ALL {
        let fresh = dir.path().join(layout.file_name());
        write_rbl(layout, &fresh).unwrap();
        let old = committed(layout);
        assert!(
            old.exists(),
            "{} is missing: run `cargo run -p cdsp-viewer-blueprints --bin write-blueprints`",
            old.display()
        );
        testkit::rerun_rrd_verify(&[&old, &fresh]);
        let (a, b) = (
            canonical(&old, layout.application_id()),
            canonical(&fresh, layout.application_id()),
        );
        assert_eq!(
            a,
            b,
            "{} is stale: run `cargo run -p cdsp-viewer-blueprints --bin write-blueprints` and commit it",
            old.display()
        );
        let timeline = &b["entities"]["time_panel"]["TimePanelBlueprint:timeline"][0];
        assert_eq!(timeline, layout.timeline(), "{layout:?} time panel");
    }
}

#[test]
fn layouts_have_the_views_the_issue_asks_for() {
    let dir = tempfile::tempdir().unwrap();
    let views_of = |layout: Layout| {
        let file = dir.path().join(layout.file_name());
        write_rbl(layout, &file).unwrap();
        views(&canonical(&file, layout.application_id()))
    };
    assert_eq!(
        views_of(Layout::Ingest),
        owned(&[
            ("3D", "Skeleton and demonstrations", "/world"),
            ("TimeSeries", "Hand speed", "/plots/speed"),
            ("TextDocument", "Ingest summary", "/ingest/summary"),
        ])
    );
    assert_eq!(
        views_of(Layout::Learn),
        owned(&[
            ("TimeSeries", "Objective", "/training/objective"),
            ("TimeSeries", "Data error", "/training/data_error"),
            ("TimeSeries", "Constraint margin", "/training/margin"),
            ("3D", "Vector field", "/world"),
            ("TextDocument", "Certificate", "/learn/certificate"),
        ])
    );
    assert_eq!(
        views_of(Layout::Replay),
        owned(&[
            ("3D", "Scene", "/world"),
            ("TextDocument", "Rollout summary", "/replay/summary"),
            ("TextLog", "Events", "/replay/events")
        ])
    );
    assert_eq!(
        views_of(Layout::Baxter),
        owned(&[
            ("3D", "Robot", "/world"),
            ("TimeSeries", "Joint angles", "/robot/joints"),
            ("TextDocument", "Robot report", "/robot/report")
        ])
    );
    assert_eq!(
        views_of(Layout::JointReplay),
        owned(&[
            ("TimeSeries", "Joint coordinates", "/plots/coordinates"),
            ("TextDocument", "Rollout summary", "/replay/summary"),
            ("TextLog", "Events", "/replay/events")
        ])
    );
}

#[test]
fn recordings_embed_the_committed_blueprint() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let viewer = Viewer::open(
        &Target::Rrd(rrd.clone()),
        Layout::Replay,
        &RecordingName::new("embed-test", "embed-test"),
        &[],
    )
    .unwrap();
    viewer
        .stream()
        .log_static(
            "world/goal",
            &re_sdk_types::archetypes::Points3D::new([[0.0f32, 0.0, 0.0]]),
        )
        .unwrap();
    viewer.finish().unwrap();
    testkit::rerun_rrd_verify(&[&rrd]);
    assert_eq!(
        canonical(&rrd, "cdsp-replay"),
        canonical(&committed(Layout::Replay), "cdsp-replay")
    );
}

/// The Baxter layout's joint plot (14 joints and 28 limit lines) hides its legend, which would cover the
/// plot; the other time series views keep theirs.
#[test]
fn only_the_joint_plots_hide_their_legends() {
    let dir = tempfile::tempdir().unwrap();
    for layout in Layout::ALL {
        let file = dir.path().join(layout.file_name());
        write_rbl(layout, &file).unwrap();
        let bp = canonical(&file, layout.application_id());
        let entities = bp["entities"].as_object().unwrap();
        for (path, components) in entities {
            if components["ViewBlueprint:class_identifier"][0] != "TimeSeries" {
                continue;
            }
            let name = components["ViewBlueprint:display_name"][0]
                .as_str()
                .unwrap();
            let legend = &entities.get(&format!("{path}/PlotLegend"));
            if name == "Joint angles" || name == "Joint coordinates" {
                let legend = legend.unwrap_or_else(|| panic!("{layout:?}: no legend setting"));
                assert_eq!(legend["PlotLegend:visible"], serde_json::json!([false]));
            } else {
                assert!(legend.is_none(), "{layout:?} {name}: {legend:?}");
            }
        }
    }
}
