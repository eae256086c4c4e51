//! Everything that makes the pipeline refuse a recording, each naming what was wrong and where.

use super::report::Dropped;
use thiserror::Error;

/// Why the pipeline refused a recording.
#[derive(Debug, Error, PartialEq)]
pub enum PipelineError {
    /// The recording has no joint tracks at all.
    #[error("the recording holds no joint tracks (no skeleton data was found)")]
    NoTracks,
    /// The joint asked for (`--joint`, else [`crate::pipeline::select::DEFAULT_JOINT`]) is not in the
    /// recording.
    #[error("no joint {joint:?} in the recording; joints that exist: {}", .available.join(", "))]
    NoSuchJoint {
        /// The joint asked for (canonical name).
        joint: String,
        /// The joints the recording has.
        available: Vec<String>,
    },
    /// A joint chosen by name (`--joints`, `--arm`) is in no message of the joint-state topic.
    #[error("no joint {joint:?} on {topic}; joints there: {}", list_or_none(.available))]
    NoSuchJointState {
        /// The joint asked for.
        joint: String,
        /// The topic read.
        topic: String,
        /// Every joint name the topic's messages carry, in the order first seen.
        available: Vec<String>,
    },
    /// A joint is chosen twice.
    #[error("joint {joint:?} is chosen twice; each joint is one coordinate of the state")]
    RepeatedJoint {
        /// The joint.
        joint: String,
    },
    /// Fewer than 2 or more than [`formats::MAX_DIM`] joints are chosen.
    #[error(
        "{count} joints chosen; a joint-space state has 2 to {} joints",
        formats::MAX_DIM
    )]
    JointCount {
        /// How many were chosen.
        count: usize,
    },
    /// The user asked for (`--user`) has no track of the chosen joint.
    #[error("no user {user:?} with joint {joint:?}; users that exist: {}", list_or_none(.available))]
    NoSuchUser {
        /// The user asked for.
        user: String,
        /// The chosen joint.
        joint: String,
        /// The users that have that joint.
        available: Vec<String>,
    },
    /// The chosen tracks are in more than one frame, so their positions cannot form one demonstration set.
    #[error("{track}: tracks of the chosen joint are in different frames ({})", .frames.join(", "))]
    MixedFrames {
        /// The first chosen track, for the message.
        track: String,
        /// The frames the tracks are in.
        frames: Vec<String>,
    },
    /// A track's stamps decrease: the source is out of order (sources do not sort).
    #[error("{track}: time stamps go backwards at sample {index}: {} s follows {} s; the source is out of order", secs(*.stamp_ns), secs(*.previous_ns))]
    BackwardsStamp {
        /// The track.
        track: String,
        /// The sample whose stamp is earlier than the one before.
        index: usize,
        /// That sample's stamp, nanoseconds.
        stamp_ns: u64,
        /// The stamp before it, nanoseconds.
        previous_ns: u64,
    },
    /// Two consecutive samples have the same stamp but different positions (identical duplicates are
    /// dropped instead).
    #[error("{track}: samples {} and {index} share the time stamp {} s but differ in position (duplicate stamps)", .index - 1, secs(*.stamp_ns))]
    ConflictingDuplicate {
        /// The track.
        track: String,
        /// The second of the two samples.
        index: usize,
        /// The shared stamp, nanoseconds.
        stamp_ns: u64,
    },
    /// A chosen track has samples but none of them is tracked.
    #[error("{track}: none of its {samples} samples is tracked (all missing, NaN or zero)")]
    NothingTracked {
        /// The track.
        track: String,
        /// How many samples it has.
        samples: usize,
    },
    /// A window or episode has fewer samples than the smoothing needs.
    #[error("{what} has {samples} samples, fewer than the {needed} that smoothing and differentiation need (smoothing window {window}); use a shorter --smooth window or a longer segment")]
    TooShort {
        /// What is too short (a segment window, an episode, ...).
        what: String,
        /// The samples it has.
        samples: usize,
        /// The fewest the smoothing needs.
        needed: usize,
        /// The smoothing, as `--smooth` spells it.
        window: String,
    },
    /// A segment window (`--segment`) covers no tracked sample.
    #[error("segment window {window} holds no tracked samples; tracked intervals (s): {}", list_or_none(.tracked))]
    EmptyWindow {
        /// The window.
        window: String,
        /// The tracked intervals, in seconds, to choose from.
        tracked: Vec<String>,
    },
    /// A segment window spans a tracking gap, so it would join two separately tracked pieces.
    #[error("segment window {window} crosses a tracking gap at {gap}; choose windows inside continuous tracking: {}", .tracked.join(", "))]
    WindowCrossesGap {
        /// The window.
        window: String,
        /// The first gap inside it, in seconds.
        gap: String,
        /// The tracked intervals, in seconds, to choose from.
        tracked: Vec<String>,
    },
    /// Joint-space motions that end in different configurations: from rest to rest no two of at least three
    /// motions end within the goal radius of each other, or the windows' demonstrations end farther than
    /// it from their mean.
    #[error("the demonstrations end in different configurations: {detail}; end points (rad): {}; a model reaches one goal configuration, so record reaches that end together (or raise --goal-radius)", .ends.join("; "))]
    EndsApart {
        /// How they are apart.
        detail: String,
        /// The end points, each as its coordinates.
        ends: Vec<String>,
    },
    /// No demonstration is left: every segment was dropped (fragments, twitches, away from the goal, ...)
    /// or the joint never moved; the summary says which.
    #[error("no demonstration left after filtering: {0}")]
    NothingLeft(Dropped),
}

/// A stamp as seconds with all nine decimals, readable and exact.
fn secs(ns: u64) -> String {
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

fn list_or_none(v: &[String]) -> String {
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}
