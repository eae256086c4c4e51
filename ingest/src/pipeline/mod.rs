//! From a [`Recording`] to [`Demonstration`]s: select one joint of one person, validate stamps, split at
//! tracking loss, smooth, segment, keep the motions that end at the common goal, differentiate.
//!
//! Each step lives in its own module and documents its exact rule there:
//! [`select`] (joint and user), [`stamps`] (ordering and duplicates), [`tracking`] (gaps, zeros, jumps),
//! [`savgol`] (smoothing on uneven stamps), [`segment`] (rest to rest, windows), [`goal`] (end-point
//! cluster), [`derivative`] (central differences on uneven stamps), [`report`] (what happened); `cut` applies
//! the segmentation to the tracked pieces. [`run`] reads as the list of steps, each a function below it.
//!
//! Joint states ([`run_joints`]) go through the same steps after [`joints`] has checked the joints chosen
//! and unwrapped the revolute ones: every step works in any dimension (skeletons in 3, joint
//! configurations padded to [`formats::MAX_DIM`]), with speeds and distances in the state's units (rad/s
//! and rad in joint space).
//!
//! Velocities of a demonstration are the central differences of *its own* smoothed positions (one-sided
//! at its first and last sample), so a demonstration read back from demos.mcap is self-consistent.

mod cut;
pub mod derivative;
pub mod error;
pub mod goal;
pub mod joints;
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

use crate::{Demonstration, JointRecording, NaturalSegmentation, Recording, TrackSample};
use cut::{Cut, MinSamples, Smoothed};
use formats::{point, Point, StateSpace};
use nalgebra::SVector;
use tracking::{Limits, Piece};

/// The demonstrations and how they were obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The demonstrations, in the order of [`Report::demos`].
    pub demos: Vec<Demonstration>,
    /// What was kept, dropped and cut, and the goal.
    pub report: Report,
    /// What the demonstrations' coordinates are.
    pub space: StateSpace,
}

/// How many coordinates the report stores per point: 3 for Cartesian data (planar data keeps its zero
/// `z`, as files always have), one per joint in joint space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Stored(usize);

impl Stored {
    /// The first coordinates of `v`, as the report stores them.
    pub(crate) fn coords<const D: usize>(self, v: &SVector<f64, D>) -> Vec<f64> {
        v.as_slice()[..self.0].to_vec()
    }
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
    let episodes = chosen
        .tracks
        .iter()
        .map(|t| t.episode)
        .max()
        .map_or(0, |e| e + 1);
    let tracks: Vec<Input<'_, 3>> = (chosen.tracks.iter())
        .map(|t| Input {
            label: select::label(t, episodes),
            episode: t.episode,
            samples: &t.samples,
        })
        .collect();
    let shape = Shape {
        dim: recording.dim,
        stored: Stored(3),
        natural: recording.segmentation,
        origin_ns,
        frame_id: &frame_id,
        untracked_label: select::label(chosen.tracks[0], 1),
        joint_space: false,
    };
    let made = demonstrations(&tracks, settings, &shape)?;
    Ok(made.outcome(
        Who {
            joint: chosen.joint,
            user: chosen.user,
            user_choice: chosen.how,
        },
        &shape,
        StateSpace::Cartesian,
    ))
}

/// Runs the pipeline on the joint states of a topic ([`joints`] checks the joints chosen and unwraps the
/// revolute ones): the same steps as [`run`], in the joints' units, on the one track of the topic.
pub fn run_joints(
    recording: &JointRecording,
    settings: &Settings,
    space: &StateSpace,
) -> Result<Outcome, PipelineError> {
    let samples = joints::prepare(recording, space)?;
    let origin_ns = recording
        .samples
        .iter()
        .map(|s| s.stamp_ns)
        .min()
        .unwrap_or(0);
    let label = recording.topic.clone();
    let tracks = [Input {
        label: label.clone(),
        episode: 0,
        samples: &samples,
    }];
    let shape = Shape {
        dim: recording.chosen.len(),
        stored: Stored(recording.chosen.len()),
        natural: NaturalSegmentation::Continuous,
        origin_ns,
        frame_id: &recording.frame_id,
        untracked_label: label,
        joint_space: true,
    };
    let made = demonstrations(&tracks, settings, &shape)?;
    Ok(made.outcome(
        Who {
            joint: ros_topics_joint(&recording.topic),
            user: None,
            user_choice: UserChoice::SinglePersonSource,
        },
        &shape,
        space.clone(),
    ))
}

