//! From a [`Recording`] to [`Demonstration`]s: select one joint of one person, validate stamps, split at
//! tracking loss, smooth, segment, keep the motions that end at the common goal, differentiate.
//!
//! Each step lives in its own module and documents its exact rule there:
//! [`select`] (joint and user), [`stamps`] (ordering and duplicates), [`tracking`] (gaps, zeros, jumps),
//! [`savgol`] (smoothing on uneven stamps), [`segment`] (rest to rest, windows), [`goal`] (end-point
//! cluster), [`derivative`] (central differences on uneven stamps), [`report`] (what happened).
//!
//! Velocities of a demonstration are the central differences of *its own* smoothed positions (one-sided
//! at its first and last sample), so a demonstration read back from demos.mcap is self-consistent.

pub mod derivative;
pub mod error;
pub mod goal;
pub mod report;
pub mod savgol;
pub mod segment;
pub mod select;
pub mod stamps;
pub mod tracking;

pub use error::PipelineError;
pub use report::{
    DemoSummary, DropReason, Dropped, DroppedSegment, Gap, GapCause, Report, SampleCounts,
    Segmentation, Spread,
};
pub use savgol::SavitzkyGolay;
pub use segment::{RestThresholds, Window};

use crate::{Demonstration, NaturalSegmentation, Recording};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::Range;
use std::str::FromStr;
use tracking::{Limits, Piece};

/// How positions are smoothed before differentiation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Smoothing {
    None,
    SavitzkyGolay { window: usize, order: usize },
}

impl Smoothing {
    /// The fewest samples a demonstration may have: the smoothing window, and at least the three
    /// samples a second-order difference needs.
    pub fn min_samples(&self) -> usize {
        match self {
            Self::None => 3,
            Self::SavitzkyGolay { window, .. } => (*window).max(3),
        }
    }

    fn apply(&self, times_s: &[f64], x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        match *self {
            Self::None => x.to_vec(),
            Self::SavitzkyGolay { window, order } => {
                SavitzkyGolay { window, order }.apply(times_s, x)
            }
        }
    }
}

impl fmt::Display for Smoothing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => write!(f, "none"),
            Self::SavitzkyGolay { window, order } => write!(f, "{window},{order}"),
        }
    }
}

impl FromStr for Smoothing {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim().eq_ignore_ascii_case("none") {
            return Ok(Self::None);
        }
        let sg: SavitzkyGolay = s.parse()?;
        Ok(Self::SavitzkyGolay {
            window: sg.window,
            order: sg.order,
        })
    }
}

/// Every setting of the pipeline; stored verbatim in the `cdsp.ingest` record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// `None`: `right_hand`, or the only joint of a single-joint recording.
    pub joint: Option<String>,
    /// `None`: the only user, or the one tracked longest.
    pub user: Option<String>,
    pub smoothing: Smoothing,
    /// Fastest believable joint speed in position units per second; `None` disables jump detection.
    pub max_speed: Option<f64>,
    /// Longest hole without a tracked sample a demonstration may span, in seconds.
    pub max_gap_s: f64,
    /// An exact `(0, 0, 0)` is a lost joint (Kinect trackers), not a position.
    pub zero_is_untracked: bool,
    /// Explicit windows; empty means the recording's natural segmentation (rest to rest, or one
    /// demonstration per episode).
    pub windows: Vec<Window>,
    pub rest: RestThresholds,
    /// End points within this distance of the goal cluster's centre count as reaching the goal.
    pub goal_radius: f64,
    /// Keep motions that do not end at the goal.
    pub keep_all: bool,
}

impl Settings {
    /// Defaults for data of dimension `dim`. 3-D data is skeleton tracking in metres: physical limits
    /// (5 m/s is faster than any arm moves) and zero means lost. 2-D benchmarks (LASA) are in their own
    /// units and end exactly at the origin: no speed limit, zero is a position.
    pub fn defaults_for(dim: usize) -> Self {
        Self {
            joint: None,
            user: None,
            smoothing: Smoothing::SavitzkyGolay {
                window: 9,
                order: 3,
            },
            max_speed: (dim == 3).then_some(5.0),
            max_gap_s: 0.1,
            zero_is_untracked: dim == 3,
            windows: Vec::new(),
            rest: RestThresholds::default(),
            goal_radius: 0.1,
            keep_all: false,
        }
    }
}

/// The demonstrations and how they were obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub demos: Vec<Demonstration>,
    pub report: Report,
}

/// A piece of tracking with its sample times (seconds since the recording start) and smoothed positions.
struct Smoothed {
    piece: Piece,
    times_s: Vec<f64>,
    positions: Vec<Vector3<f64>>,
}

