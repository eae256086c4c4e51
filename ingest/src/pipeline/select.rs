//! Choosing the tracks to learn from: one joint of one person.
//!
//! The joint defaults to [`DEFAULT_JOINT`], or to the only joint of a single-joint recording (LASA's
//! `pen`); the default never guesses between several other joints.
//!
//! The user defaults to the only one in the recording; with several, to the one whose chosen joint has
//! the most tracked samples (ties to the lowest user name), and the report says so — Kinect trackers
//! assign new user numbers to passers-by, who are rarely the demonstrator.

use super::report::{TrackedUser, UserChoice};
use super::tracking::tracked;
use super::PipelineError;
use crate::{Recording, Track};

/// The tracks chosen to learn from.
#[derive(Debug)]
pub struct Selection<'a> {
    /// The chosen joint (canonical name).
    pub joint: String,
    /// The chosen joint's tracks (one per episode), in recording order.
    pub tracks: Vec<&'a Track>,
    /// The chosen person; `None` for single-person sources.
    pub user: Option<String>,
    /// How the user was chosen, for the report.
    pub how: UserChoice,
}

/// The joint learnt from when none is named: reaching is demonstrated with the right hand.
pub const DEFAULT_JOINT: &str = "right_hand";

/// Chooses the joint and the user (module rules); fails when the recording has no tracks or the
/// joint (asked for or the default) or the user asked for is not in it. `zero_is_untracked` as in [`super::tracking::Limits`], for counting tracked samples.
pub fn select<'a>(
    recording: &'a Recording,
    joint: Option<&str>,
    user: Option<&str>,
    zero_is_untracked: bool,
) -> Result<Selection<'a>, PipelineError> {
    if recording.tracks.is_empty() {
        return Err(PipelineError::NoTracks);
    }
    let joints = recording.joints();
    let joint = match (joint, joints.as_slice()) {
        (Some(j), _) => j,
        (None, [only]) => only,
        (None, _) => DEFAULT_JOINT,
    };
    let of_joint: Vec<&Track> = recording
        .tracks
        .iter()
        .filter(|t| t.joint == joint)
        .collect();
    if of_joint.is_empty() {
        return Err(PipelineError::NoSuchJoint {
            joint: joint.into(),
            available: recording.joints().into_iter().map(String::from).collect(),
        });
    }
    let mut users: Vec<&str> = of_joint.iter().filter_map(|t| t.user.as_deref()).collect();
    users.sort();
    users.dedup();
    let (user, how) = match user {
        Some(u) => {
            if !users.contains(&u) {
                return Err(PipelineError::NoSuchUser {
                    user: u.into(),
                    joint: joint.into(),
                    available: users.into_iter().map(String::from).collect(),
                });
            }
            (Some(u.to_string()), UserChoice::Given)
        }
        None => match users.as_slice() {
            [] => (None, UserChoice::SinglePersonSource),
            [only] => (Some(only.to_string()), UserChoice::OnlyUser),
            many => {
                let tracked_samples = |u: &str| -> usize {
                    of_joint
                        .iter()
                        .filter(|t| t.user.as_deref() == Some(u))
                        .map(|t| {
                            t.samples
                                .iter()
                                .filter(|s| tracked(s, zero_is_untracked).is_some())
                                .count()
                        })
                        .sum()
                };
                let counts: Vec<(&str, usize)> =
                    many.iter().map(|&u| (u, tracked_samples(u))).collect();
                // max_by_key keeps the last maximum; iterate reversed so ties go to the lowest name.
                let best = counts
                    .iter()
                    .rev()
                    .max_by_key(|(_, n)| *n)
                    .map(|(u, _)| *u)
                    .unwrap_or(many[0]);
                let users = counts
                    .iter()
                    .map(|&(user, tracked)| TrackedUser {
                        user: user.to_string(),
                        tracked,
                    })
                    .collect();
                (Some(best.to_string()), UserChoice::TrackedLongest { users })
            }
        },
    };
    let tracks = of_joint
        .into_iter()
        .filter(|t| user.is_none() || t.user == user)
        .collect();
    Ok(Selection {
        joint: joint.to_string(),
        tracks,
        user,
        how,
    })
}

/// A name for a track in messages: `right_hand of user 1, episode 2`.
pub fn label(track: &Track, episodes: usize) -> String {
    let mut s = track.joint.clone();
    if let Some(u) = &track.user {
        s += &format!(" of user {u}");
    }
    if episodes > 1 {
        s += &format!(", episode {}", track.episode);
    }
    s
}
