//! The warped model `f(z) = Jφ(z)⁻¹ g(φ(z) − φ(0))` end to end: fitted from 2-D demonstrations that curl
//! around the goal (which no field contracting in a constant metric can follow), certified, written and
//! read back; the verifier refuses a non-invertible warp layer, a non-contracting g and bounds it cannot
//! reproduce; the sampled witness and two simulated trajectories agree with the certificate; a version 1
//! model file still loads.

use learn::fit::FitSettings;
use learn::metrics::{evaluate, EvalOptions};
use learn::pipeline::{learn_model, write_learned, Learned};
use learn::training::DataOptions;
use learn::{ContractingNet, Model};
use model::certificate::{self, CertificateError};
use model::warp::{Warp, WarpLayer};
use nalgebra::DMatrix;
use std::path::Path;

mod common;
use common::{assert_jacobian_matches_differences, demo_set, paper, GOAL};

fn warped_settings() -> FitSettings {
    FitSettings {
        warp_layers: 3,
        warp_hidden: 6,
        ..paper()
    }
}

fn fit(settings: &FitSettings) -> Learned {
    learn_model(
        &demo_set(3),
        &DataOptions::default(),
        settings,
        learn::Cancel::never(),
        &mut |_| {},
    )
    .unwrap()
}

#[test]
fn warped_fit_is_certified_deterministic_exact_at_the_goal_and_beats_the_plain_model() {
    let warped = fit(&warped_settings());
    let again = fit(&warped_settings());
    assert_eq!(warped.model, again.model, "same seed, same model");
    let model = &warped.model;
    assert!(model.warp.is_some());
    let report = model.verify().unwrap();
    let bounds = report.warp.as_ref().expect("warp bounds are reported");
    assert_eq!(bounds.layer_lipschitz.len(), 3);
    assert!(bounds
        .layer_lipschitz
        .iter()
        .all(|&l| l < model.settings.warp_lipschitz + 1e-9));
    assert!(bounds.metric_condition.is_finite() && bounds.metric_condition >= 1.0);

    // f(goal) = 0 exactly, for the training goal and for another one.
    let mut v = [1.0; 2];
    model.velocity(&GOAL, &GOAL, &mut v);
    assert_eq!(v, [0.0, 0.0]);
    model.velocity(&[-7.0, 2.5], &[-7.0, 2.5], &mut v);
    assert_eq!(v, [0.0, 0.0]);

    let plain = fit(&paper());
    assert!(plain.model.warp.is_none());
    let set = demo_set(3);
    let labels: Vec<usize> = (0..set.demos.len()).collect();
    let opts = EvalOptions::for_dim(2);
    let ew = evaluate(model, &set.demos, &labels, &opts);
    let ep = evaluate(&plain.model, &set.demos, &labels, &opts);
    eprintln!(
        "warped: vRMSE {} DTWD {} conv {}; plain: vRMSE {} DTWD {} conv {}",
        ew.vrmse, ew.dtwd, ew.convergence, ep.vrmse, ep.dtwd, ep.convergence
    );
    assert_eq!(
        ew.convergence, 1.0,
        "a certified model converges from every grid start"
    );
    assert!(ew.dtwd < 0.7 * ep.dtwd, "{} vs {}", ew.dtwd, ep.dtwd);
}

#[test]
fn the_model_file_round_trips_and_a_version_1_file_still_loads() {
    let learned = fit(&warped_settings());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.mcap");
    write_learned(&path, &learned, &demo_set(3), &[]).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back, learned.model);
    assert_eq!(back.format_version, model::file::FORMAT_VERSION);
    back.verify().unwrap();

    // Written by the version 1 code (the bundled sample's model): no warp, still certified.
    let v1 = Model::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model_v1.mcap"))
        .unwrap();
    assert_eq!(v1.format_version, 1);
    assert!(v1.warp.is_none() && v1.warp_bounds.is_none());
    assert_eq!(v1.settings.warp_layers, 0);
    let report = v1.verify().unwrap();
    assert!(report.warp.is_none() && report.margin < 0.0);
    let (x, mut v, mut f) = ([1.2, 0.1, 0.7], [0.0; 3], [0.0; 3]);
    v1.velocity(&x, v1.goal(), &mut v);
    let z: Vec<f64> = (0..3).map(|c| (x[c] - v1.goal()[c]) / v1.scale).collect();
    v1.net.eval(&z, &mut f);
    for c in 0..3 {
        assert_eq!(v[c], v1.scale * f[c]);
    }
}

fn with_warp(model: &Model, warp: Warp) -> Model {
    Model {
        warp: Some(warp),
        ..model.clone()
    }
}