impl Smoothed {
    fn dropped(&self, range: Range<usize>, reason: DropReason) -> DroppedSegment {
        DroppedSegment {
            episode: self.piece.episode,
            start_s: self.times_s[range.start],
            end_s: self.times_s[range.end - 1],
            samples: range.len(),
            end: self.positions[range.end - 1].into(),
            reason,
        }
    }
}

/// A demonstration to be: a sample range of a smoothed piece.
struct Cut {
    piece: usize,
    range: Range<usize>,
}

/// `first-last` of non-empty sample times, for messages.
fn interval(times: &[f64]) -> String {
    format!("{:.3}-{:.3}", times[0], times[times.len() - 1])
}

/// Runs the whole pipeline on one recording.
pub fn run(recording: &Recording, settings: &Settings) -> Result<Outcome, PipelineError> {
    let chosen = select::select(
        recording,
        settings.joint.as_deref(),
        settings.user.as_deref(),
        settings.zero_is_untracked,
    )?;
    let episodes = chosen
        .tracks
        .iter()
        .map(|t| t.episode)
        .max()
        .map_or(0, |e| e + 1);
    let mut frames: Vec<String> = chosen.tracks.iter().map(|t| t.frame_id.clone()).collect();
    frames.sort();
    frames.dedup();
    if frames.len() > 1 {
        return Err(PipelineError::MixedFrames {
            track: select::label(chosen.tracks[0], 1),
            frames,
        });
    }
    let origin_ns = recording
        .tracks
        .iter()
        .flat_map(|t| t.samples.iter().map(|s| s.stamp_ns))
        .min()
        .unwrap_or(0);
    let limits = Limits {
        max_speed: settings.max_speed,
        max_gap_s: settings.max_gap_s,
        zero_is_untracked: settings.zero_is_untracked,
    };
    let min_samples = settings.smoothing.min_samples();
    let window_text = settings.smoothing.to_string();

    // Stamps and tracking loss, per track.
    let mut counts = SampleCounts::default();
    let mut gaps = Vec::new();
    let mut pieces = Vec::new();
    for track in &chosen.tracks {
        let label = select::label(track, episodes);
        let (samples, duplicates) = stamps::validate(&label, &track.samples)?;
        let split = tracking::split(&samples, track.episode, &limits, origin_ns);
        counts.total += track.samples.len();
        counts.duplicates += duplicates;
        counts.untracked += split.untracked;
        counts.outliers += split.outliers;
        gaps.extend(split.gaps);
        pieces.extend(split.pieces);
    }
    if pieces.is_empty() {
        let track = select::label(chosen.tracks[0], 1);
        return Err(PipelineError::NothingTracked {
            track,
            samples: counts.total,
        });
    }

    let segmentation = if !settings.windows.is_empty() {
        Segmentation::Windows
    } else {
        match recording.segmentation {
            NaturalSegmentation::Continuous => Segmentation::RestToRest,
            NaturalSegmentation::OnePerEpisode => Segmentation::OnePerEpisode,
        }
    };
    let mut dropped = Vec::new();
    let too_short = |what: String, samples: usize| PipelineError::TooShort {
        what,
        samples,
        needed: min_samples,
        window: window_text.clone(),
    };
    if segmentation == Segmentation::RestToRest {
        // Fragments between gaps cannot be smoothed; they are dropped, unless nothing else is left.
        if pieces.iter().all(|p| p.samples() < min_samples) {
            let longest = pieces.iter().map(Piece::samples).max().unwrap_or(0);
            return Err(too_short(
                "the longest stretch of continuous tracking".into(),
                longest,
            ));
        }
        for p in pieces.iter().filter(|p| p.samples() < min_samples) {
            let times = p.times_s(origin_ns);
            dropped.push(DroppedSegment {
                episode: p.episode,
                start_s: times[0],
                end_s: times[times.len() - 1],
                samples: p.samples(),
                end: p.positions[p.samples() - 1].into(),
                reason: DropReason::Fragment {
                    needed: min_samples,
                },
            });
        }
        pieces.retain(|p| p.samples() >= min_samples);
    } else if segmentation == Segmentation::OnePerEpisode {
        if let Some(p) = pieces.iter().find(|p| p.samples() < min_samples) {
            let what = format!(
                "episode {} from {} s",
                p.episode,
                interval(&p.times_s(origin_ns))
            );
            return Err(too_short(what, p.samples()));
        }
    }

    let smoothed: Vec<Smoothed> = pieces
        .into_iter()
        .map(|piece| {
            let times_s = piece.times_s(origin_ns);
            let positions = if piece.samples() >= min_samples {
                settings.smoothing.apply(&times_s, &piece.positions)
            } else {
                piece.positions.clone()
            };
            Smoothed {
                piece,
                times_s,
                positions,
            }
        })
        .collect();

    let mut cuts = Vec::new();
    match segmentation {
        Segmentation::Windows => {
            let tracked: Vec<String> = smoothed.iter().map(|s| interval(&s.times_s)).collect();
            for w in &settings.windows {
                let hits: Vec<(usize, Range<usize>)> = smoothed
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (i, w.range(&s.times_s)))
                    .filter(|(_, r)| !r.is_empty())
                    .collect();
                match hits.as_slice() {
                    [] => {
                        return Err(PipelineError::EmptyWindow {
                            window: w.to_string(),
                            tracked,
                        })
                    }
                    [(piece, range)] => {
                        if range.len() < min_samples {
                            return Err(too_short(format!("segment window {w}"), range.len()));
                        }
                        cuts.push(Cut {
                            piece: *piece,
                            range: range.clone(),
                        });
                    }
                    [(a, _), (b, _), ..] => {
                        let gap = format!(
                            "{:.3}-{:.3} s",
                            smoothed[*a].times_s.last().copied().unwrap_or(0.0),
                            smoothed[*b].times_s[0]
                        );
                        return Err(PipelineError::WindowCrossesGap {
                            window: w.to_string(),
                            gap,
                            tracked,
                        });
                    }
                }
            }
        }
        Segmentation::OnePerEpisode => {
            cuts.extend(smoothed.iter().enumerate().map(|(piece, s)| Cut {
                piece,
                range: 0..s.piece.samples(),
            }))
        }
        Segmentation::RestToRest => {
            for (piece, s) in smoothed.iter().enumerate() {
                let v = derivative::central_differences(&s.times_s, &s.positions);
                for m in segment::rest_to_rest(&s.times_s, &v, &settings.rest) {
                    let reason = m.dropped.or_else(|| {
                        (m.range.len() < min_samples).then_some(DropReason::Fragment {
                            needed: min_samples,
                        })
                    });
                    match reason {
                        Some(reason) => dropped.push(s.dropped(m.range, reason)),
                        None => cuts.push(Cut {
                            piece,
                            range: m.range,
                        }),
                    }
                }
            }
        }
    }
    if cuts.is_empty() {
        return Err(PipelineError::NothingLeft(Dropped {
            segments: dropped,
            move_speed: settings.rest.move_speed,
        }));
    }

    // The goal.
    let ends: Vec<Vector3<f64>> = cuts
        .iter()
        .map(|c| smoothed[c.piece].positions[c.range.end - 1])
        .collect();
    let (goal, at_goal) = if segmentation == Segmentation::RestToRest {
        goal::dominant_cluster(&ends, settings.goal_radius)
    } else {
        let all = vec![true; ends.len()];
        (goal::mean(&ends, &all), all)
    };
    let goal_ends: Vec<Vector3<f64>> = ends
        .iter()
        .zip(&at_goal)
        .filter(|(_, &g)| g)
        .map(|(e, _)| *e)
        .collect();
    let spread = Spread::of(&goal_ends, &goal);

    let mut demos = Vec::new();
    let mut summaries = Vec::new();
    for (cut, (&end, &reached)) in cuts.iter().zip(ends.iter().zip(&at_goal)) {
        let s = &smoothed[cut.piece];
        let distance = (end - goal).norm();
        if !reached && !settings.keep_all {
            dropped.push(s.dropped(
                cut.range.clone(),
                DropReason::AwayFromGoal {
                    distance,
                    radius: settings.goal_radius,
                },
            ));
            continue;
        }
        let times = &s.times_s[cut.range.clone()];
        let positions = s.positions[cut.range.clone()].to_vec();
        let demo = Demonstration {
            frame_id: frames[0].clone(),
            dim: recording.dim,
            stamps_ns: s.piece.stamps_ns[cut.range.clone()].to_vec(),
            velocities: derivative::central_differences(times, &positions),
            positions,
        };
        summaries.push(DemoSummary {
            index: demos.len(),
            episode: s.piece.episode,
            start_s: times[0],
            end_s: times[times.len() - 1],
            duration_s: demo.duration_s(),
            samples: demo.len(),
            start: demo.positions[0].into(),
            end: end.into(),
            distance_to_goal: distance,
        });
        demos.push(demo);
    }
    dropped.sort_by(|a, b| {
        (a.episode, a.start_s)
            .partial_cmp(&(b.episode, b.start_s))
            .unwrap_or(std::cmp::Ordering::Equal)
    });

    let report = Report {
        joint: chosen.joint,
        user: chosen.user,
        user_choice: chosen.how,
        frame_id: frames[0].clone(),
        dim: recording.dim,
        recording_start_ns: origin_ns,
        segmentation,
        samples: counts,
        demos: summaries,
        dropped,
        gaps,
        goal: goal.into(),
        spread,
    };
    tracing::debug!(
        demos = demos.len(),
        dropped = report.dropped.len(),
        gaps = report.gaps.len(),
        "pipeline done"
    );
    Ok(Outcome { demos, report })
}
