//! The demonstration pipeline on synthetic recordings whose truth is known: reaches with return strokes,
//! jittered stamps, a dropout, a spike; explicit windows; one-per-episode 2-D data; selection errors.
//! Smoothing is also compared with scipy's Savitzky–Golay filter (an independent implementation).

use formats::point::xyz;
use ingest::pipeline::{
    self, DropReason, PipelineError, Segmentation, Settings, Smoothing, UserChoice, Window,
};
use ingest::{NaturalSegmentation, Recording, Track, TrackSample};
use nalgebra::Vector3;
use std::collections::BTreeMap;

const T0: u64 = 1_448_928_000_000_000_000;

/// Deterministic pseudo-random numbers in [-1, 1) (an LCG; the tests need no statistical quality).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// One stroke of a minimum-jerk motion from `a` to `b` over `[t0, t0 + d]`; rests are strokes with a == b.
#[derive(Clone, Copy)]
struct Stroke {
    t0: f64,
    d: f64,
    a: Vector3<f64>,
    b: Vector3<f64>,
}

impl Stroke {
    fn s(&self, t: f64) -> f64 {
        ((t - self.t0) / self.d).clamp(0.0, 1.0)
    }
    fn position(&self, t: f64) -> Vector3<f64> {
        let s = self.s(t);
        self.a + (self.b - self.a) * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5))
    }
    fn velocity(&self, t: f64) -> Vector3<f64> {
        let s = self.s(t);
        if s <= 0.0 || s >= 1.0 {
            return Vector3::zeros();
        }
        (self.b - self.a) * ((30.0 * s * s - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / self.d)
    }
}

/// A session: rest, reach to the goal, rest, return to the next start, ... ending with a reach and a rest.
struct Session {
    strokes: Vec<Stroke>,
    reaches: Vec<usize>,
    returns: Vec<usize>,
    goal: Vector3<f64>,
    end_s: f64,
}

fn session() -> Session {
    let goal = Vector3::new(1.6, -0.2, 0.9);
    let starts = [
        Vector3::new(1.95, -0.3, 0.6),
        Vector3::new(1.9, -0.55, 0.95),
        Vector3::new(1.95, -0.05, 1.15),
    ];
    let (mut strokes, mut reaches, mut returns) = (Vec::new(), Vec::new(), Vec::new());
    let mut t = 0.8;
    for (k, s) in starts.iter().enumerate() {
        reaches.push(strokes.len());
        strokes.push(Stroke {
            t0: t,
            d: 1.2,
            a: *s,
            b: goal,
        });
        t += 1.2 + 0.8;
        if let Some(next) = starts.get(k + 1) {
            returns.push(strokes.len());
            strokes.push(Stroke {
                t0: t,
                d: 1.0,
                a: goal,
                b: *next,
            });
            t += 1.0 + 0.8;
        }
    }
    Session {
        strokes,
        reaches,
        returns,
        goal,
        end_s: t,
    }
}

impl Session {
    fn stroke_at(&self, t: f64) -> &Stroke {
        self.strokes
            .iter()
            .rev()
            .find(|s| s.t0 <= t)
            .unwrap_or(&self.strokes[0])
    }
    fn position(&self, t: f64) -> Vector3<f64> {
        self.stroke_at(t).position(t)
    }
    fn velocity(&self, t: f64) -> Vector3<f64> {
        self.stroke_at(t).velocity(t)
    }

    /// 30 Hz with jitter (up to ±4 ms), optional noise (uniform, amplitude in metres).
    fn samples(&self, noise: f64, seed: u64) -> Vec<TrackSample> {
        let mut rng = Lcg(seed);
        let mut out = Vec::new();
        let mut i = 0u64;
        loop {
            let t = i as f64 / 30.0 + 0.004 * rng.next();
            if t > self.end_s {
                break;
            }
            let p = self.position(t) + Vector3::new(rng.next(), rng.next(), rng.next()) * noise;
            out.push(TrackSample {
                stamp_ns: T0 + (t.max(0.0) * 1e9).round() as u64,
                position: Some(p),
            });
            i += 1;
        }
        out
    }
}

