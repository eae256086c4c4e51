//! Models in 4-D to 8-D (a 7-DoF arm's joint space, and the largest dimension), made from parameters
//! without the fitter: written to a model file and read back equal, certified from the parameters,
//! refused once a parameter or a stored bound is tampered with, and converging from starts far away.

use model::certificate::{flow_bounds, Certificate, CertificateError, CertificateMethod};
use model::field::Towards;
use model::flow::ShearFlow;
use model::integrate::{integrate, EndReason, Method, StopRule, Unguarded};
use model::spline::Knots;
use model::{ContractingNet, Model, ModelError, ModelFile};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The stored flow model's file, whose demonstrations, progress and settings the n-D models borrow.
fn stored() -> ModelFile {
    ModelFile::read(&root().join("tests/records/model.mcap")).unwrap()
}

/// A certified n-D flow model: the default directions with wavy profiles in front of `g(y) = −K y`
/// (sym K ⪰ 0.8 I), certified at rate 0.5 in M = I.
fn joint_model(n: usize, layers: usize) -> Model {
    let flow = ShearFlow::on_default_directions(n, layers, Knots::symmetric(1.3, 16), |k, j, i| {
        0.06 * ((i * 5 + k * 11 + j * 3) as f64 * 0.7).sin()
    })
    .unwrap();
    let identity: Vec<f64> = (0..n * n)
        .map(|i| if i % (n + 1) == 0 { 1.0 } else { 0.0 })
        .collect();
    let k: Vec<f64> = (0..n * n)
        .map(|i| match (i / n, i % n) {
            (r, c) if r == c => 1.0,
            (r, c) if c == r + 1 => 0.4,
            (r, c) if r == c + 1 => -0.4,
            _ => 0.0,
        })
        .collect();
    let mut model = stored().model;
    model.dim = n;
    model.goal = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
    model.scale = 0.9;
    model.net = ContractingNet::linear(n, k).unwrap();
    model.metric = identity.clone();
    model.rate = 0.5;
    model.certificate = Some(Certificate {
        metric: identity.clone(),
        rate: 0.5,
        method: CertificateMethod::Vertex,
    });
    model.flow_bounds = Some(flow_bounds(&flow, &identity).unwrap());
    model.flow = Some(flow);
    model.warp = None;
    model.warp_bounds = None;
    model
}

fn write(model: &Model, path: &Path) {
    let base = stored();
    ModelFile {
        model: model.clone(),
        demos: base.demos,
        progress: base.progress,
    }
    .write(path, &[])
    .unwrap();
}

/// `model` with one number of its JSON changed.
fn tampered(model: &Model, edit: impl Fn(&mut serde_json::Value)) -> Model {
    let mut value = serde_json::to_value(model).unwrap();
    edit(&mut value);
    serde_json::from_value(value).unwrap()
}

#[test]
fn n_dimensional_models_round_trip_and_certify() {
    let dir = tempfile::tempdir().unwrap();
    for n in 4..=8 {
        let model = joint_model(n, 12);
        let path = dir.path().join(format!("model{n}.mcap"));
        write(&model, &path);
        let back = Model::load(&path).unwrap();
        assert_eq!(back, model, "{n}-D");
        let report = back.verify().unwrap();
        assert_eq!(report.flow.as_ref(), model.flow_bounds.as_ref());
        assert!(report
            .statements()
            .iter()
            .any(|s| s.contains("12 ridge shears")));
        // The goal is an equilibrium exactly.
        let mut v = vec![1.0; n];
        back.velocity(back.goal(), back.goal(), &mut v);
        assert!(v.iter().all(|&x| x == 0.0), "{n}-D: {v:?}");
    }
}

#[test]
fn tampered_n_dimensional_model_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for n in [4, 7, 8] {
        let model = joint_model(n, 10);
        let path = dir.path().join(format!("tampered{n}.mcap"));
        // A profile made steeper than the stored bounds allow.
        let steep = tampered(&model, |v| {
            let c = &mut v["flow"]["layers"][3]["profiles"][n - 2][6];
            *c = serde_json::json!(c.as_f64().unwrap() + 2.0);
        });
        write(&steep, &path);
        assert!(matches!(
            Model::load(&path).unwrap().verify(),
            Err(CertificateError::WarpBoundsMismatch { .. })
        ));
        // A stored bound better than the parameters give.
        let better = tampered(&model, |v| {
            let b = &mut v["flow_bounds"]["jacobian_singular_values"][0];
            *b = serde_json::json!(b.as_f64().unwrap() * 1.5);
        });
        write(&better, &path);
        assert!(matches!(
            Model::load(&path).unwrap().verify(),
            Err(CertificateError::WarpBoundsMismatch { .. })
        ));
        // A shear direction turned into the ridge direction.
        let skew = tampered(&model, |v| {
            let a = v["flow"]["layers"][0]["direction"].clone();
            v["flow"]["layers"][0]["shears"][0] = a;
        });
        write(&skew, &path);
        assert!(matches!(
            Model::load(&path).unwrap().verify(),
            Err(CertificateError::FlowNotInvertible { layer: 0, .. })
        ));
        // Parts of different dimensions do not load at all.
        let mut short = model.clone();
        short.goal.pop();
        write(&short, &path);
        assert!(matches!(
            Model::load(&path).unwrap_err(),
            ModelError::Inconsistent { .. }
        ));
    }
}

#[test]
fn nine_dimensions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nine.mcap");
    let mut model = joint_model(8, 4);
    model.dim = 9;
    write(&model, &path);
    let err = Model::load(&path).unwrap_err();
    assert!(
        err.to_string().contains("dim is 9, expected 2 to 8"),
        "{err}"
    );
}

#[test]
fn far_away_starts_converge_in_7_d() {
    let model = joint_model(7, 16);
    let goal = model.goal().to_vec();
    let field = Towards::new(&model, &goal);
    let stop = StopRule {
        goal_tolerance: 1e-4,
        time_limit_s: 200.0,
    };
    let method = Method::DormandPrince {
        rtol: 1e-6,
        atol: 1e-8,
        max_step_s: 0.5,
    };
    // Starts from the data's reach (scale 0.9) to a hundred times beyond it, along seeded directions.
    for (i, radius) in [0.5, 3.0, 30.0, 90.0].into_iter().enumerate() {
        for d in 0..6 {
            let dir: Vec<f64> = (0..7)
                .map(|c| (((i * 31 + d * 17 + c * 7) % 13) as f64 - 6.0) / 6.0)
                .collect();
            let norm = dir.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-9);
            let start: Vec<f64> = (0..7).map(|c| goal[c] + radius * dir[c] / norm).collect();
            let path = integrate(&field, &Unguarded, &method, &stop, &start, &goal, &[]);
            assert_eq!(path.end, EndReason::Converged, "from {start:?}");
        }
    }
}
