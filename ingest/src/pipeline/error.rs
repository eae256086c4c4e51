//! Everything that makes the pipeline refuse a recording, each naming what was wrong and where.

use super::report::Dropped;
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum PipelineError {
    #[error("the recording holds no joint tracks (no skeleton data was found)")]
    NoTracks,
    #[error("no joint {joint:?} in the recording; joints that exist: {}", .available.join(", "))]
    NoSuchJoint {
        joint: String,
        available: Vec<String>,
    },
    #[error("no user {user:?} with joint {joint:?}; users that exist: {}", list_or_none(.available))]
    NoSuchUser {
        user: String,
        joint: String,
        available: Vec<String>,
    },
    #[error("{track}: tracks of the chosen joint are in different frames ({})", .frames.join(", "))]
    MixedFrames { track: String, frames: Vec<String> },
    #[error("{track}: time stamps go backwards at sample {index}: {} s follows {} s; the source is out of order", secs(*.stamp_ns), secs(*.previous_ns))]
    BackwardsStamp {
        track: String,
        index: usize,
        stamp_ns: u64,
        previous_ns: u64,
    },
    #[error("{track}: samples {} and {index} share the time stamp {} s but differ in position (duplicate stamps)", .index - 1, secs(*.stamp_ns))]
    ConflictingDuplicate {
        track: String,
        index: usize,
        stamp_ns: u64,
    },
    #[error("{track}: none of its {samples} samples is tracked (all missing, NaN or zero)")]
    NothingTracked { track: String, samples: usize },
    #[error("{what} has {samples} samples, fewer than the {needed} that smoothing and differentiation need (smoothing window {window}); use a shorter --smooth window or a longer segment")]
    TooShort {
        what: String,
        samples: usize,
        needed: usize,
        window: String,
    },
    #[error("segment window {window} holds no tracked samples; tracked intervals (s): {}", list_or_none(.tracked))]
    EmptyWindow {
        window: String,
        tracked: Vec<String>,
    },
    #[error("segment window {window} crosses a tracking gap at {gap}; choose windows inside continuous tracking: {}", .tracked.join(", "))]
    WindowCrossesGap {
        window: String,
        gap: String,
        tracked: Vec<String>,
    },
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