fn recording(tracks: Vec<Track>, dim: usize, segmentation: NaturalSegmentation) -> Recording {
    Recording {
        // Any format: the pipeline does not look at it.
        format: ingest::Format::Ros1Bag,
        dim,
        tracks,
        segmentation,
        topics: BTreeMap::new(),
        bones: Vec::new(),
    }
}

fn track(joint: &str, user: Option<&str>, episode: usize, samples: Vec<TrackSample>) -> Track {
    Track {
        joint: joint.into(),
        user: user.map(String::from),
        frame_id: "openni_depth_frame".into(),
        episode,
        samples,
    }
}

fn secs(stamp_ns: u64) -> f64 {
    (stamp_ns - T0) as f64 * 1e-9
}

#[test]
fn reaches_are_kept_returns_dropped_and_a_dropout_mid_reach_loses_only_that_reach() {
    let session = session();
    let mut samples = session.samples(0.002, 7);
    // A 0.3 s dropout in the middle of the second reach; at rest a one-frame spike, and two single lost
    // frames (one reported as zero, one as untracked), each a 67 ms hole that stays inside its piece.
    let reach2 = session.strokes[session.reaches[1]];
    let mid = reach2.t0 + 0.5 * reach2.d;
    for s in samples
        .iter_mut()
        .filter(|s| (secs(s.stamp_ns) - mid).abs() < 0.15)
    {
        s.position = None;
    }
    samples[10].position = Some(Vector3::new(0.5, 0.5, 2.5));
    assert!(
        (3.9..4.3).contains(&secs(samples[120].stamp_ns)),
        "samples 120 and 125 are at rest"
    );
    samples[120].position = Some(Vector3::zeros());
    samples[125].position = None;
    let rec = recording(
        vec![
            track("right_hand", Some("1"), 0, samples),
            track("head", Some("1"), 0, session.samples(0.0, 1)),
        ],
        3,
        NaturalSegmentation::Continuous,
    );
    let out = pipeline::run(&rec, &Settings::defaults_for(3)).unwrap();
    let r = &out.report;
    assert_eq!(r.segmentation, Segmentation::RestToRest);
    assert_eq!(
        (r.user.as_deref(), &r.user_choice),
        (Some("1"), &UserChoice::OnlyUser)
    );
    assert_eq!(r.samples.outliers, 1);
    assert_eq!(
        r.samples.untracked,
        2 + 9,
        "two lost frames and nine frames of dropout"
    );

    // Reaches 1 and 3 survive, each from rest to rest around the true stroke, ending at the goal.
    assert_eq!(out.demos.len(), 2, "{r}");
    for (demo, &k) in out
        .demos
        .iter()
        .zip(&[session.reaches[0], session.reaches[2]])
    {
        let stroke = session.strokes[k];
        let (start, end) = (
            secs(demo.stamps_ns[0]),
            secs(*demo.stamps_ns.last().unwrap()),
        );
        assert!(
            start < stroke.t0 + 0.2 && start > stroke.t0 - 0.2,
            "start {start} vs {}",
            stroke.t0
        );
        assert!(
            end > stroke.t0 + stroke.d - 0.3 && end < stroke.t0 + stroke.d + 0.2,
            "end {end} vs {}",
            stroke.t0 + stroke.d
        );
        assert!((xyz(&demo.end().unwrap()) - session.goal).norm() < 0.01);
        assert!((xyz(&demo.start().unwrap()) - stroke.a).norm() < 0.03);
    }
    assert!((Vector3::from_column_slice(&r.goal) - session.goal).norm() < 0.01);
    assert!(r.spread.max < 0.01 && r.spread.count == 2);

    // The returns are dropped as away from the goal, the broken reach as cut by the gap.
    let reasons: Vec<&DropReason> = r.dropped.iter().map(|d| &d.reason).collect();
    assert_eq!(
        reasons
            .iter()
            .filter(|d| matches!(d, DropReason::AwayFromGoal { .. }))
            .count(),
        2,
        "{r}"
    );
    assert!(
        reasons.contains(&&DropReason::EndsInMotion)
            && reasons.contains(&&DropReason::StartsInMotion),
        "{r}"
    );
    for k in &session.returns {
        let s = session.strokes[*k];
        assert!(
            r.dropped
                .iter()
                .any(|d| d.start_s < s.t0 + 0.2 && d.end_s > s.t0 + s.d - 0.3),
            "return at {} not dropped: {r}",
            s.t0
        );
    }
    assert_eq!(
        r.gaps.len(),
        1,
        "the dropout splits, the single lost frames do not: {r}"
    );
    assert!((r.gaps[0].start_s - (mid - 0.15)).abs() < 0.05);
}

