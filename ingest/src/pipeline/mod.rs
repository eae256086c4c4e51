//! From a [`Recording`] to [`Demonstration`]s: select one joint of one person, validate stamps, split at
//! tracking loss, smooth, segment, keep the motions that end at the common goal, differentiate.
//!
//! Each step lives in its own module and documents its exact rule there:
//! [`select`] (joint and user), [`stamps`] (ordering and duplicates), [`tracking`] (gaps, zeros, jumps),
//! [`savgol`] (smoothing on uneven stamps), [`segment`] (rest to rest, windows), [`goal`] (end-point
//! cluster), [`derivative`] (central differences on uneven stamps), [`report`] (what happened); `cut` applies
//! the segmentation to the tracked pieces. [`run`] reads as the list of steps, each a function below it.
//!
//! Velocities of a demonstration are the central differences of *its own* smoothed positions (one-sided
//! at its first and last sample), so a demonstration read back from demos.mcap is self-consistent.

mod cut;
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
    Segmentation, Spread, UserChoice,
};
// What the pipeline is run with is stored in the `cdsp.ingest` record, whose readers are below the stages:
// the settings' types are `formats::ingest_record::settings`'s.
pub use formats::ingest_record::settings::{Settings, Smoothing};
pub use savgol::SavitzkyGolay;
pub use segment::{RestThresholds, Window};

use crate::{Demonstration, NaturalSegmentation, Recording};
use cut::{Cut, MinSamples, Smoothed};
use formats::point::{from_xyz, xyz};
use nalgebra::Vector3;
use tracking::{Limits, Piece};

/// The demonstrations and how they were obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The demonstrations, in the order of [`Report::demos`].
    pub demos: Vec<Demonstration>,
    /// What was kept, dropped and cut, and the goal.
    pub report: Report,
}

