//! `cdsp-ingest --list`: what a recording holds (format, topics, frames, people, joints, and per track its
//! samples, how many are tracked and when), as text or as the JSON object of `--list --json`. A bag is
//! listed from [`TrackSummary`]s gathered as it is read, not from its samples.

use crate::pipeline::{tracking, Settings};
use crate::recording::{Recording, SampleStore, TrackSample};
use serde::Serialize;
use std::fmt;
use std::path::Path;

/// One track of the listing.
#[derive(Debug, Clone, Serialize)]
pub struct TrackLine {
    /// The joint (canonical name).
    pub joint: String,
    /// The person; `None` for single-person sources.
    pub user: Option<String>,
    /// The episode (0 in single-episode files).
    pub episode: usize,
    /// The frame its positions are in.
    pub frame: String,
    /// All its samples.
    pub samples: usize,
    /// The samples that are tracked, by the rule the pipeline's defaults for this dimension apply.
    pub tracked: usize,
    /// Its first sample's stamp, seconds since the recording's first sample.
    pub start_s: f64,
    /// Its last sample's stamp, likewise.
    pub end_s: f64,
}

/// A type and message count per topic.
#[derive(Debug, Clone, Serialize)]
pub struct TopicLine {
    #[serde(rename = "type")]
    /// The message type (JSON key `type`).
    pub type_name: String,
    /// How many messages.
    pub messages: u64,
    /// A `sensor_msgs/JointState` topic's joint names, in the order first seen (absent for other topics).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<String>,
}

/// The listing of one recording.
#[derive(Debug, Clone, Serialize)]
pub struct Listing {
    /// The path as given.
    pub input: String,
    /// The detected format.
    pub format: formats::Format,
    /// 2 for planar data, else 3.
    pub dim: usize,
    /// From the first sample to the last of any track, seconds.
    pub duration_s: f64,
    /// Every topic (or table/section) by name.
    pub topics: std::collections::BTreeMap<String, TopicLine>,
    /// The distinct frames of the tracks, sorted.
    pub frames: Vec<String>,
    /// The distinct people, sorted.
    pub users: Vec<String>,
    /// The distinct joints, sorted.
    pub joints: Vec<String>,
    /// Every track, in recording order.
    pub tracks: Vec<TrackLine>,
}

impl Listing {
    /// The listing of `recording`, read from `path`; times are seconds from its first sample.
    pub fn of(path: &Path, recording: &Recording<TrackSummary>) -> Listing {
        let zero_is_untracked = Settings::defaults_for(recording.dim).zero_is_untracked;
        let tracks = &recording.tracks;
        let origin = tracks
            .iter()
            .filter_map(|t| t.samples.min_ns)
            .min()
            .unwrap_or(0);
        let end = tracks.iter().filter_map(|t| t.samples.max_ns).max();
        let secs = |ns: Option<u64>| ns.unwrap_or(0).saturating_sub(origin) as f64 * 1e-9;
        let mut frames: Vec<String> = tracks.iter().map(|t| t.frame_id.clone()).collect();
        frames.sort();
        frames.dedup();
        let tracks = (tracks.iter())
            .map(|t| TrackLine {
                joint: t.joint.clone(),
                user: t.user.clone(),
                episode: t.episode,
                frame: t.frame_id.clone(),
                samples: t.samples.samples,
                tracked: t.samples.tracked(zero_is_untracked),
                start_s: secs(t.samples.first_ns),
                end_s: secs(t.samples.last_ns),
            })
            .collect();
        let topics = (recording.topics.iter())
            .map(|(k, v)| {
                let line = TopicLine {
                    type_name: v.type_name.clone(),
                    messages: v.messages,
                    joints: v.joints.clone(),
                };
                (k.clone(), line)
            })
            .collect();
        Listing {
            input: path.display().to_string(),
            format: recording.format,
            dim: recording.dim,
            duration_s: secs(end),
            topics,
            frames,
            users: recording.users().into_iter().map(String::from).collect(),
            joints: recording.joints().into_iter().map(String::from).collect(),
            tracks,
        }
    }
}

/// What the listing shows of one track's samples, gathered as they are read ([`SampleStore`]): a
/// bag's tracks hold millions of samples, which `--list` need not keep.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TrackSummary {
    /// How many samples.
    pub samples: usize,
    /// The stamp of the first sample (in file order).
    pub first_ns: Option<u64>,
    /// The stamp of the last sample.
    pub last_ns: Option<u64>,
    /// The earliest stamp.
    pub min_ns: Option<u64>,
    /// The latest stamp.
    pub max_ns: Option<u64>,
    /// Samples with a finite position other than zero.
    pub nonzero: usize,
    /// Samples at exactly zero (tracked or not, by [`Settings::zero_is_untracked`]).
    pub zero: usize,
}

impl TrackSummary {
    /// How many samples are tracked, by the rule of [`tracking::tracked`].
    pub fn tracked(&self, zero_is_untracked: bool) -> usize {
        self.nonzero + if zero_is_untracked { 0 } else { self.zero }
    }
}

impl SampleStore for TrackSummary {
    fn push(&mut self, s: TrackSample) {
        self.extend_from_slice(&[s]);
    }