/// Runs the pipeline on demonstrations given as arrays (`crate::arrays`): one episode each, cut as they are
/// ([`NaturalSegmentation::OnePerEpisode`]), in `dim` coordinates (a joint space from 4 on).
pub fn run_arrays(
    episodes: &[Vec<TrackSample<Point>>],
    dim: usize,
    frame_id: &str,
    settings: &Settings,
    space: StateSpace,
) -> Result<Outcome, PipelineError> {
    let origin_ns = (episodes.iter().flatten())
        .map(|s| s.stamp_ns)
        .min()
        .unwrap_or(0);
    let tracks: Vec<Input<'_, { formats::MAX_DIM }>> = (episodes.iter().enumerate())
        .map(|(episode, samples)| Input {
            label: format!("demonstration {episode}"),
            episode,
            samples,
        })
        .collect();
    let shape = Shape {
        dim,
        stored: Stored(dim.max(3)),
        natural: NaturalSegmentation::OnePerEpisode,
        origin_ns,
        frame_id,
        untracked_label: "the arrays".into(),
        joint_space: !space.is_cartesian(),
    };
    let made = demonstrations(&tracks, settings, &shape)?;
    Ok(made.outcome(
        Who {
            joint: crate::arrays::JOINT.into(),
            user: None,
            user_choice: UserChoice::SinglePersonSource,
        },
        &shape,
        space,
    ))
}

/// The record's `joint` of a joint-state recording: its topic, as for point topics (without the leading
/// `/`).
fn ros_topics_joint(topic: &str) -> String {
    crate::sources::ros_topics::strip_slash(topic).to_owned()
}

/// One track to cut demonstrations from.
struct Input<'a, const D: usize> {
    /// Its name in messages.
    label: String,
    /// The episode it is.
    episode: usize,
    /// Its samples, in the source's order.
    samples: &'a [TrackSample<SVector<f64, D>>],
}

/// What the demonstrations of a set of tracks are: their dimension, how the report stores their points,
/// how the recording divides, where its time starts and the frame.
struct Shape<'a> {
    dim: usize,
    stored: Stored,
    natural: NaturalSegmentation,
    origin_ns: u64,
    frame_id: &'a str,
    /// The track named when nothing at all is tracked.
    untracked_label: String,
    /// Joint states (speeds in rad/s) rather than positions.
    joint_space: bool,
}

/// Whose motions they are, for the report.
struct Who {
    joint: String,
    user: Option<String>,
    user_choice: UserChoice,
}

/// The demonstrations of a set of tracks and what the report says of them.
struct Made {
    demos: Vec<Demonstration>,
    summaries: Vec<DemoSummary>,
    segmentation: Segmentation,
    counts: SampleCounts,
    gaps: Vec<Gap>,
    dropped: Vec<DroppedSegment>,
    goal: Vec<f64>,
    spread: Spread,
}

impl Made {
    fn outcome(self, who: Who, shape: &Shape<'_>, space: StateSpace) -> Outcome {
        let report = Report {
            joint: who.joint,
            user: who.user,
            user_choice: who.user_choice,
            frame_id: shape.frame_id.to_owned(),
            dim: shape.dim,
            recording_start_ns: shape.origin_ns,
            segmentation: self.segmentation,
            samples: self.counts,
            demos: self.summaries,
            dropped: self.dropped,
            gaps: self.gaps,
            goal: self.goal,
            spread: self.spread,
        };
        tracing::debug!(
            demos = self.demos.len(),
            dropped = report.dropped.len(),
            gaps = report.gaps.len(),
            "pipeline done"
        );
        Outcome {
            demos: self.demos,
            report,
            space,
        }
    }
}

