//! `cdsp-ingest --list`: what a recording holds (format, topics, frames, people, joints, and per track its
//! samples, how many are tracked and when), as text or as the JSON object of `--list --json`.

use crate::pipeline::{tracking, Settings};
use crate::recording::{Recording, TrackSample};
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
    pub fn of(path: &Path, recording: &Recording) -> Listing {
        let zero_is_untracked = Settings::defaults_for(recording.dim).zero_is_untracked;
        // One pass over each track's samples: a bag's tracks hold millions of them.
        let spans: Vec<TrackSpan> = (recording.tracks.iter())
            .map(|t| TrackSpan::of(&t.samples, zero_is_untracked))
            .collect();
        let origin = spans.iter().filter_map(|s| s.min_ns).min().unwrap_or(0);
        let end = spans.iter().filter_map(|s| s.max_ns).max().unwrap_or(0);
        let secs = |ns: u64| ns.saturating_sub(origin) as f64 * 1e-9;
        let mut frames: Vec<String> = recording
            .tracks
            .iter()
            .map(|t| t.frame_id.clone())
            .collect();
        frames.sort();
        frames.dedup();
        let tracks = (recording.tracks.iter().zip(&spans))
            .map(|(t, span)| TrackLine {
                joint: t.joint.clone(),
                user: t.user.clone(),
                episode: t.episode,
                frame: t.frame_id.clone(),
                samples: t.samples.len(),
                tracked: span.tracked,
                start_s: secs(t.samples.first().map_or(0, |s| s.stamp_ns)),
                end_s: secs(t.samples.last().map_or(0, |s| s.stamp_ns)),
            })
            .collect();
        let topics = (recording.topics.iter())
            .map(|(k, v)| {
                let line = TopicLine {
                    type_name: v.type_name.clone(),
                    messages: v.messages,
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

/// What the listing needs of one track's samples.
struct TrackSpan {
    min_ns: Option<u64>,
    max_ns: Option<u64>,
    tracked: usize,
}

impl TrackSpan {
    fn of(samples: &[TrackSample], zero_is_untracked: bool) -> Self {
        let mut span = TrackSpan {
            min_ns: None,
            max_ns: None,
            tracked: 0,
        };
        for s in samples {
            span.min_ns = Some(span.min_ns.map_or(s.stamp_ns, |m| m.min(s.stamp_ns)));
            span.max_ns = Some(span.max_ns.map_or(s.stamp_ns, |m| m.max(s.stamp_ns)));
            span.tracked += usize::from(tracking::tracked(s, zero_is_untracked).is_some());
        }
        span
    }
}

impl fmt::Display for Listing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (format, dim, duration) = (self.format, self.dim, self.duration_s);
        writeln!(f, "{}: {format} ({dim}-D), {duration:.3} s", self.input)?;
        writeln!(f, "topics:")?;
        for (name, info) in &self.topics {
            let (kind, n) = (&info.type_name, info.messages);
            writeln!(f, "  {name:<40} {kind:<40} {n:>8} messages")?;
        }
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