    fn extend_from_slice(&mut self, samples: &[TrackSample]) {
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            return;
        };
        self.samples += samples.len();
        self.first_ns.get_or_insert(first.stamp_ns);
        self.last_ns = Some(last.stamp_ns);
        let (mut min, mut max) = (self.min_ns.unwrap_or(u64::MAX), self.max_ns.unwrap_or(0));
        for s in samples {
            (min, max) = (min.min(s.stamp_ns), max.max(s.stamp_ns));
            if tracking::tracked(s, true).is_some() {
                self.nonzero += 1;
            } else if tracking::tracked(s, false).is_some() {
                self.zero += 1;
            }
        }
        (self.min_ns, self.max_ns) = (Some(min), Some(max));
    }

    fn keep_earliest(&mut self, sample: TrackSample) {
        if self.first_ns.is_none_or(|first| sample.stamp_ns < first) {
            *self = TrackSummary::default();
            self.push(sample);
        }
    }

    fn reserve_for_the_rest(&mut self, _done: f64) {}

    fn of_samples(samples: Vec<TrackSample>) -> Self {
        let mut summary = TrackSummary::default();
        summary.extend_from_slice(&samples);
        summary
    }
}

impl fmt::Display for Listing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (format, dim, duration) = (self.format, self.dim, self.duration_s);
        if self.tracks.is_empty() {
            // A robot's bag of joint states only: no skeleton or point track to describe.
            writeln!(f, "{}: {format}, no skeleton or point tracks", self.input)?;
            self.fmt_topics(f)?;
            return write!(
                f,
                "ingest a JointState topic with --joint-state TOPIC and --arm left|right (Baxter) or --joints a,b,..."
            );
        }
        writeln!(f, "{}: {format} ({dim}-D), {duration:.3} s", self.input)?;
        self.fmt_topics(f)?;
        writeln!(f, "frames: {}", self.frames.join(", "))?;
        let users = if self.users.is_empty() {
            "-".to_string()
        } else {
            self.users.join(", ")
        };
        writeln!(f, "users: {users}")?;
        writeln!(f, "joints: {}", self.joints.join(", "))?;
        write!(
            f,
            "{:<16} {:>6} {:>4} {:>8} {:>8} {:>9} {:>9}  frame",
            "joint", "user", "ep", "samples", "tracked", "start_s", "end_s"
        )?;
        for t in &self.tracks {
            write!(
                f,
                "\n{:<16} {:>6} {:>4} {:>8} {:>8} {:>9.3} {:>9.3}  {}",
                t.joint,
                t.user.as_deref().unwrap_or("-"),
                t.episode,
                t.samples,
                t.tracked,
                t.start_s,
                t.end_s,
                t.frame
            )?;
        }
        Ok(())
    }
}

impl Listing {
    fn fmt_topics(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "topics:")?;
        for (name, info) in &self.topics {
            let (kind, n) = (&info.type_name, info.messages);
            writeln!(f, "  {name:<40} {kind:<40} {n:>8} messages")?;
            if !info.joints.is_empty() {
                writeln!(f, "    joints: {}", info.joints.join(", "))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn sample(stamp_ns: u64, position: Option<[f64; 3]>) -> TrackSample {
        TrackSample {
            stamp_ns,
            position: position.map(Vector3::from),
        }
    }

    /// Stamps that go back and repeat; lost, zero, NaN and tracked positions.
    fn samples() -> Vec<TrackSample> {
        vec![
            sample(50, Some([0.1, 0.2, 0.3])),
            sample(20, None),
            sample(70, Some([0.0; 3])),
            sample(70, Some([f64::NAN, 0.0, 1.0])),
            sample(10, Some([1.0, 0.0, 0.0])),
            sample(60, Some([0.0; 3])),
            sample(40, Some([0.5, 0.5, 0.5])),
        ]
    }

    #[test]
    fn a_summary_counts_what_the_samples_hold() {
        let s = TrackSummary::of_samples(samples());
        assert_eq!(s.samples, 7);
        assert_eq!((s.first_ns, s.last_ns), (Some(50), Some(40)));
        assert_eq!((s.min_ns, s.max_ns), (Some(10), Some(70)));
        for zero_is_untracked in [false, true] {
            let by_rule = (samples().iter())
                .filter(|s| tracking::tracked(s, zero_is_untracked).is_some())
                .count();
            assert_eq!(s.tracked(zero_is_untracked), by_rule);
        }
        assert_eq!((s.tracked(true), s.tracked(false)), (3, 5));
        assert_eq!(
            TrackSummary::of_samples(Vec::new()),
            TrackSummary::default()
        );
    }

    #[test]
    fn a_summary_does_not_depend_on_how_the_samples_arrive() {
        let whole = TrackSummary::of_samples(samples());
        for piece in 1..=7 {
            let mut pieces = TrackSummary::default();
            samples()
                .chunks(piece)
                .for_each(|c| pieces.extend_from_slice(c));
            pieces.extend_from_slice(&[]);
            assert_eq!(pieces, whole, "pieces of {piece}");
        }
        let mut one_by_one = TrackSummary::default();
        samples().into_iter().for_each(|s| one_by_one.push(s));
        assert_eq!(one_by_one, whole);
    }

    #[test]
    fn keeping_the_earliest_sample_summarises_as_the_samples_do() {
        let (mut kept, mut summary) = (Vec::new(), TrackSummary::default());
        for s in samples() {
            kept.keep_earliest(s);
            summary.keep_earliest(s);
            assert_eq!(summary, TrackSummary::of_samples(kept.clone()));
        }
        assert_eq!(kept, [sample(10, Some([1.0, 0.0, 0.0]))]);
    }
}