#[test]
fn velocities_match_the_analytic_motion_on_jittered_stamps() {
    let session = session();
    let rec = recording(
        vec![track("right_hand", None, 0, session.samples(0.0, 3))],
        3,
        NaturalSegmentation::Continuous,
    );
    let out = pipeline::run(&rec, &Settings::defaults_for(3)).unwrap();
    assert_eq!(out.demos.len(), 3);
    let mut worst: f64 = 0.0;
    for demo in &out.demos {
        for (&t, v) in demo.stamps_ns.iter().zip(&demo.velocities) {
            worst = worst.max((xyz(v) - session.velocity(secs(t))).norm());
        }
    }
    // Peak speed is about 1 m/s; the fit and the differences keep the error at a few mm/s.
    assert!(worst < 0.02, "worst velocity error {worst} m/s");
}

#[test]
fn without_smoothing_positions_are_the_source_samples() {
    let session = session();
    let samples = session.samples(0.001, 5);
    let rec = recording(
        vec![track("right_hand", None, 0, samples.clone())],
        3,
        NaturalSegmentation::Continuous,
    );
    let settings = Settings {
        smoothing: Smoothing::None,
        ..Settings::defaults_for(3)
    };
    let out = pipeline::run(&rec, &settings).unwrap();
    assert!(!out.demos.is_empty());
    let by_stamp: BTreeMap<u64, Vector3<f64>> = samples
        .iter()
        .map(|s| (s.stamp_ns, s.position.unwrap()))
        .collect();
    for demo in &out.demos {
        for (t, p) in demo.stamps_ns.iter().zip(&demo.positions) {
            assert_eq!(by_stamp[t], xyz(p));
        }
    }
}

#[test]
fn explicit_windows_select_exactly_their_samples_or_explain_why_not() {
    let session = session();
    let mut samples = session.samples(0.0, 9);
    for s in samples
        .iter_mut()
        .filter(|s| (2.5..2.8).contains(&secs(s.stamp_ns)))
    {
        s.position = None;
    }
    let rec = recording(
        vec![track("right_hand", None, 0, samples.clone())],
        3,
        NaturalSegmentation::Continuous,
    );
    let windows = vec![
        Window {
            start_s: 0.5,
            end_s: 2.2,
        },
        Window {
            start_s: 5.0,
            end_s: 7.0,
        },
    ];
    let settings = Settings {
        windows,
        keep_all: false,
        ..Settings::defaults_for(3)
    };
    let out = pipeline::run(&rec, &settings).unwrap();
    assert_eq!(out.report.segmentation, Segmentation::Windows);
    assert_eq!(
        out.demos.len(),
        2,
        "windows are the user's choice and are not goal-filtered"
    );
    for (demo, w) in out.demos.iter().zip(&settings.windows) {
        let expected: Vec<u64> = samples
            .iter()
            .map(|s| s.stamp_ns)
            .filter(|&t| (w.start_s..=w.end_s).contains(&secs(t)))
            .collect();
        assert_eq!(demo.stamps_ns, expected);
    }

    let crossing = Settings {
        windows: vec![Window {
            start_s: 2.0,
            end_s: 3.0,
        }],
        ..Settings::defaults_for(3)
    };
    let err = pipeline::run(&rec, &crossing).unwrap_err();
    assert!(
        matches!(err, PipelineError::WindowCrossesGap { .. }),
        "{err}"
    );
    let outside = Settings {
        windows: vec![Window {
            start_s: 100.0,
            end_s: 101.0,
        }],
        ..Settings::defaults_for(3)
    };
    let err = pipeline::run(&rec, &outside).unwrap_err().to_string();
    assert!(err.contains("100:101") && err.contains("0.000-2."), "{err}");
    let short = Settings {
        windows: vec![Window {
            start_s: 1.0,
            end_s: 1.2,
        }],
        ..Settings::defaults_for(3)
    };
    let err = pipeline::run(&rec, &short).unwrap_err();
    assert!(
        matches!(err, PipelineError::TooShort { needed: 9, .. }),
        "{err}"
    );
}