/// The steps shared by every kind of track: clean, drop fragments, smooth, cut, keep the motions at the
/// goal, differentiate.
fn demonstrations<const D: usize>(
    tracks: &[Input<'_, D>],
    settings: &Settings,
    shape: &Shape<'_>,
) -> Result<Made, PipelineError> {
    let origin_ns = shape.origin_ns;
    let segmentation = segmentation(shape.natural, settings);
    let minimum = MinSamples::of(&settings.smoothing);
    let clean = clean(tracks, settings, shape)?;
    let mut dropped = Vec::new();
    let pieces = drop_fragments(
        clean.pieces,
        segmentation,
        &minimum,
        origin_ns,
        shape.stored,
        &mut dropped,
    )?;
    let smoothed = cut::smooth(pieces, &settings.smoothing, minimum.needed, origin_ns);
    let cuts = cut::cut(
        &smoothed,
        segmentation,
        settings,
        &minimum,
        shape.stored,
        &mut dropped,
    )?;
    if cuts.is_empty() {
        return Err(PipelineError::NothingLeft(Dropped {
            segments: dropped,
            move_speed: settings.rest.move_speed,
            joint_space: shape.joint_space,
        }));
    }
    let goal = Goal::of(&smoothed, &cuts, segmentation, settings.goal_radius);
    if shape.joint_space && !settings.keep_all {
        goal.check_together(segmentation, settings.goal_radius, shape.stored)?;
    }
    let kept = keep_at_goal(&smoothed, cuts, &goal, settings, shape.stored, &mut dropped);
    let (demos, summaries) = differentiate(&smoothed, &kept, shape);
    dropped.sort_by(|a, b| {
        (a.episode, a.start_s)
            .partial_cmp(&(b.episode, b.start_s))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    Ok(Made {
        demos,
        summaries,
        segmentation,
        counts: clean.counts,
        gaps: clean.gaps,
        dropped,
        goal: shape.stored.coords(&goal.centre),
        spread: goal.spread,
    })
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
fn segmentation(natural: NaturalSegmentation, settings: &Settings) -> Segmentation {
    if !settings.windows.is_empty() {
        Segmentation::Windows
    } else {
        match natural {
            NaturalSegmentation::Continuous => Segmentation::RestToRest,
            NaturalSegmentation::OnePerEpisode => Segmentation::OnePerEpisode,
        }
    }
}

/// The chosen tracks with bad stamps refused and tracking loss cut out.
struct Clean<const D: usize> {
    counts: SampleCounts,
    gaps: Vec<Gap>,
    /// Stretches of continuous tracking, in recording order.
    pieces: Vec<Piece<D>>,
}

/// Validates each track's stamps and splits it at tracking loss; fails if nothing was tracked at all.
fn clean<const D: usize>(
    tracks: &[Input<'_, D>],
    settings: &Settings,
    shape: &Shape<'_>,
) -> Result<Clean<D>, PipelineError> {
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
    for track in tracks {
        let (samples, duplicates) = stamps::validate(&track.label, track.samples)?;
        let split = tracking::split(&samples, track.episode, &limits, shape.origin_ns);
        clean.counts.total += track.samples.len();
        clean.counts.duplicates += duplicates;
        clean.counts.untracked += split.untracked;
        clean.counts.outliers += split.outliers;
        clean.gaps.extend(split.gaps);
        clean.pieces.extend(split.pieces);
    }
    if clean.pieces.is_empty() {
        return Err(PipelineError::NothingTracked {
            track: shape.untracked_label.clone(),
            samples: clean.counts.total,
        });
    }
    Ok(clean)
}

/// Pieces too short to smooth: in a continuous recording they are fragments between gaps and are dropped
/// (unless nothing else is left); an episode that short is an error, since the user asked for it whole.
fn drop_fragments<const D: usize>(
    mut pieces: Vec<Piece<D>>,
    segmentation: Segmentation,
    minimum: &MinSamples,
    origin_ns: u64,
    stored: Stored,
    dropped: &mut Vec<DroppedSegment>,
) -> Result<Vec<Piece<D>>, PipelineError> {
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
                end: stored.coords(&p.positions[p.samples() - 1]),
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
struct Goal<const D: usize> {
    centre: SVector<f64, D>,
    /// The end point of each cut, and whether it is at the goal.
    ends: Vec<SVector<f64, D>>,
    at_goal: Vec<bool>,
    spread: Spread,
}

impl<const D: usize> Goal<D> {
    /// From rest to rest the goal is the dominant cluster of end points (a continuous recording also holds
    /// motions back to the start); windows and episodes are all taken to end at the goal.
    fn of(smoothed: &[Smoothed<D>], cuts: &[Cut], segmentation: Segmentation, radius: f64) -> Self {
        let ends: Vec<SVector<f64, D>> = cuts
            .iter()
            .map(|c| smoothed[c.piece].positions[c.range.end - 1])
            .collect();
        let (centre, at_goal) = if segmentation == Segmentation::RestToRest {
            goal::dominant_cluster(&ends, radius)
        } else {
            let all = vec![true; ends.len()];
            (goal::mean(&ends, &all), all)
        };
        let goal_ends: Vec<Point> = ends
            .iter()
            .zip(&at_goal)
            .filter(|(_, &g)| g)
            .map(|(e, _)| point::padded(e.as_slice()))
            .collect();
        let spread = Spread::of(&goal_ends, &point::padded(centre.as_slice()));
        Self {
            centre,
            ends,
            at_goal,
            spread,
        }
    }
}

impl<const D: usize> Goal<D> {
    /// The spread check of joint space: from rest to rest, a recording of at least three motions of which
    /// no two end together has no goal (a single reach and its return stroke are two motions); windows
    /// and episodes, all taken to end at the goal, must end within `radius` of their mean.
    fn check_together(
        &self,
        segmentation: Segmentation,
        radius: f64,
        stored: Stored,
    ) -> Result<(), PipelineError> {
        let list = |ends: &[SVector<f64, D>]| -> Vec<String> {
            let text = |e: &SVector<f64, D>| {
                let c: Vec<String> = stored.coords(e).iter().map(|x| format!("{x:.3}")).collect();
                c.join(" ")
            };
            ends.iter().map(text).collect()
        };
        let detail = if segmentation == Segmentation::RestToRest {
            let together = self.at_goal.iter().filter(|&&g| g).count();
            if together > 1 || self.ends.len() < 3 {
                return Ok(());
            }
            let closest = (self.ends.iter().enumerate())
                .flat_map(|(i, a)| self.ends[i + 1..].iter().map(move |b| (a - b).norm()))
                .fold(f64::INFINITY, f64::min);
            format!(
                "of the {} motions no two end within --goal-radius {radius} rad of each other (the closest two end {closest:.3} rad apart)",
                self.ends.len()
            )
        } else {
            if self.spread.max <= radius {
                return Ok(());
            }
            format!(
                "the {} demonstrations end up to {:.3} rad from their mean configuration, more than --goal-radius {radius} rad",
                self.ends.len(),
                self.spread.max
            )
        };
        Err(PipelineError::EndsApart {
            detail,
            ends: list(&self.ends),
        })
    }
}

/// A cut that becomes a demonstration, with its end point's distance to the goal.
struct Kept<const D: usize> {
    cut: Cut,
    end: SVector<f64, D>,
    distance: f64,
}

/// The cuts that end at the goal (all of them with `keep_all`); the others go to `dropped`.
fn keep_at_goal<const D: usize>(
    smoothed: &[Smoothed<D>],
    cuts: Vec<Cut>,
    goal: &Goal<D>,
    settings: &Settings,
    stored: Stored,
    dropped: &mut Vec<DroppedSegment>,
) -> Vec<Kept<D>> {
    let mut kept = Vec::new();
    for (cut, (&end, &reached)) in cuts.into_iter().zip(goal.ends.iter().zip(&goal.at_goal)) {
        let distance = (end - goal.centre).norm();
        if !reached && !settings.keep_all {
            let reason = DropReason::AwayFromGoal {
                distance,
                radius: settings.goal_radius,
            };
            dropped.push(smoothed[cut.piece].dropped(cut.range, reason, stored));
            continue;
        }
        kept.push(Kept { cut, end, distance });
    }
    kept
}

/// The demonstrations: each kept cut's smoothed positions and their velocities, with its summary.
fn differentiate<const D: usize>(
    smoothed: &[Smoothed<D>],
    kept: &[Kept<D>],
    shape: &Shape<'_>,
) -> (Vec<Demonstration>, Vec<DemoSummary>) {
    let mut demos = Vec::new();
    let mut summaries = Vec::new();
    for k in kept {
        let s = &smoothed[k.cut.piece];
        let range = k.cut.range.clone();
        let times = &s.times_s[range.clone()];
        let positions = &s.positions[range.clone()];
        // Differenced in the pipeline's own dimension, then padded: the numbers of 3-D data are those
        // of 3-D arithmetic.
        let velocities = derivative::central_differences(times, positions);
        let pad = |v: &[SVector<f64, D>]| -> Vec<Point> {
            v.iter().map(|x| point::padded(x.as_slice())).collect()
        };
        let demo = Demonstration {
            frame_id: shape.frame_id.to_string(),
            dim: shape.dim,
            stamps_ns: s.piece.stamps_ns[range].to_vec(),
            velocities: pad(&velocities),
            positions: pad(positions),
        };
        summaries.push(DemoSummary {
            index: demos.len(),
            episode: s.piece.episode,
            start_s: times[0],
            end_s: times[times.len() - 1],
            duration_s: demo.duration_s(),
            samples: demo.len(),
            start: shape.stored.coords(&positions[0]),
            end: shape.stored.coords(&k.end),
            distance_to_goal: k.distance,
        });
        demos.push(demo);
    }
    (demos, summaries)
}
