//! A contracting field converges from every one of 10 000 seeded random starts; a field that does not
//! converge is reported as such; perturbed rollouts of a contracting field still converge.

mod common;
use common::*;
use model::integrate::{EndReason, Method};
use replay::perturb::PerturbSpec;
use replay::starts::StartSpec;
use replay::LinearField;

#[test]
fn ten_thousand_random_starts_all_converge_for_a_contracting_field() {
    // sym(A) = diag(1, 0.5, 2) > 0 with a rotation in x-y: contracting in the identity metric.
    let field = LinearField::new(
        3,
        &[1.0, -4.0, 0.0, 4.0, 0.5, 0.0, 0.0, 0.0, 2.0],
        &[0.1, -0.2, 0.3],
    );
    let replay = request(
        &field,
        settings(
            StartSpec::Random { count: 10_000 },
            None,
            cube(-2.0, 2.0, 3),
        ),
        None,
    )
    .generate(&|| {})
    .unwrap();
    assert_eq!(replay.rollouts.len(), 10_000);
    let goal = [0.1, -0.2, 0.3];
    for r in &replay.rollouts {
        let last = r.positions.last().unwrap();
        let err = (0..3)
            .map(|i| (last[i] - goal[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            r.report.converged && err <= 1e-3,
            "{} ended {:?} at error {err}",
            r.label,
            r.report.end
        );
    }
    assert_eq!(replay.summary.converged, 10_000);
    assert_eq!(replay.summary.converged_share, 1.0);
    // The starts really are spread over the box.
    let spread = replay
        .rollouts
        .iter()
        .map(|r| r.start[0])
        .fold(f64::NEG_INFINITY, f64::max)
        - replay
            .rollouts
            .iter()
            .map(|r| r.start[0])
            .fold(f64::INFINITY, f64::min);
    assert!(spread > 3.9, "{spread}");
}

#[test]
fn a_field_that_does_not_converge_is_reported_honestly() {
    // A centre (pure rotation) never reaches the goal; an unstable node diverges.
    let centre = LinearField::new(2, &[0.0, -1.0, 1.0, 0.0], &[0.0, 0.0]);
    let mut s = settings(
        StartSpec::Grid { counts: vec![4, 4] },
        None,
        cube(0.5, 1.0, 2),
    );
    s.stop.time_limit_s = 5.0;
    let replay = request(&centre, s.clone(), None).generate(&|| {}).unwrap();
    assert_eq!(replay.summary.converged, 0);
    assert!(replay
        .rollouts
        .iter()
        .all(|r| r.report.end == EndReason::TimeLimit && !r.report.stuck));
    let unstable = LinearField::isotropic(2, -1.0, &[0.0, 0.0]);
    s.stop.time_limit_s = 100.0;
    let replay = request(&unstable, s, None).generate(&|| {}).unwrap();
    assert_eq!(replay.summary.diverged, 16);
    assert_eq!(replay.summary.converged, 0);
}

#[test]
fn perturbed_rollouts_of_a_contracting_field_still_converge() {
    let field = LinearField::new(2, &[1.0, -2.0, 2.0, 1.0], &[0.0, 0.0]);
    let mut s = settings(StartSpec::Random { count: 500 }, None, cube(-1.0, 1.0, 2));
    s.perturbations = vec![
        PerturbSpec { step: 50, max: 1.0 },
        PerturbSpec {
            step: 120,
            max: 0.5,
        },
    ];
    let replay = request(&field, s, None).generate(&|| {}).unwrap();
    assert_eq!(replay.summary.converged, 500);
    let mut kicked = 0;
    for r in &replay.rollouts {
        for e in &r.events {
            if let replay::Event::Perturbation { sample, delta, .. } = e {
                let jump: f64 = (0..2)
                    .map(|i| (r.positions[*sample][i] - r.positions[sample - 1][i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let len = delta.iter().map(|d| d * d).sum::<f64>().sqrt();
                assert!((jump - len).abs() < 1e-12 && len <= 1.0);
                kicked += 1;
            }
        }
    }
    // Every rollout lasts well past step 120 at this rate, so each gets both kicks.
    assert_eq!(kicked, 1000);
}

#[test]
fn dormand_prince_converges_with_fewer_samples_than_rk4() {
    let field = LinearField::new(2, &[1.0, -2.0, 2.0, 1.0], &[0.0, 0.0]);
    let mut s = settings(StartSpec::Random { count: 50 }, None, cube(-1.0, 1.0, 2));
    let rk4 = request(&field, s.clone(), None).generate(&|| {}).unwrap();
    s.method = Method::DormandPrince {
        rtol: 1e-6,
        atol: 1e-9,
        max_step_s: 0.5,
    };
    let dopri = request(&field, s, None).generate(&|| {}).unwrap();
    assert_eq!(dopri.summary.converged, 50);
    let count = |r: &replay::Replay| r.rollouts.iter().map(|x| x.positions.len()).sum::<usize>();
    assert!(
        count(&dopri) * 5 < count(&rk4),
        "{} vs {}",
        count(&dopri),
        count(&rk4)
    );
}

#[test]
fn a_new_goal_is_reached_by_the_same_field() {
    let field = LinearField::isotropic(3, 1.0, &[0.0, 0.0, 0.0]);
    let goal = vec![0.6, 0.3, 0.1];
    let replay = request(
        &field,
        settings(
            StartSpec::Random { count: 20 },
            Some(goal.clone()),
            cube(-1.0, 1.0, 3),
        ),
        None,
    )
    .generate(&|| {})
    .unwrap();
    assert_eq!(replay.summary.converged, 20);
    assert!(replay.rollouts.iter().all(|r| r.goal[..3] == goal[..]));
}