/// Runs the whole pipeline on one recording: choose the track, clean it (stamps, tracking loss, fragments),
/// smooth and cut it into motions, keep those that end at the goal, differentiate them, and report.
pub fn run(recording: &Recording, settings: &Settings) -> Result<Outcome, PipelineError> {
    let chosen = select::select(
        recording,
        settings.joint.as_deref(),
        settings.user.as_deref(),
        settings.zero_is_untracked,
    )?;
    let frame_id = single_frame(&chosen)?;
    // Times in the report count from the recording's first stamp, whichever track it belongs to.
    let origin_ns = recording
        .tracks
        .iter()
        .flat_map(|t| t.samples.iter().map(|s| s.stamp_ns))
        .min()
        .unwrap_or(0);
    let segmentation = segmentation(recording, settings);
    let minimum = MinSamples::of(&settings.smoothing);
    let clean = clean(&chosen, settings, origin_ns)?;
    let mut dropped = Vec::new();
    let pieces = drop_fragments(
        clean.pieces,
        segmentation,
        &minimum,
        origin_ns,
        &mut dropped,
    )?;
    let smoothed = cut::smooth(pieces, &settings.smoothing, minimum.needed, origin_ns);
    let cuts = cut::cut(&smoothed, segmentation, settings, &minimum, &mut dropped)?;
    if cuts.is_empty() {
        return Err(PipelineError::NothingLeft(Dropped {
            segments: dropped,
            move_speed: settings.rest.move_speed,
        }));
    }
    let goal = Goal::of(&smoothed, &cuts, segmentation, settings.goal_radius);
    let kept = keep_at_goal(&smoothed, cuts, &goal, settings, &mut dropped);
    let (demos, summaries) = differentiate(&smoothed, &kept, &frame_id, recording.dim);
    dropped.sort_by(|a, b| {
        (a.episode, a.start_s)
            .partial_cmp(&(b.episode, b.start_s))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let report = Report {
        joint: chosen.joint,
        user: chosen.user,
        user_choice: chosen.how,
        frame_id,
        dim: recording.dim,
        recording_start_ns: origin_ns,
        segmentation,
        samples: clean.counts,
        demos: summaries,
        dropped,
        gaps: clean.gaps,
        goal: goal.centre.into(),
        spread: goal.spread,
    };
    tracing::debug!(
        demos = demos.len(),
        dropped = report.dropped.len(),
        gaps = report.gaps.len(),
        "pipeline done"
    );
    Ok(Outcome { demos, report })
}

/// The one frame all the chosen tracks are in: positions in two frames cannot be one demonstration set.
fn single_frame(chosen: &select::Selection) -> Result<String, PipelineError> {
    let mut frames: Vec<String> = chosen.tracks.iter().map(|t| t.frame_id.clone()).collect();
    frames.sort();
    frames.dedup();
    if frames.len() > 1 {
        return Err(PipelineError::MixedFrames {
            track: select::label(chosen.tracks[0], 1),
            frames,
        });
    }
    Ok(frames.swap_remove(0))
}

/// Explicit windows win; otherwise the recording's natural segmentation.
fn segmentation(recording: &Recording, settings: &Settings) -> Segmentation {
    if !settings.windows.is_empty() {
        Segmentation::Windows
    } else {
        match recording.segmentation {
            NaturalSegmentation::Continuous => Segmentation::RestToRest,
            NaturalSegmentation::OnePerEpisode => Segmentation::OnePerEpisode,
        }
    }
}

/// The chosen tracks with bad stamps refused and tracking loss cut out.
struct Clean {
    counts: SampleCounts,
    gaps: Vec<Gap>,
    /// Stretches of continuous tracking, in recording order.
    pieces: Vec<Piece>,
}

/// Validates each track's stamps and splits it at tracking loss; fails if nothing was tracked at all.
fn clean(
    chosen: &select::Selection,
    settings: &Settings,
    origin_ns: u64,
) -> Result<Clean, PipelineError> {
    let episodes = chosen
        .tracks
        .iter()
        .map(|t| t.episode)
        .max()
        .map_or(0, |e| e + 1);
    let limits = Limits {
        max_speed: settings.max_speed,
        max_gap_s: settings.max_gap_s,
        zero_is_untracked: settings.zero_is_untracked,
    };
    let mut clean = Clean {
        counts: SampleCounts::default(),
        gaps: Vec::new(),
        pieces: Vec::new(),
    };
    for track in &chosen.tracks {
        let label = select::label(track, episodes);
        let (samples, duplicates) = stamps::validate(&label, &track.samples)?;
        let split = tracking::split(&samples, track.episode, &limits, origin_ns);
        clean.counts.total += track.samples.len();
        clean.counts.duplicates += duplicates;
        clean.counts.untracked += split.untracked;
        clean.counts.outliers += split.outliers;
        clean.gaps.extend(split.gaps);
        clean.pieces.extend(split.pieces);
    }
    if clean.pieces.is_empty() {
        let track = select::label(chosen.tracks[0], 1);
        return Err(PipelineError::NothingTracked {
            track,
            samples: clean.counts.total,
        });
    }
    Ok(clean)
}

/// Pieces too short to smooth: in a continuous recording they are fragments between gaps and are dropped
/// (unless nothing else is left); an episode that short is an error, since the user asked for it whole.
fn drop_fragments(
    mut pieces: Vec<Piece>,
    segmentation: Segmentation,
    minimum: &MinSamples,
    origin_ns: u64,
    dropped: &mut Vec<DroppedSegment>,
) -> Result<Vec<Piece>, PipelineError> {
    let needed = minimum.needed;
    if segmentation == Segmentation::RestToRest {
        if pieces.iter().all(|p| p.samples() < needed) {
            let longest = pieces.iter().map(Piece::samples).max().unwrap_or(0);
            let what = "the longest stretch of continuous tracking".into();
            return Err(minimum.too_short(what, longest));
        }
        for p in pieces.iter().filter(|p| p.samples() < needed) {
            let times = p.times_s(origin_ns);
            dropped.push(DroppedSegment {
                episode: p.episode,
                start_s: times[0],
                end_s: times[times.len() - 1],
                samples: p.samples(),
                end: p.positions[p.samples() - 1].into(),
                reason: DropReason::Fragment { needed },
            });
        }
        pieces.retain(|p| p.samples() >= needed);
    } else if segmentation == Segmentation::OnePerEpisode {
        if let Some(p) = pieces.iter().find(|p| p.samples() < needed) {
            let what = format!(
                "episode {} from {} s",
                p.episode,
                cut::interval(&p.times_s(origin_ns))
            );
            return Err(minimum.too_short(what, p.samples()));
        }
    }
    Ok(pieces)
}

/// Where the motions end and which of them end at the goal.
struct Goal {
    centre: Vector3<f64>,
    /// The end point of each cut, and whether it is at the goal.
    ends: Vec<Vector3<f64>>,
    at_goal: Vec<bool>,
    spread: Spread,
}

impl Goal {
    /// From rest to rest the goal is the dominant cluster of end points (a continuous recording also holds
    /// motions back to the start); windows and episodes are all taken to end at the goal.
    fn of(smoothed: &[Smoothed], cuts: &[Cut], segmentation: Segmentation, radius: f64) -> Self {
        let ends: Vec<Vector3<f64>> = cuts
            .iter()
            .map(|c| smoothed[c.piece].positions[c.range.end - 1])
            .collect();
        let (centre, at_goal) = if segmentation == Segmentation::RestToRest {
            goal::dominant_cluster(&ends, radius)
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
        let goal_ends: Vec<formats::Point> = goal_ends.into_iter().map(from_xyz).collect();
        let spread = Spread::of(&goal_ends, &from_xyz(centre));
        Self {
            centre,
            ends,
            at_goal,
            spread,
        }
    }
}

/// A cut that becomes a demonstration, with its end point's distance to the goal.
struct Kept {
    cut: Cut,
    end: Vector3<f64>,
    distance: f64,
}

/// The cuts that end at the goal (all of them with `keep_all`); the others go to `dropped`.
fn keep_at_goal(
    smoothed: &[Smoothed],
    cuts: Vec<Cut>,
    goal: &Goal,
    settings: &Settings,
    dropped: &mut Vec<DroppedSegment>,
) -> Vec<Kept> {
    let mut kept = Vec::new();
    for (cut, (&end, &reached)) in cuts.into_iter().zip(goal.ends.iter().zip(&goal.at_goal)) {
        let distance = (end - goal.centre).norm();
        if !reached && !settings.keep_all {
            let reason = DropReason::AwayFromGoal {
                distance,
                radius: settings.goal_radius,
            };
            dropped.push(smoothed[cut.piece].dropped(cut.range, reason));
            continue;
        }
        kept.push(Kept { cut, end, distance });
    }
    kept
}

/// The demonstrations: each kept cut's smoothed positions and their velocities, with its summary.
fn differentiate(
    smoothed: &[Smoothed],
    kept: &[Kept],
    frame_id: &str,
    dim: usize,
) -> (Vec<Demonstration>, Vec<DemoSummary>) {
    let mut demos = Vec::new();
    let mut summaries = Vec::new();
    for k in kept {
        let s = &smoothed[k.cut.piece];
        let range = k.cut.range.clone();
        let times = &s.times_s[range.clone()];
        let positions = &s.positions[range.clone()];
        let velocities = derivative::central_differences(times, positions);
        let demo = Demonstration {
            frame_id: frame_id.to_string(),
            dim,
            stamps_ns: s.piece.stamps_ns[range].to_vec(),
            positions: positions.iter().copied().map(from_xyz).collect(),
            velocities: velocities.into_iter().map(from_xyz).collect(),
        };
        summaries.push(DemoSummary {
            index: demos.len(),
            episode: s.piece.episode,
            start_s: times[0],
            end_s: times[times.len() - 1],
            duration_s: demo.duration_s(),
            samples: demo.len(),
            start: xyz(&demo.positions[0]).into(),
            end: k.end.into(),
            distance_to_goal: k.distance,
        });
        demos.push(demo);
    }
    (demos, summaries)
}
