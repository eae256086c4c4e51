//! The flow model `f(z) = Jφ(z)⁻¹(−K(φ(z) − φ(0)))`, the default family, end to end: fitted (and chosen on
//! held-out demonstrations) from 2-D demonstrations that curl around the goal, certified, written and read
//! back; the certificate is recomputed from the parameters and refuses tampered ones; f(goal) = 0 exactly;
//! the Jacobian agrees with finite differences; trajectories from a hundred times the data's radius
//! converge; the same seed gives the same bytes; model files of formats 1 and 2 still load and certify; a
//! cancelled fit stops.

use formats::DemoSet;
use learn::fit::{Family, FitError, FitSettings};
use learn::metrics::{evaluate, EvalOptions};
use learn::pipeline::{learn_model, write_learned, LearnError, Learned};
use learn::training::DataOptions;
use learn::Model;
use model::certificate::CertificateError;
use model::flow::ShearFlow;
use std::path::Path;

mod common;
use common::{assert_jacobian_matches_differences, demo_set, paper, GOAL};

fn fit(set: &DemoSet, settings: &FitSettings) -> Learned {
    learn_model(
        set,
        &DataOptions::default(),
        settings,
        learn::Cancel::never(),
        &mut |_| {},
    )
    .unwrap()
}

fn data_path() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data"))
}

#[test]
fn default_fit_is_a_certified_flow_chosen_on_held_out_demonstrations_and_beats_the_paper() {
    let set = demo_set(4);
    let learned = fit(&set, &FitSettings::default());
    let model = &learned.model;
    assert!(model.flow.is_some() && model.warp.is_none());
    assert_eq!(
        model.settings.family,
        Family::Flow,
        "auto resolves to a flow"
    );
    let selection = model
        .fit
        .selection
        .as_ref()
        .expect("auto records its choice");
    assert_eq!(
        selection.held_out,
        vec![2],
        "every third demonstration is held out"
    );
    assert_eq!(selection.candidates.len(), 2);
    assert!(selection
        .candidates
        .iter()
        .any(|c| c.name == selection.chosen && c.held_out_dtwd.is_some()));

    let report = model.verify().unwrap();
    let bounds = report.flow.as_ref().expect("flow bounds are reported");
    assert!(bounds.metric_condition.is_finite() && bounds.metric_condition >= 1.0);
    assert!(report.rate > 0.0);
    let proves = report.statements().join("\n");
    assert!(
        proves.contains("global C¹ diffeomorphism") && proves.contains("converges"),
        "{proves}"
    );

    let plain = fit(&set, &paper());
    let labels: Vec<usize> = (0..set.demos.len()).collect();
    let opts = EvalOptions::for_dim(2);
    let ef = evaluate(model, &set.demos, &labels, &opts);
    let ep = evaluate(&plain.model, &set.demos, &labels, &opts);
    eprintln!(
        "flow: DTWD {} conv {}; paper: DTWD {} conv {}",
        ef.dtwd, ef.convergence, ep.dtwd, ep.convergence
    );
    assert_eq!(
        ef.convergence, 1.0,
        "a certified model converges from every grid start"
    );
    assert!(ef.dtwd < 0.5 * ep.dtwd, "{} vs {}", ef.dtwd, ep.dtwd);
}

#[test]
fn fewer_than_three_demonstrations_get_the_smooth_flow_without_a_choice() {
    let learned = fit(&demo_set(2), &FitSettings::default());
    let selection = learned.model.fit.selection.as_ref().unwrap();
    assert!(selection.held_out.is_empty());
    assert_eq!(selection.chosen, model::settings::FlowCandidate::Smooth);
    assert!(learned.model.verify().is_ok());
}

fn small_flow() -> FitSettings {
    let mut s = FitSettings {
        family: Family::Flow,
        ..FitSettings::default()
    };
    s.flow.layers = 6;
    s.flow.segments = 8;
    s.flow.levels = 2;
    s
}

#[test]
fn goal_is_exact_jacobian_agrees_and_far_starts_converge() {
    let set = demo_set(3);
    let model = fit(&set, &small_flow()).model;
    // f(goal) = 0 exactly, for the training goal and for another one.
    let mut v = [1.0; 2];
    model.velocity(&GOAL, &GOAL, &mut v);
    assert_eq!(v, [0.0, 0.0]);
    model.velocity(&[-7.0, 2.5], &[-7.0, 2.5], &mut v);
    assert_eq!(v, [0.0, 0.0]);

    // The analytic Jacobian against central differences, on the data and far from it.
    for x in [[3.4, -0.6], [2.1, -1.9], [3.0 + 40.0, -1.0 - 25.0]] {
        assert_jacobian_matches_differences(&model, x, 1e-5);
    }

    // From a hundred times the data's radius, in eight directions: within the time the certificate
    // guarantees it (|z(t)| ≤ κ e^{−λt} |z(0)|, so t = ln(10⁴ κ)/λ reaches 1 % of the scale), every start
    // is within 1 % of the scale.
    let report = model.verify().unwrap();
    let radius = 100.0 * model.scale;
    // The model's goal: the mean end point (the spirals stop 0.02 short of GOAL).
    let goal = model.goal().to_vec();
    let time = (1e4 * report.overshoot().max(1.0)).ln() / report.rate;
    for k in 0..8 {
        let angle = k as f64 * std::f64::consts::FRAC_PI_4 + 0.1;
        let start = [
            goal[0] + radius * angle.cos(),
            goal[1] + radius * angle.sin(),
        ];
        let steps = 40_000;
        let path = learn::metrics::rollout(&model, &start, time / steps as f64, steps);
        assert_eq!(path.len(), steps + 1, "the rollout stays finite");
        let end = path.last().unwrap();
        let d = ((end[0] - goal[0]).powi(2) + (end[1] - goal[1]).powi(2)).sqrt();
        assert!(
            d < 0.01 * model.scale,
            "start {start:?} ends {d} from the goal"
        );
    }
}

