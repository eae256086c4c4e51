//! The MCAP and PNG sinks: byte-identical reruns, every record read back by Python `mcap` with
//! `mcap-ros2-support`, nothing left behind when writing fails.

mod common;
use common::*;
use replay::perturb::PerturbSpec;
use replay::starts::StartSpec;
use replay::{mcap_sink, plot, LinearField, Replay};
use serde_json::json;
use std::path::Path;

fn generate(field: &LinearField, dim: usize) -> Replay {
    let mut s = settings(StartSpec::Random { count: 12 }, None, cube(-1.0, 1.0, dim));
    s.perturbations = vec![PerturbSpec { step: 30, max: 0.3 }];
    let sc = if dim == 3 {
        "method = \"modulation\"\n[[obstacle]]\nkind = \"sphere\"\ncenter = [1.5, 0.0, 0.0]\nradius = 0.2\n[[obstacle]]\nkind = \"box\"\ncenter = [-1.5, 0.0, 0.0]\nhalf_size = [0.1, 0.2, 0.3]\nrpy = [0.1, 0.2, 0.3]\n"
    } else {
        "method = \"potential\"\n[[obstacle]]\nkind = \"point\"\ncenter = [1.5, 0.0]\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0.0, 1.5]\nradius = 0.2\n"
    };
    request(field, s, Some(scene(sc))).generate(&|| {}).unwrap()
}

fn expectation(replay: &Replay) -> serde_json::Value {
    let mut counts = serde_json::Map::new();
    let (mut firsts, mut lasts) = (serde_json::Map::new(), serde_json::Map::new());
    for (k, r) in replay.rollouts.iter().enumerate() {
        let topic = contract::topics::rollout_position(k);
        counts.insert(topic.clone(), json!(r.positions.len()));
        firsts.insert(topic.clone(), json!(r.positions[0][..3]));
        lasts.insert(topic, json!(r.positions.last().unwrap()[..3]));
    }
    let events: usize = replay.rollouts.iter().map(|r| r.events.len()).sum();
    counts.insert("/cdsp/obstacles".into(), json!(1));
    counts.insert("/cdsp/goals".into(), json!(1));
    if events > 0 {
        counts.insert("/cdsp/replay/events".into(), json!(events));
    }
    let markers: Vec<serde_json::Value> = replay
        .scene
        .as_ref()
        .unwrap()
        .obstacles
        .iter()
        .map(|o| {
            let (t, scale, position) = match &o.shape {
                replay::obstacles::Shape::Point { center } => (2, [2.0 * o.influence; 3], *center),
                replay::obstacles::Shape::Sphere { center, radius } => (2, [2.0 * radius; 3], *center),
                replay::obstacles::Shape::Box { center, half_size, .. } => (1, half_size.map(|h| 2.0 * h), *center),
            };
            json!({"type": t, "ns": "obstacles", "scale": scale, "position": position, "text": o.name})
        })
        .collect();
    let goal = replay.rollouts[0].goal;
    let tol = replay.settings.stop.goal_tolerance.max(1e-3) * 2.0;
    json!({
        "counts": counts,
        "firsts": firsts,
        "lasts": lasts,
        "markers": {"/cdsp/obstacles": markers, "/cdsp/goals": [{"type": 2, "ns": "goals", "scale": [tol, tol, tol], "position": goal[..3], "text": ""}]},
        "events": events,
        "summary": serde_json::to_value(&replay.summary).unwrap(),
        "certified": true,
        "demos": 0,
    })
}

fn check_with_python(path: &Path, replay: &Replay, dir: &Path) {
    let expected = dir.join("expected.json");
    std::fs::write(&expected, serde_json::to_vec(&expectation(replay)).unwrap()).unwrap();
    let script = testkit::workspace_root().join("replay/tests/py/check_rollouts.py");
    let out = testkit::run_python(
        &script,
        &[path.to_str().unwrap(), expected.to_str().unwrap()],
    );
    let n: usize = out.trim().strip_prefix("ok ").unwrap().parse().unwrap();
    let samples: usize = replay.rollouts.iter().map(|r| r.positions.len()).sum();
    assert!(
        n > samples,
        "python read {n} messages for {samples} samples"
    );
}

#[test]
fn mcap_output_is_deterministic_and_read_by_python_mcap() {
    let dir = tempfile::tempdir().unwrap();
    for dim in [2, 3] {
        let field = LinearField::new(
            dim,
            &if dim == 2 {
                vec![1.0, -1.0, 1.0, 1.0]
            } else {
                vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
            },
            &vec![0.0; dim],
        );
        let (a, b) = (
            dir.path().join(format!("a{dim}.mcap")),
            dir.path().join(format!("b{dim}.mcap")),
        );
        let first = generate(&field, dim);
        mcap_sink::save(&first, &a, &[]).unwrap();
        mcap_sink::save(&generate(&field, dim), &b, &[]).unwrap();
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{dim}-D reruns differ"
        );
        check_with_python(&a, &first, dir.path());
    }
}

#[test]
fn png_output_is_deterministic_and_a_real_png() {
    let dir = tempfile::tempdir().unwrap();
    for dim in [2, 3] {
        let field = LinearField::isotropic(dim, 1.0, &vec![0.0; dim]);
        let r = generate(&field, dim);
        let (a, b) = (
            dir.path().join(format!("a{dim}.png")),
            dir.path().join(format!("b{dim}.png")),
        );
        plot::save(&r, Some(&field), &a, &[]).unwrap();
        plot::save(&r, Some(&field), &b, &[]).unwrap();
        if let Some(keep) = std::env::var_os("CDSP_KEEP_PLOTS") {
            std::fs::copy(&a, Path::new(&keep).join(format!("test{dim}.png"))).unwrap();
        }
        let bytes = std::fs::read(&a).unwrap();
        assert_eq!(bytes, std::fs::read(&b).unwrap());
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let img = image::load_from_memory(&bytes).unwrap();
        let expected = if dim == 2 {
            plot::SIZE_2D
        } else {
            plot::SIZE_3D
        };
        assert_eq!((img.width(), img.height()), expected);
        // Not a blank canvas: lines, obstacles and text make many distinct colours.
        let rgb = img.to_rgb8();
        let mut colours: Vec<[u8; 3]> = rgb.pixels().map(|p| p.0).collect();
        colours.sort();
        colours.dedup();
        assert!(colours.len() > 50, "{} colours", colours.len());
    }
}

#[test]
fn an_output_that_is_an_input_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("model.mcap");
    std::fs::write(&input, b"model").unwrap();
    let field = LinearField::isotropic(2, 1.0, &[0.0, 0.0]);
    let r = generate(&field, 2);
    assert!(mcap_sink::save(&r, &input, &[&input]).is_err());
    assert_eq!(std::fs::read(&input).unwrap(), b"model");
    assert!(mcap_sink::save(&r, &dir.path().join("missing/out.mcap"), &[]).is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}
