//! Replay's Rerun logging, read back with rerun-sdk's own reader: entity paths, component types, row
//! counts, and every rollout point equal to what was generated; the last point of each rollout equals
//! the one in rollouts.mcap (read by the Python `mcap` packages).

use model::integrate::{Method, StopRule};
use replay::generate::{FieldSource, Plan, Request, Settings};
use replay::obstacles::Scene;
use replay::perturb::PerturbSpec;
use replay::starts::{Aabb, StartSpec};
use replay::viewer::{log_replay, TRAIL_STRIDE};
use replay::{Certification, LinearField, Replay};
use serde_json::{json, Value};
use viewer_blueprints::{Layout, RecordingName, Target, Viewer};

fn dump(rrd: &std::path::Path) -> Value {
    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    serde_json::from_str(&testkit::run_python(&script, &[rrd.to_str().unwrap()])).unwrap()
}

fn points(v: &Value) -> Vec<[f64; 3]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            [
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            ]
        })
        .collect()
}

/// Rerun stores f32 (the first three numbers of a replay state are its position).
fn close(a: &[f64; 3], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= 1e-6 * (1.0 + y.abs()))
}

const SCENE: &str = r#"
method = "modulation"
[[obstacle]]
name = "ball"
kind = "sphere"
center = [0.8, 0.5, 0.6]
radius = 0.1
influence = 0.1
[[obstacle]]
name = "crate"
kind = "box"
center = [-0.5, 0.5, -0.5]
half_size = [0.1, 0.2, 0.05]
rpy = [0.0, 0.0, 0.5]
influence = 0.05
"#;

