//! [`Report`]: what ingest's pipeline made of a recording — every demonstration, every segment it dropped
//! and why, every tracking gap, and the goal with the spread of the end points. It is printed as a table
//! by `cdsp-ingest`, emitted with `--json`, and stored in the `cdsp.ingest` record of demos.mcap (`summary`),
//! so it is defined here, below the stages, where every reader of a demos file finds it.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// What the pipeline made of one recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// The joint the demonstrations follow (canonical name).
    pub joint: String,
    /// The person they are of; `None` for single-person sources.
    pub user: Option<String>,
    /// How the user was chosen (given, the only one, or tracked longest among several).
    pub user_choice: UserChoice,
    /// The frame the positions are in.
    pub frame_id: String,
    /// 2 for planar data, 3 for positions (positions here carry a zero third coordinate when planar), the
    /// number of joints in joint space.
    pub dim: usize,
    /// Stamp of the recording's first sample, the zero of every `*_s` time here.
    pub recording_start_ns: u64,
    /// How the recording was cut.
    pub segmentation: Segmentation,
    /// What happened to the chosen tracks' samples.
    pub samples: SampleCounts,
    /// Every demonstration, in output order.
    pub demos: Vec<DemoSummary>,
    /// Every segment that became no demonstration, and why.
    pub dropped: Vec<DroppedSegment>,
    /// Every place tracking was cut.
    pub gaps: Vec<Gap>,
    /// Mean end point of the demonstrations at the goal (the dominant cluster for rest-to-rest
    /// segmentation, every demonstration otherwise). Every point of the report is stored as 3 numbers for
    /// Cartesian data (planar data with a zero third) and as one number per joint in joint space.
    pub goal: Vec<f64>,
    /// How far the end points that define the goal lie from it.
    pub spread: Spread,
}

/// How the person learnt from was chosen. Stored as the sentence [`fmt::Display`] writes (`"given"`,
/// `"the only user"`, `"tracked longest of 2 users (tracked samples 1: 610, 2: 45)"`,
/// `"single-person source"`), which is how files have always stored it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UserChoice {
    /// Asked for (`--user`).
    Given,
    /// The recording's only user.
    OnlyUser,
    /// Of several users, the one whose joint is tracked in the most samples.
    TrackedLongest {
        /// Every user of the joint with its tracked samples, in name order.
        users: Vec<TrackedUser>,
    },
    /// The source has no notion of users (LASA, single-body exports).
    SinglePersonSource,
}

/// One user among several, with how many samples of the chosen joint are tracked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrackedUser {
    /// The user's name (the tracker's number or body id).
    pub user: String,
    /// Tracked samples of the chosen joint.
    pub tracked: usize,
}

const TRACKED_LONGEST: &str = "tracked longest of ";

impl fmt::Display for UserChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Given => f.write_str("given"),
            Self::OnlyUser => f.write_str("the only user"),
            Self::SinglePersonSource => f.write_str("single-person source"),
            Self::TrackedLongest { users } => {
                let listing: Vec<String> = users
                    .iter()
                    .map(|u| format!("{}: {}", u.user, u.tracked))
                    .collect();
                write!(
                    f,
                    "{TRACKED_LONGEST}{} users (tracked samples {})",
                    users.len(),
                    listing.join(", ")
                )
            }
        }
    }
}

impl FromStr for UserChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("{s:?} is not a way a user is chosen");
        match s {
            "given" => return Ok(Self::Given),
            "the only user" => return Ok(Self::OnlyUser),
            "single-person source" => return Ok(Self::SinglePersonSource),
            _ => {}
        }
        let rest = s.strip_prefix(TRACKED_LONGEST).ok_or_else(bad)?;
        let (count, listing) = rest
            .split_once(" users (tracked samples ")
            .ok_or_else(bad)?;
        let listing = listing.strip_suffix(')').ok_or_else(bad)?;
        let users = listing
            .split(", ")
            .map(|entry| {
                let (user, tracked) = entry.rsplit_once(": ")?;
                let tracked = tracked.parse().ok()?;
                Some(TrackedUser {
                    user: user.to_string(),
                    tracked,
                })
            })
            .collect::<Option<Vec<_>>>()
            .ok_or_else(bad)?;
        if count.parse::<usize>().ok() != Some(users.len()) {
            return Err(bad());
        }
        Ok(Self::TrackedLongest { users })
    }
}

