//! Obstacle avoidance over many starts: modulation never lets a rollout into a sphere or box (checked
//! here with distance formulas of the test's own, not the crate's), and the potential method's
//! failures are counted, not hidden.

mod common;
use common::*;
use replay::starts::StartSpec;
use replay::LinearField;

/// A start of `StartSpec::Points`: its coordinates, zero beyond them.
fn padded(x: &[f64]) -> [f64; model::MAX_DIM] {
    let mut p = [0.0; model::MAX_DIM];
    p[..x.len()].copy_from_slice(x);
    p
}

/// Distance from `x` to a sphere's surface, written independently of `replay::obstacles::shape`.
fn sphere_gap(x: &[f64], c: [f64; 3], r: f64, dim: usize) -> f64 {
    (0..dim).map(|i| (x[i] - c[i]).powi(2)).sum::<f64>().sqrt() - r
}

/// Is `x` strictly inside a box turned by `yaw` about z (world-from-box R = Rz(yaw))?
fn inside_yawed_box(x: &[f64], c: [f64; 3], h: [f64; 3], yaw: f64) -> bool {
    let (dx, dy, dz) = (x[0] - c[0], x[1] - c[1], x[2] - c[2]);
    let (s, co) = yaw.sin_cos();
    let (lx, ly) = (co * dx + s * dy, -s * dx + co * dy);
    lx.abs() < h[0] && ly.abs() < h[1] && dz.abs() < h[2]
}

const SCENE_3D: &str = r#"
method = "modulation"
[[obstacle]]
kind = "sphere"
center = [0.5, 0.0, 0.0]
radius = 0.2
[[obstacle]]
kind = "sphere"
center = [0.0, 0.6, 0.1]
radius = 0.15
[[obstacle]]
kind = "box"
center = [-0.5, -0.3, 0.0]
half_size = [0.15, 0.25, 0.2]
rpy = [0.0, 0.0, 0.6]
"#;

#[test]
fn modulation_never_penetrates_spheres_or_boxes_in_3d() {
    let field = LinearField::new(
        3,
        &[1.0, -0.5, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 1.0],
        &[0.0, 0.0, 0.0],
    );
    // Goal at the origin; obstacles between it and many starts on a shell around them.
    let mut s = settings(StartSpec::Random { count: 3000 }, None, cube(-1.5, 1.5, 3));
    s.stop.time_limit_s = 40.0;
    let sc = scene(SCENE_3D);
    // Random starts that land inside an obstacle are an input error, so draw them first and drop those.
    let starts = replay::starts::random(&s.start_box.unwrap(), 3, 3000, 11);
    let outside: Vec<_> = starts
        .into_iter()
        .filter(|p| sc.containing(p).is_none())
        .collect();
    s.plan = replay::Plan::Starts {
        starts: StartSpec::Points { points: outside },
        goal: None,
    };
    let replay = request(&field, s, Some(sc)).generate(&|| {}).unwrap();
    let mut samples = 0usize;
    for r in &replay.rollouts {
        for x in &r.positions {
            samples += 1;
            assert!(
                sphere_gap(x, [0.5, 0.0, 0.0], 0.2, 3) > 0.0,
                "{} entered sphere 0 at {x:?}",
                r.label
            );
            assert!(
                sphere_gap(x, [0.0, 0.6, 0.1], 0.15, 3) > 0.0,
                "{} entered sphere 1 at {x:?}",
                r.label
            );
            assert!(
                !inside_yawed_box(x, [-0.5, -0.3, 0.0], [0.15, 0.25, 0.2], 0.6),
                "{} entered the box at {x:?}",
                r.label
            );
        }
        assert!(!r.report.penetrated && r.report.min_clearance.unwrap() > 0.0);
    }
    assert_eq!(replay.summary.penetrating, 0);
    println!(
        "modulation 3-D: {} over {} samples",
        replay.summary.line(),
        samples
    );
    // Modulation keeps the goal attractive: only starts exactly behind an obstacle may stall on its saddle.
    assert!(
        replay.summary.converged_share > 0.99,
        "{}",
        replay.summary.line()
    );
}

#[test]
fn modulation_never_penetrates_in_2d_and_reaches_the_goal_around_the_obstacles() {
    let field = LinearField::isotropic(2, 1.0, &[0.0, 0.0]);
    let sc = scene(
        "method = \"modulation\"\n[[obstacle]]\nkind = \"sphere\"\ncenter = [1.0, 0.05]\nradius = 0.3\n[[obstacle]]\nkind = \"box\"\ncenter = [-0.8, 0.8]\nhalf_size = [0.2, 0.1]\nrpy = [0, 0, 0.4]\n",
    );
    // A grid of starts around both obstacles (those inside them are dropped: they are an input error).
    let mut s = settings(
        StartSpec::Grid {
            counts: vec![40, 40],
        },
        None,
        cube(-2.0, 2.0, 2),
    );
    s.stop.time_limit_s = 40.0;
    let grid = replay::starts::grid(&s.start_box.unwrap(), 2, &[40, 40]).unwrap();
    let outside: Vec<_> = grid
        .into_iter()
        .filter(|p| sc.containing(&p[..2]).is_none())
        .collect();
    let n = outside.len();
    assert!(n > 1500 && n < 1600, "{n}");
    s.plan = replay::Plan::Starts {
        starts: StartSpec::Points { points: outside },
        goal: None,
    };
    let replay = request(&field, s, Some(sc)).generate(&|| {}).unwrap();
    for r in &replay.rollouts {
        for x in &r.positions {
            assert!(
                sphere_gap(x, [1.0, 0.05, 0.0], 0.3, 2) > 0.0,
                "{} entered the circle at {x:?}",
                r.label
            );
            assert!(
                !inside_yawed_box(x, [-0.8, 0.8, 0.0], [0.2, 0.1, 1.0], 0.4),
                "{} entered the box at {x:?}",
                r.label
            );
        }
    }
    assert_eq!(replay.summary.penetrating, 0);
    assert_eq!(replay.summary.converged, n, "{}", replay.summary.line());
}

