//! A model in Rerun, read back with rerun-sdk's own reader: training curves, the vector field on its grid,
//! and the certificate text agree with what was logged.

use model::certificate::{self, Certificate, CertificateMethod};
use model::settings::ProgressRecord;
use model::ContractingNet;
use model_viewer::{log_certificate, log_field, log_progress, FIELD_GRID_2D};
use serde_json::Value;
use viewer_blueprints::{Layout, RecordingName, Target, Viewer};

fn dump(rrd: &std::path::Path) -> Value {
    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    serde_json::from_str(&testkit::run_python(&script, &[rrd.to_str().unwrap()])).unwrap()
}

fn record(i: usize, margin: Option<f64>) -> ProgressRecord {
    ProgressRecord {
        phase: if margin.is_some() {
            model::Phase::Step
        } else {
            model::Phase::Lm
        },
        iteration: i,
        objective: 10.0 / (1.0 + i as f64),
        data_error: 1.0 / (1.0 + i as f64),
        constraint_margin: margin,
        step_size: 0.1,
        trust_radius: None,
        accepted: true,
    }
}

#[test]
fn learn_recording_reads_back() {
    // f(z) = -2 z: contracting at rate 1 in the identity metric, so x_dot = -2 (x - goal).
    let net = ContractingNet::linear(2, vec![2.0, 0.0, 0.0, 2.0]).unwrap();
    let cert = Certificate {
        metric: vec![1.0, 0.0, 0.0, 1.0],
        rate: 1.0,
        method: CertificateMethod::Vertex,
    };
    let goal = [0.0, 0.0];
    let demo = formats::Demonstration {
        frame_id: "lasa".into(),
        dim: 2,
        stamps_ns: (0..50).map(|i| i * 10_000_000).collect(),
        positions: (0..50)
            .map(|i| formats::point::padded(&[-30.0 + 0.6 * i as f64, 10.0 - 0.2 * i as f64]))
            .collect(),
        velocities: vec![formats::point::padded(&[60.0, -20.0]); 50],
    };
    let progress: Vec<_> = (0..6)
        .map(|i| record(i, (i >= 3).then_some(-0.5 - i as f64)))
        .collect();

    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("train.rrd");
    let viewer = Viewer::open(
        &Target::Rrd(rrd.clone()),
        Layout::Learn,
        &RecordingName::new("learn-test", "learn-test"),
        &[],
    )
    .unwrap();
    let rec = viewer.stream();
    let scale = 20.0;
    let velocity = |x: &[f64], out: &mut [f64]| {
        let z: Vec<f64> = x.iter().zip(&goal).map(|(x, g)| (x - g) / scale).collect();
        net.eval(&z, out);
        out.iter_mut().for_each(|v| *v *= scale);
    };
    log_progress(rec, &progress).unwrap();
    viewer_blueprints::logging::log_demonstrations(rec, std::slice::from_ref(&demo), 0).unwrap();
    log_field(rec, 2, &goal, &velocity, std::slice::from_ref(&demo)).unwrap();
    log_certificate(rec, &net, Some(certificate::verify(&net, &cert))).unwrap();
    viewer.finish().unwrap();
    testkit::rerun_rrd_verify(&[&rrd]);

    let d = dump(&rrd);
    assert_eq!(d["blueprints"], serde_json::json!(["cdsp-learn"]));
    let e = &d["recordings"][0]["entities"];
    let series = |path: &str| -> Vec<(i64, f64)> {
        e[path]["rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    r["times"]["iteration"].as_i64().unwrap(),
                    r["components"]["Scalars:scalars"][0].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let objective = series("/training/objective");
    assert_eq!(objective.len(), progress.len());
    assert!(objective
        .iter()
        .zip(&progress)
        .enumerate()
        .all(|(i, (o, p))| o.0 == i as i64 && o.1 == p.objective));
    assert_eq!(
        series("/training/data_error")
            .iter()
            .map(|x| x.1)
            .collect::<Vec<_>>(),
        progress.iter().map(|p| p.data_error).collect::<Vec<_>>()
    );
    assert_eq!(
        series("/training/margin"),
        vec![(3, -3.5), (4, -4.5), (5, -5.5)]
    );

    // The field: a 25 x 25 grid in the plane; each arrow points along -(x - goal) and the longest
    // spans 0.9 grid cells.
    let arrows = &e["/world/field"]["static"];
    let origins = arrows["Arrows3D:origins"].as_array().unwrap();
    let vectors = arrows["Arrows3D:vectors"].as_array().unwrap();
    assert_eq!(
        (origins.len(), vectors.len()),
        (FIELD_GRID_2D * FIELD_GRID_2D, FIELD_GRID_2D * FIELD_GRID_2D)
    );
    let xy = |v: &Value| {
        (
            v[0].as_f64().unwrap(),
            v[1].as_f64().unwrap(),
            v[2].as_f64().unwrap(),
        )
    };
    let mut longest: f64 = 0.0;
    for (o, v) in origins.iter().zip(vectors) {
        let ((ox, oy, oz), (vx, vy, vz)) = (xy(o), xy(v));
        assert_eq!((oz, vz), (0.0, 0.0));
        // Parallel and opposite to the offset from the goal.
        assert!(
            (ox * vy - oy * vx).abs() <= 1e-4 * (1.0 + ox.hypot(oy) * vx.hypot(vy)),
            "({ox},{oy}) -> ({vx},{vy})"
        );
        assert!(ox * vx + oy * vy <= 1e-6);
        longest = longest.max(vx.hypot(vy));
    }
    // Box: x in [-30, 0] grown by 20 % of its 30 width, y in [0.2, 10] (with the goal: [0, 10]) grown by 2.
    let cell =
        ((10.0 + 4.0) / (FIELD_GRID_2D - 1) as f64).min((30.0 + 12.0) / (FIELD_GRID_2D - 1) as f64);
    assert!(
        (longest - 0.9 * cell).abs() < 1e-4 * cell,
        "{longest} vs {}",
        0.9 * cell
    );

    let text = e["/learn/certificate"]["static"]["TextDocument:text"][0]
        .as_str()
        .unwrap();
    assert!(
        text.contains("**Verified**") && text.contains("rate λ = 1.0000"),
        "{text}"
    );
    assert_eq!(
        e["/world/demos/0/path"]["static"]["LineStrips3D:strips"][0]
            .as_array()
            .unwrap()
            .len(),
        50
    );
}