impl Serialize for UserChoice {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for UserChoice {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// How the recording was cut into demonstrations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Segmentation {
    /// Continuous recordings: from rest to rest by speed.
    RestToRest,
    /// Explicit `--segment` windows.
    Windows,
    /// One demonstration per episode (LASA).
    OnePerEpisode,
}

impl fmt::Display for Segmentation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::RestToRest => "rest-to-rest",
            Self::Windows => "windows",
            Self::OnePerEpisode => "one-per-episode",
        })
    }
}

/// Sample bookkeeping of the chosen tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SampleCounts {
    /// Every sample of the chosen tracks.
    pub total: usize,
    /// Reported as not tracked, NaN, or exactly zero.
    pub untracked: usize,
    /// Identical repeated samples dropped.
    pub duplicates: usize,
    /// Isolated jumps faster than the speed limit, dropped.
    pub outliers: usize,
}

/// One demonstration the pipeline produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoSummary {
    /// Its position among the demonstrations, from 0.
    pub index: usize,
    /// The episode it was cut from (0 for single-episode recordings).
    pub episode: usize,
    /// Time of its first sample, seconds since the recording's first sample.
    pub start_s: f64,
    /// Time of its last sample, likewise.
    pub end_s: f64,
    /// `end_s - start_s`, from the stamps.
    pub duration_s: f64,
    /// How many samples it has.
    pub samples: usize,
    /// Its first (smoothed) position, in the recording's units.
    pub start: Vec<f64>,
    /// Its end point.
    pub end: Vec<f64>,
    /// Distance of the end point to [`Report::goal`].
    pub distance_to_goal: f64,
}

/// A segment that yielded no demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DroppedSegment {
    /// The episode it is in.
    pub episode: usize,
    /// Time of its first sample, seconds since the recording's first sample.
    pub start_s: f64,
    /// Time of its last sample, likewise.
    pub end_s: f64,
    /// How many samples it has.
    pub samples: usize,
    /// Its last position.
    pub end: Vec<f64>,
    /// Why it was dropped.
    pub reason: DropReason,
}

/// Why a segment yielded no demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DropReason {
    /// A stretch of tracking between gaps too short to smooth and differentiate.
    Fragment {
        /// The fewest samples the smoothing needs.
        needed: usize,
    },
    /// A motion shorter than the minimum duration (a twitch, not a reach).
    TooBrief {
        /// The minimum duration, seconds.
        min_duration_s: f64,
    },
    /// Tracking begins (recording start or after a gap) while the hand is already moving.
    StartsInMotion,
    /// Tracking ends (recording end or a gap) before the hand comes to rest.
    EndsInMotion,
    /// Ends away from the common goal: typically the stroke back to the next start.
    AwayFromGoal {
        /// Distance of its end point to the goal.
        distance: f64,
        /// The goal radius it is outside of.
        radius: f64,
    },
}

impl DropReason {
    /// What segments dropped for this reason have in common, for counting them ("12 tracking fragments
    /// shorter than 9 samples").
    pub fn label(&self) -> String {
        match self {
            Self::Fragment { needed } => {
                format!("tracking fragments shorter than {needed} samples")
            }
            Self::TooBrief { min_duration_s } => format!("motions shorter than {min_duration_s} s"),
            Self::StartsInMotion => "already moving when tracking starts".into(),
            Self::EndsInMotion => "still moving when tracking ends".into(),
            Self::AwayFromGoal { radius, .. } => {
                format!("ending farther than {radius} from the goal")
            }
        }
    }
}

impl fmt::Display for DropReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Fragment { needed } => {
                write!(f, "tracking fragment shorter than {needed} samples")
            }
            Self::TooBrief { min_duration_s } => {
                write!(f, "motion shorter than {min_duration_s} s")
            }
            Self::StartsInMotion => write!(f, "already moving when tracking starts"),
            Self::EndsInMotion => write!(f, "still moving when tracking ends"),
            Self::AwayFromGoal { distance, radius } => {
                write!(f, "ends {distance:.3} from the goal (radius {radius})")
            }
        }
    }
}

/// Every segment of a recording that yielded no demonstration. A long recording can be cut into tens of
/// thousands of tracking fragments, so it is shown summarised: the count per reason and the first few
/// (all of them are in the list, which `cdsp-ingest --json` prints).
/// A place where tracking was cut: the samples on either side go to different pieces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// The episode it is in.
    pub episode: usize,
    /// Time of the last sample before the gap.
    pub start_s: f64,
    /// Time of the first sample after it.
    pub end_s: f64,
    /// Why tracking was cut there.
    pub cause: GapCause,
}