#[test]
fn one_demonstration_per_episode_in_source_units() {
    // LASA-like: 2-D, millimetre-ish units, fast by metric standards, each episode ending at the origin.
    let episodes: Vec<Track> = (0..3)
        .map(|e| {
            let start = Vector3::new(-40.0 + 5.0 * e as f64, 20.0, 0.0);
            let samples = (0..200)
                .map(|i| {
                    let s = i as f64 / 199.0;
                    TrackSample {
                        stamp_ns: i * 20_000_000,
                        position: Some(start * (1.0 - s).powi(2)),
                    }
                })
                .collect();
            track("hand", None, e, samples)
        })
        .collect();
    let rec = recording(episodes, 2, NaturalSegmentation::OnePerEpisode);
    let settings = Settings::defaults_for(2); // the only joint, "hand", is chosen by default
    assert_eq!(settings.max_speed, None);
    let out = pipeline::run(&rec, &settings).unwrap();
    assert_eq!(out.report.segmentation, Segmentation::OnePerEpisode);
    assert_eq!(out.report.joint, "hand");
    assert_eq!(out.demos.len(), 3);
    for (e, demo) in out.demos.iter().enumerate() {
        assert_eq!(demo.len(), 200);
        assert_eq!(out.report.demos[e].episode, e);
        assert!(
            demo.positions
                .iter()
                .chain(&demo.velocities)
                .all(|p| p[2] == 0.0),
            "2-D data stays planar"
        );
        assert!(demo.end().unwrap().norm() < 1e-9);
    }
    assert!(out.report.spread.max < 1e-9);
}