#[test]
fn the_verifier_refuses_non_invertible_layers_non_contracting_networks_and_optimistic_bounds() {
    let model = fit(&warped_settings()).model;
    let warp = model.warp.clone().unwrap();

    // Scale the first layer's V so that ‖V‖₂‖A‖₂ = 1.01: no longer certified invertible.
    let n = 2;
    let mut layers: Vec<WarpLayer> = warp.layers().to_vec();
    let l = &layers[0];
    let norm = |d: &[f64]| {
        DMatrix::from_row_slice(l.hidden, n, d)
            .singular_values()
            .max()
    };
    let factor = 1.01 / (norm(&l.v) * norm(&l.a));
    layers[0].v.iter_mut().for_each(|x| *x *= factor);
    let bad = with_warp(&model, Warp::new(n, layers.clone()).unwrap());
    let err = bad.verify().unwrap_err();
    assert!(
        matches!(err, CertificateError::WarpNotInvertible { layer: 0, lipschitz } if lipschitz >= 1.0),
        "{err}"
    );
    // Exactly 1 is refused too.
    layers[0].v.iter_mut().for_each(|x| *x /= 1.01);
    let err = with_warp(&model, Warp::new(n, layers).unwrap())
        .verify()
        .unwrap_err();
    assert!(
        matches!(err, CertificateError::WarpNotInvertible { .. }),
        "{err}"
    );

    // A network that expands (K negated) with the stored certificate and the valid warp.
    let g = &model.net;
    let h = g.hidden();
    let flip = |x: &[f64]| x.iter().map(|v| -v).collect::<Vec<f64>>();
    let expanding = ContractingNet::new(
        n,
        h,
        flip(g.k()),
        (0..h).flat_map(|i| g.w_row(i).to_vec()).collect(),
        (0..h).flat_map(|i| g.u_col(i).to_vec()).collect(),
        g.bias().to_vec(),
    )
    .unwrap();
    let err = Model {
        net: expanding,
        ..model.clone()
    }
    .verify()
    .unwrap_err();
    assert!(
        matches!(err, CertificateError::NotContracting { .. }),
        "{err}"
    );

    // Stored bounds must not be better than what the parameters give, and must be there at all.
    let mut optimistic = model.clone();
    optimistic.warp_bounds.as_mut().unwrap().metric_condition *= 0.5;
    assert!(matches!(
        optimistic.verify().unwrap_err(),
        CertificateError::WarpBoundsMismatch { .. }
    ));
    let missing = Model {
        warp_bounds: None,
        ..model.clone()
    };
    assert_eq!(
        missing.verify().unwrap_err(),
        CertificateError::WarpBoundsMissing
    );
}

#[test]
fn the_sampled_witness_agrees_and_nearby_trajectories_contract_at_the_certified_rate() {
    let model = fit(&warped_settings()).model;
    let report = model.verify().unwrap();
    let warp = model.warp.as_ref().unwrap();
    let points = certificate::witness_points(2, 300, 11);
    let map = |z: &[f64], y: &mut [f64]| warp.map(z, y);
    let witness =
        certificate::sampled_witness_mapped(&model.net, map, &report.metric, report.rate, &points);
    assert!(
        witness <= report.margin + 1e-9,
        "{witness} vs {}",
        report.margin
    );

    // Two starts close together (world units), integrated with RK4; their distance in the metric
    // M_z = JφᵀMJφ along the way is the M-distance of their images in y (M constant there), which the
    // certificate bounds by e^{−λt} times its start value.
    let m = DMatrix::from_row_slice(2, 2, &report.metric);
    let image = |x: &[f64]| {
        let z = [
            (x[0] - model.goal[0]) / model.scale,
            (x[1] - model.goal[1]) / model.scale,
        ];
        let mut y = [0.0; 2];
        warp.map(&z, &mut y);
        nalgebra::Vector2::new(y[0], y[1])
    };
    let distance = |a: &[f64], b: &[f64]| {
        let d = image(a) - image(b);
        (d.transpose() * &m * d)[(0, 0)].sqrt()
    };
    let dt = 0.01;
    for (a, b) in [
        (
            [GOAL[0] + 0.6, GOAL[1] + 0.3],
            [GOAL[0] + 0.61, GOAL[1] + 0.295],
        ),
        (
            [GOAL[0] - 2.0, GOAL[1] + 1.5],
            [GOAL[0] - 2.0, GOAL[1] + 1.52],
        ),
    ] {
        let ta = learn::metrics::rollout(&model, &a, dt, 800);
        let tb = learn::metrics::rollout(&model, &b, dt, 800);
        let d0 = distance(&ta[0], &tb[0]);
        for (k, (xa, xb)) in ta.iter().zip(&tb).enumerate() {
            let bound = (-report.rate * dt * k as f64).exp() * d0;
            let d = distance(xa, xb);
            assert!(d <= bound * (1.0 + 1e-6), "step {k}: {d} > {bound}");
        }
    }
}

#[test]
fn the_jacobian_of_the_warped_field_matches_finite_differences() {
    let model = fit(&warped_settings()).model;
    for x in [[3.5, -0.6], [2.1, -1.9], [0.0, 4.0]] {
        assert_jacobian_matches_differences(&model, x, 1e-6);
    }
}