/// Why tracking was cut.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GapCause {
    /// Longer than the gap limit without a tracked sample (`untracked_samples` reported as lost).
    TimeGap {
        /// Samples in the gap the source reported as not tracked.
        untracked_samples: usize,
    },
    /// The joint moved faster than the speed limit and did not come back: the tracker jumped.
    Jump {
        /// The speed of the jump, recording units per second.
        speed: f64,
    },
}

impl fmt::Display for GapCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TimeGap { untracked_samples } => {
                write!(f, "no tracking ({untracked_samples} untracked samples)")
            }
            Self::Jump { speed } => write!(f, "jump at {speed:.1} units/s"),
        }
    }
}

/// Distances of the end points that define the goal to their mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// How many end points.
    pub count: usize,
    /// The largest distance (0 without points).
    pub max: f64,
    /// The root mean square distance (0 without points).
    pub rms: f64,
}

impl Spread {
    /// The spread of `points` around `goal`.
    pub fn of(points: &[crate::Point], goal: &crate::Point) -> Self {
        let d: Vec<f64> = points.iter().map(|p| (p - goal).norm()).collect();
        let max = d.iter().copied().fold(0.0, f64::max);
        let rms = if d.is_empty() {
            0.0
        } else {
            (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
        };
        Self {
            count: d.len(),
            max,
            rms,
        }
    }
}

fn xyz(p: &[f64], dim: usize) -> String {
    p.iter()
        .take(dim)
        .map(|c| format!("{c:8.3}"))
        .collect::<Vec<_>>()
        .join(" ")
}

impl fmt::Display for Report {
    /// The human-readable table `cdsp-ingest` prints.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let user = self.user.as_deref().unwrap_or("-");
        writeln!(
            f,
            "joint {} of user {user} ({}) in frame {}, {} segmentation",
            self.joint, self.user_choice, self.frame_id, self.segmentation
        )?;
        let c = &self.samples;
        writeln!(
            f,
            "samples: {} total, {} untracked, {} duplicates dropped, {} outliers dropped",
            c.total, c.untracked, c.duplicates, c.outliers
        )?;
        // A column of points is 9 characters a coordinate, and at least the 27 of a position.
        let w = 27.max(9 * self.dim);
        writeln!(
            f,
            "{:>3} {:>3} {:>8} {:>8} {:>7} {:>6}  {:<w$}  {:<w$}  {:>8}",
            "#", "ep", "start_s", "end_s", "dur_s", "n", "start", "end", "to_goal"
        )?;
        for d in &self.demos {
            writeln!(
                f,
                "{:>3} {:>3} {:>8.3} {:>8.3} {:>7.3} {:>6}  {:<w$}  {:<w$}  {:>8.3}",
                d.index,
                d.episode,
                d.start_s,
                d.end_s,
                d.duration_s,
                d.samples,
                xyz(&d.start, self.dim),
                xyz(&d.end, self.dim),
                d.distance_to_goal
            )?;
        }
        writeln!(
            f,
            "goal {} ; end-point spread over {} demos: max {:.4}, rms {:.4}",
            xyz(&self.goal, self.dim),
            self.spread.count,
            self.spread.max,
            self.spread.rms
        )?;
        for d in &self.dropped {
            writeln!(
                f,
                "dropped {:.3}-{:.3} s (episode {}, {} samples, ends at {}): {}",
                d.start_s,
                d.end_s,
                d.episode,
                d.samples,
                xyz(&d.end, self.dim),
                d.reason
            )?;
        }
        for g in &self.gaps {
            writeln!(
                f,
                "gap {:.3}-{:.3} s (episode {}): {}",
                g.start_s, g.end_s, g.episode, g.cause
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_choices_are_stored_as_their_sentences_and_read_back() {
        let several = UserChoice::TrackedLongest {
            users: vec![
                TrackedUser {
                    user: "1".into(),
                    tracked: 610,
                },
                TrackedUser {
                    user: "2".into(),
                    tracked: 45,
                },
            ],
        };
        for (choice, text) in [
            (UserChoice::Given, "given"),
            (UserChoice::OnlyUser, "the only user"),
            (UserChoice::SinglePersonSource, "single-person source"),
            (
                several,
                "tracked longest of 2 users (tracked samples 1: 610, 2: 45)",
            ),
        ] {
            let json = serde_json::to_string(&choice).unwrap();
            assert_eq!(json, format!("{text:?}"));
            assert_eq!(serde_json::from_str::<UserChoice>(&json).unwrap(), choice);
        }
        for bad in [
            "chosen",
            "tracked longest of 3 users (tracked samples 1: 610, 2: 45)",
            "tracked longest of 1 users (tracked samples 1: x)",
        ] {
            assert!(bad.parse::<UserChoice>().is_err(), "{bad}");
        }
    }
}