#[test]
fn same_settings_same_bytes_and_the_file_round_trips() {
    let set = demo_set(3);
    let (a, b) = (fit(&set, &small_flow()), fit(&set, &small_flow()));
    assert_eq!(a.model, b.model);
    let dir = tempfile::tempdir().unwrap();
    let (pa, pb) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    write_learned(&pa, &a, &set, &[]).unwrap();
    write_learned(&pb, &b, &set, &[]).unwrap();
    assert_eq!(std::fs::read(&pa).unwrap(), std::fs::read(&pb).unwrap());
    let back = Model::load(&pa).unwrap();
    assert_eq!(back, a.model);
    assert_eq!(back.verify().unwrap(), a.model.verify().unwrap());
}

#[test]
fn the_certificate_is_recomputed_and_refuses_tampered_parameters() {
    let model = fit(&demo_set(3), &small_flow()).model;
    let report = model.verify().unwrap();

    // A latent field that is not contracting at the stored rate (K's symmetric part shrunk below it).
    let mut slow = model.clone();
    let k: Vec<f64> = slow.net.k().iter().map(|x| x * 0.5).collect();
    slow.net = learn::ContractingNet::linear(2, k).unwrap();
    assert!(matches!(
        slow.verify(),
        Err(CertificateError::NotContracting { .. })
    ));

    // Steeper splines than the stored bounds allow: the stored bounds are now optimistic.
    let mut steep = model.clone();
    let flow = steep.flow.as_ref().unwrap();
    let mut layers = flow.layers().to_vec();
    for c in layers[1].profiles[0].iter_mut() {
        *c *= 3.0;
    }
    steep.flow = Some(ShearFlow::new(2, flow.knots(), layers).unwrap());
    assert!(matches!(
        steep.verify(),
        Err(CertificateError::WarpBoundsMismatch { .. })
    ));

    // A shear direction far from orthogonal to its ridge: the layer is not certified invertible.
    let mut skew = model.clone();
    let flow = skew.flow.as_ref().unwrap();
    let mut layers = flow.layers().to_vec();
    layers[0].shears[0] = layers[0].direction.iter().map(|x| 5.0 * x).collect();
    skew.flow = Some(ShearFlow::new(2, flow.knots(), layers).unwrap());
    assert!(matches!(
        skew.verify(),
        Err(CertificateError::FlowNotInvertible { layer: 0, .. })
    ));

    // Bounds without a flow, and a flow without bounds.
    let mut orphan = model.clone();
    orphan.flow = None;
    assert_eq!(
        orphan.verify().unwrap_err(),
        CertificateError::WarpBoundsMissing
    );
    let mut bare = model.clone();
    bare.flow_bounds = None;
    assert_eq!(
        bare.verify().unwrap_err(),
        CertificateError::WarpBoundsMissing
    );

    // The untouched model's report is what the file claims.
    assert_eq!(report.flow.as_ref(), model.flow_bounds.as_ref());
}

#[test]
fn model_files_of_formats_1_and_2_still_load_and_certify() {
    let v1 = Model::load(&data_path().join("model_v1.mcap")).unwrap();
    assert_eq!(v1.format_version, 1);
    assert!(v1.flow.is_none() && v1.warp.is_none());
    assert_eq!(v1.settings.family, Family::Network);
    assert!(v1.verify().is_ok());
    let v2 = Model::load(&data_path().join("model_v2_warp.mcap")).unwrap();
    assert_eq!(v2.format_version, 2);
    assert!(v2.warp.is_some() && v2.flow.is_none());
    assert_eq!(v2.settings.family, Family::Network);
    let report = v2.verify().unwrap();
    assert!(report.warp.is_some());
    let mut v = [1.0; 3];
    v2.velocity(v2.goal(), v2.goal(), &mut v);
    assert_eq!(v, [0.0; 3]);
}

#[test]
fn a_cancelled_fit_stops_with_an_error_and_no_model() {
    let set = demo_set(3);
    let fit_with = |settings: &FitSettings, cancel: &learn::Cancel, records: &mut usize| {
        learn_model(&set, &DataOptions::default(), settings, cancel, &mut |_| {
            *records += 1
        })
    };
    // Cancelled before it starts: the held-out choice and the fit stop at once.
    let (cancel, mut records) = (learn::Cancel::new(), 0);
    cancel.cancel();
    let e = fit_with(&FitSettings::default(), &cancel, &mut records).err();
    assert!(
        matches!(e, Some(LearnError::Fit(FitError::Cancelled))),
        "{e:?}"
    );
    assert_eq!(records, 0);
    // Cancelled from another thread while it runs: it stops well before its end.
    let mut all = 0;
    fit_with(&small_flow(), learn::Cancel::never(), &mut all).unwrap();
    let cancel = learn::Cancel::new();
    let mut records = 0;
    let e = std::thread::scope(|scope| {
        let fitting = scope.spawn(|| {
            learn_model(
                &set,
                &DataOptions::default(),
                &small_flow(),
                &cancel,
                &mut |_| {
                    records += 1;
                    if records == 3 {
                        // What the Python package's Ctrl-C does from the waiting thread.
                        cancel.cancel();
                    }
                },
            )
        });
        fitting.join().expect("the fit does not panic").err()
    });
    assert!(
        matches!(e, Some(LearnError::Fit(FitError::Cancelled))),
        "{e:?}"
    );
    assert!(records < all / 2, "{records} of {all} progress records");
}