#[test]
fn selection_errors_list_what_exists_and_the_default_user_is_the_longest_tracked() {
    let session = session();
    let mut short = session.samples(0.0, 2);
    short.truncate(100);
    let rec = recording(
        vec![
            track("right_hand", Some("1"), 0, short),
            track("right_hand", Some("2"), 0, session.samples(0.0, 2)),
            track("head", Some("3"), 0, session.samples(0.0, 2)),
        ],
        3,
        NaturalSegmentation::Continuous,
    );
    let out = pipeline::run(&rec, &Settings::defaults_for(3)).unwrap();
    assert_eq!(out.report.user.as_deref(), Some("2"));
    let UserChoice::TrackedLongest { users } = &out.report.user_choice else {
        panic!("{}", out.report.user_choice);
    };
    let counts: Vec<&str> = users.iter().map(|u| u.user.as_str()).collect();
    assert_eq!(counts, ["1", "2"], "{}", out.report.user_choice);
    assert!(
        users[1].tracked > users[0].tracked,
        "{}",
        out.report.user_choice
    );

    let err = pipeline::run(
        &rec,
        &Settings {
            joint: Some("left_wrist".into()),
            ..Settings::defaults_for(3)
        },
    )
    .unwrap_err();
    assert_eq!(
        err,
        PipelineError::NoSuchJoint {
            joint: "left_wrist".into(),
            available: vec!["head".into(), "right_hand".into()]
        }
    );
    let err = pipeline::run(
        &rec,
        &Settings {
            user: Some("3".into()),
            ..Settings::defaults_for(3)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("\"3\"") && err.contains("1, 2"), "{err}");
    let empty = recording(Vec::new(), 3, NaturalSegmentation::Continuous);
    assert_eq!(
        pipeline::run(&empty, &Settings::defaults_for(3)).unwrap_err(),
        PipelineError::NoTracks
    );
}

#[test]
fn a_recording_of_rest_only_has_nothing_to_learn() {
    let samples = (0..200)
        .map(|i| TrackSample {
            stamp_ns: T0 + i * 33_333_333,
            position: Some(Vector3::new(1.0, 0.0, 1.0)),
        })
        .collect();
    let rec = recording(
        vec![track("right_hand", None, 0, samples)],
        3,
        NaturalSegmentation::Continuous,
    );
    let err = pipeline::run(&rec, &Settings::defaults_for(3)).unwrap_err();
    assert_eq!(
        err,
        PipelineError::NothingLeft(pipeline::Dropped {
            segments: Vec::new(),
            move_speed: 0.2,
            joint_space: false,
        })
    );
    assert_eq!(
        err.to_string(),
        "no demonstration left after filtering: the joint never moved faster than the move speed 0.2"
    );
}

/// A long recording whose chosen joint is tracked only in flashes: thousands of fragments, each dropped.
/// The error counts them per reason and lists the first few, in one short line, not all of them.
#[test]
fn thousands_of_dropped_fragments_are_summarised() {
    let frame = 33_333_333;
    // A resting stretch long enough to smooth (so the error is not "too short"), then 5000 flashes of
    // three tracked samples, each after a 0.5 s gap.
    let mut samples: Vec<TrackSample> = (0..60)
        .map(|i| TrackSample {
            stamp_ns: T0 + i * frame,
            position: Some(Vector3::new(1.0, 0.0, 1.0)),
        })
        .collect();
    let mut t = T0 + 60 * frame;
    for _ in 0..5000 {
        t += 500_000_000;
        for _ in 0..3 {
            samples.push(TrackSample {
                stamp_ns: t,
                position: Some(Vector3::new(1.0, 0.0, 1.0)),
            });
            t += frame;
        }
    }
    let rec = recording(
        vec![track("right_hand", None, 0, samples)],
        3,
        NaturalSegmentation::Continuous,
    );
    let err = pipeline::run(&rec, &Settings::defaults_for(3)).unwrap_err();
    let PipelineError::NothingLeft(dropped) = &err else {
        panic!("{err}");
    };
    assert_eq!(
        dropped.segments.len(),
        5000,
        "every fragment is kept for --json"
    );
    let text = err.to_string();
    assert!(text.len() < 400, "{} characters: {text}", text.len());
    assert!(!text.contains('\n'), "{text}");
    assert!(
        text.contains("5000 segments dropped (5000 tracking fragments shorter than 9 samples)"),
        "{text}"
    );
    assert_eq!(
        text.matches("s tracking fragment shorter than").count(),
        pipeline::Dropped::FIRST,
        "{text}"
    );
}

#[test]
fn smoothing_equals_scipy_savgol_filter_on_uniform_stamps() {
    let mut rng = Lcg(11);
    let values: Vec<f64> = (0..50)
        .map(|i| (i as f64 * 0.2).sin() + 0.1 * rng.next())
        .collect();
    let times: Vec<f64> = (0..50).map(|i| i as f64 / 30.0).collect();
    let points: Vec<Vector3<f64>> = values.iter().map(|&v| Vector3::new(v, 0.0, 0.0)).collect();
    let ours = pipeline::savgol::smooth(
        &pipeline::SavitzkyGolay::new(9, 3).unwrap(),
        &times,
        &points,
    );
    let script = "import json, sys\nfrom scipy.signal import savgol_filter\nx = json.loads(sys.argv[1])\nprint(json.dumps(savgol_filter(x, 9, 3, mode='interp').tolist()))";
    let out = testkit::output(
        std::process::Command::new(testkit::python())
            .arg("-c")
            .arg(script)
            .arg(serde_json::to_string(&values).unwrap()),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scipy: Vec<f64> = serde_json::from_slice(&out.stdout).unwrap();
    for (i, (a, b)) in ours.iter().zip(&scipy).enumerate() {
        assert!((a.x - b).abs() < 1e-10, "sample {i}: {} vs scipy {b}", a.x);
    }
}