#[test]
fn the_potential_method_is_counted_honestly() {
    // The paper's setting: eta = 0.01, D = 0.1, a point obstacle and a sphere right on the way to the goal.
    let field = LinearField::isotropic(2, 1.0, &[0.0, 0.0]);
    let sc = scene(
        "method = \"potential\"\neta = 0.01\ninfluence = 0.1\n[[obstacle]]\nkind = \"point\"\ncenter = [0.5, 0.0]\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0.0, 0.5]\nradius = 0.1\n",
    );
    let mut s = settings(StartSpec::Random { count: 2000 }, None, cube(-1.0, 1.0, 2));
    s.stop.time_limit_s = 30.0;
    let starts = replay::starts::random(&s.start_box.unwrap(), 2, 2000, 3);
    let outside: Vec<_> = starts
        .into_iter()
        .filter(|p| sc.containing(&p[..2]).is_none())
        .collect();
    let count = outside.len();
    s.plan = replay::Plan::Starts {
        starts: StartSpec::Points { points: outside },
        goal: None,
    };
    let replay = request(&field, s, Some(sc)).generate(&|| {}).unwrap();
    // Recount from the samples with the test's own formulas and compare with the report.
    let (mut penetrating, mut converged, mut stuck) = (0, 0, 0);
    for r in &replay.rollouts {
        let inside = r
            .positions
            .iter()
            .any(|x| sphere_gap(x, [0.0, 0.5, 0.0], 0.1, 2) < 0.0);
        penetrating += inside as usize;
        let last = r.positions.last().unwrap();
        converged += ((last[0].powi(2) + last[1].powi(2)).sqrt() <= 1e-3) as usize;
        stuck += r.report.stuck as usize;
        assert_eq!(r.report.penetrated, inside);
    }
    assert_eq!(replay.summary.penetrating, penetrating);
    assert_eq!(replay.summary.converged, converged);
    assert_eq!(replay.summary.stuck, stuck);
    assert_eq!(
        replay.summary.converged
            + replay.summary.time_limit
            + replay.summary.diverged
            + replay.summary.stuck
            - replay
                .rollouts
                .iter()
                .filter(
                    |r| r.report.stuck && r.report.end == model::integrate::EndReason::TimeLimit
                )
                .count(),
        replay.rollouts.len()
    );
    // Starts on the line behind the point obstacle meet the saddle the potential creates: they stall.
    println!(
        "potential 2-D: {} of {} starts",
        replay.summary.line(),
        count
    );
    // The step guard keeps even the singular potential out of the sphere.
    assert_eq!(penetrating, 0);
}

#[test]
fn potential_creates_a_stuck_point_on_the_line_behind_a_point_obstacle() {
    let field = LinearField::isotropic(2, 1.0, &[0.0, 0.0]);
    let sc = scene("method = \"potential\"\n[[obstacle]]\nkind = \"point\"\ncenter = [0.5, 0.0]\n");
    let points = vec![padded(&[1.0, 0.0]), padded(&[1.0, 0.2])];
    let mut s = settings(StartSpec::Points { points }, None, cube(-1.0, 1.0, 2));
    s.stop.time_limit_s = 30.0;
    let replay = request(&field, s, Some(sc)).generate(&|| {}).unwrap();
    let (behind, beside) = (&replay.rollouts[0].report, &replay.rollouts[1].report);
    assert!(!behind.converged && behind.stuck, "{behind:?}");
    assert!(beside.converged, "{beside:?}");
    // Exactly where -grad V balances f: x - 0.5 = d with 0.01 (1/d - 10) / d^2 = 0.5 + d.
    let x = replay.rollouts[0].positions.last().unwrap()[0];
    let d = x - 0.5;
    assert!(
        (0.01 * (1.0 / d - 10.0) / (d * d) - x).abs() < 1e-3,
        "stalled at {x}"
    );
}

#[test]
fn given_points_are_the_starts_and_no_points_is_an_error() {
    let field = LinearField::isotropic(2, 1.0, &[0.0, 0.0]);
    let points = vec![padded(&[0.5, 0.25]), padded(&[-0.75, 0.5])];
    let s = settings(StartSpec::Points { points }, None, cube(-1.0, 1.0, 2));
    let replay = request(&field, s, None).generate(&|| {}).unwrap();
    let firsts: Vec<_> = replay.rollouts.iter().map(|r| r.positions[0]).collect();
    assert_eq!(firsts.len(), 2);
    assert_eq!(firsts[0][..2], [0.5, 0.25]);
    assert_eq!(firsts[1][..2], [-0.75, 0.5]);
    let none = settings(
        StartSpec::Points { points: vec![] },
        None,
        cube(-1.0, 1.0, 2),
    );
    let err = request(&field, none, None).generate(&|| {}).unwrap_err();
    assert!(err.to_string().contains("no start points"), "{err}");
}