fn replay() -> Replay {
    let goal = [0.5, -0.2, 0.1];
    let field = LinearField::new(3, &[1.5, 0.3, 0.0, -0.3, 1.0, 0.0, 0.0, 0.0, 2.0], &goal);
    let settings = Settings {
        plan: Plan::Starts {
            starts: StartSpec::Random { count: 5 },
            goal: None,
        },
        method: Method::Rk4 { step_s: 0.01 },
        stop: StopRule {
            goal_tolerance: 1e-3,
            time_limit_s: 4.0,
        },
        seed: 7,
        perturbations: vec![PerturbSpec { step: 50, max: 0.5 }],
        workspace: None,
        start_box: Some(Aabb {
            min: [-1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            max: [1.5, 1.5, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        }),
        start_margin: 0.0,
        speed_limits: None,
    };
    let source = FieldSource {
        model_path: None,
        model_sha256: None,
        certification: Certification::Analytic {
            description: "linear test field".into(),
        },
        lineage: None,
    };
    let scene = Scene::parse(SCENE, std::path::Path::new("scene.toml")).unwrap();
    Request {
        field: &field,
        demos: vec![],
        frame_id: "world".into(),
        space: formats::StateSpace::Cartesian,
        scene: Some(scene),
        settings,
        source,
    }
    .generate(&|| {})
    .unwrap()
}

#[test]
fn replay_recording_reads_back_and_matches_the_mcap() {
    let replay = replay();
    let paths = &replay.rollouts;
    assert_eq!(paths.len(), 5);
    assert!(
        paths.iter().any(|p| !p.events.is_empty()),
        "the perturbation happened"
    );

    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let mcap = dir.path().join("rollouts.mcap");
    replay::mcap_sink::save(&replay, &mcap, &[]).unwrap();
    let viewer = Viewer::open(
        &Target::Rrd(rrd.clone()),
        Layout::Replay,
        &RecordingName::new("replay-test", "replay-test"),
        &[],
    )
    .unwrap();
    log_replay(viewer.stream(), &replay).unwrap();
    viewer.finish().unwrap();
    testkit::rerun_rrd_verify(&[&rrd]);

    // Two independent readers agree on where every rollout ends, and so does the generator.
    let script = testkit::workspace_root().join("replay/tests/py/check_rrd_rollout_ends.py");
    let ends: Value = serde_json::from_str(&testkit::run_python(
        &script,
        &[mcap.to_str().unwrap(), rrd.to_str().unwrap()],
    ))
    .unwrap();
    let (from_mcap, trail, heads) = (
        points(&ends["mcap"]),
        points(&ends["trail"]),
        points(&ends["heads"]),
    );
    assert_eq!(
        (from_mcap.len(), trail.len(), heads.len()),
        (paths.len(), paths.len(), paths.len())
    );
    for (k, p) in paths.iter().enumerate() {
        let last = p.positions.last().unwrap();
        assert!(
            close(&from_mcap[k], last) && close(&trail[k], last) && close(&heads[k], last),
            "rollout {k}"
        );
    }

    let d = dump(&rrd);
    assert_eq!(d["blueprints"], json!(["cdsp-replay"]));
    let rec = &d["recordings"][0];
    assert_eq!(
        (rec["application_id"].as_str(), rec["recording_id"].as_str()),
        (Some("cdsp-replay"), Some("replay-test"))
    );
    let e = &rec["entities"];

    assert!(
        e["/world"]["static"]["ViewCoordinates:xyz"].is_array(),
        "{}",
        e["/world"]
    );
    assert!(close(
        &points(&e["/world/goal"]["static"]["Points3D:positions"])[0],
        &[0.5, -0.2, 0.1]
    ));

    // Obstacles: the sphere as an ellipsoid, the box as a box, both with their influence.
    let f = |x: f64| x as f32 as f64;
    assert_eq!(
        e["/world/obstacles/0"]["static"]["Ellipsoids3D:half_sizes"],
        json!([[f(0.1), f(0.1), f(0.1)]])
    );
    assert_eq!(
        e["/world/obstacles/0/influence"]["static"]["Ellipsoids3D:half_sizes"],
        json!([[f(0.2), f(0.2), f(0.2)]])
    );
    assert_eq!(
        e["/world/obstacles/1"]["static"]["Boxes3D:half_sizes"],
        json!([[f(0.1), f(0.2), f(0.05)]])
    );
    assert!(e["/world/obstacles/1"]["static"]["Boxes3D:quaternions"].is_array());
    assert_eq!(
        e["/world/obstacles/1/influence"]["static"]["Boxes3D:half_sizes"],
        json!([[f(0.15), f(0.25), f(0.1)]])
    );

    // Heads: one row per step of the longest rollout, one point per rollout; finished ones stay put.
    let longest = paths.iter().map(|p| p.positions.len()).max().unwrap();
    let rows = e["/world/rollouts/heads"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), longest);
    for (s, row) in rows.iter().enumerate() {
        assert_eq!(row["times"]["step"], s as i64);
        let pts = points(&row["components"]["Points3D:positions"]);
        for (p, got) in paths.iter().zip(&pts) {
            assert!(
                close(got, &p.positions[s.min(p.positions.len() - 1)]),
                "step {s}"
            );
        }
    }

    // Trails: strip k of every piece is rollout k; joined in order they give its whole path.
    let pieces: Vec<_> = e
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.starts_with("/world/rollouts/trail/"))
        .collect();
    assert_eq!(pieces.len(), (longest - 1).div_ceil(TRAIL_STRIDE));
    let mut trails: Vec<Vec<[f64; 3]>> = vec![Vec::new(); paths.len()];
    for (j, (_, piece)) in pieces.iter().enumerate() {
        let rows = piece["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 1, "one row per piece");
        assert_eq!(
            rows[0]["times"]["step"],
            ((j + 1) * TRAIL_STRIDE).min(longest - 1) as i64
        );
        let strips = rows[0]["components"]["LineStrips3D:strips"]
            .as_array()
            .unwrap();
        assert_eq!(strips.len(), paths.len());
        for (k, strip) in strips.iter().enumerate() {
            let pts = points(strip);
            let skip = usize::from(!trails[k].is_empty() && !pts.is_empty());
            trails[k].extend_from_slice(&pts[skip..]);
        }
    }
    for (k, p) in paths.iter().enumerate() {
        assert_eq!(trails[k].len(), p.positions.len(), "rollout {k}");
        assert!(
            trails[k].iter().zip(&p.positions).all(|(a, b)| close(a, b)),
            "rollout {k}"
        );
    }

    // Perturbations: an arrow from the state before the kick to the state after, at its sample.
    let kicks = e["/world/perturbations"]["rows"].as_array().unwrap();
    let kicked: usize = kicks
        .iter()
        .map(|r| {
            r["components"]["Arrows3D:vectors"]
                .as_array()
                .unwrap()
                .len()
        })
        .sum();
    assert_eq!(kicked, paths.iter().map(|p| p.events.len()).sum::<usize>());
    assert!(
        e["/replay/events"]["rows"][0]["components"]["TextLog:text"][0]
            .as_str()
            .unwrap()
            .contains("perturbed")
    );

    let summary = e["/replay/summary"]["static"]["TextDocument:text"][0]
        .as_str()
        .unwrap();
    assert!(summary.contains(&replay.summary.line()), "{summary}");
    assert_eq!(
        summary
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| #"))
            .count(),
        paths.len(),
        "{summary}"
    );
}
