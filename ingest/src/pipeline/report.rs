//! [`Report`]: what the pipeline made of a recording — every demonstration, every segment it dropped
//! and why, every tracking gap, and the goal with the spread of the end points. It is printed as a table
//! by `cdsp-ingest`, emitted with `--json`, and stored in the `cdsp.ingest` record of demos.mcap, whose
//! readers are below the stages: the types are `formats::ingest_record::report`'s. [`Dropped`], what a
//! recording that gave no demonstration reports in its error, is the pipeline's own.

pub use formats::ingest_record::report::{
    DemoSummary, DropReason, DroppedSegment, Gap, GapCause, Report, SampleCounts, Segmentation,
    Spread, TrackedUser, UserChoice,
};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Times in the report are seconds since the recording's first sample (the origin of `--segment`).
pub(crate) fn seconds_since(origin_ns: u64, stamp_ns: u64) -> f64 {
    stamp_ns.saturating_sub(origin_ns) as f64 * 1e-9
}

/// Every segment of a recording that yielded no demonstration. A long recording can be cut into tens of
/// thousands of tracking fragments, so it is shown summarised: the count per reason and the first few
/// (all of them are in the list, which `cdsp-ingest --json` prints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dropped {
    /// The dropped segments, in order.
    pub segments: Vec<DroppedSegment>,
    /// The speed the joint had to exceed somewhere to count as moving (for the "never moved" case).
    pub move_speed: f64,
    /// Whether the data are joint states (the speed is then in rad/s, over all the chosen joints).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub joint_space: bool,
}

impl Dropped {
    /// Segments listed in full in the summary.
    pub const FIRST: usize = 3;
}

impl fmt::Display for Dropped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.segments.is_empty() && self.joint_space {
            return write!(
                f,
                "none of the chosen joints moved: their joint speed never exceeded the move speed {} rad/s",
                self.move_speed
            );
        }
        if self.segments.is_empty() {
            return write!(
                f,
                "the joint never moved faster than the move speed {}",
                self.move_speed
            );
        }
        let mut counts: Vec<(String, usize)> = Vec::new();
        for d in &self.segments {
            let label = d.reason.label();
            match counts.iter_mut().find(|(l, _)| *l == label) {
                Some((_, n)) => *n += 1,
                None => counts.push((label, 1)),
            }
        }
        counts.sort_by_key(|(_, n)| std::cmp::Reverse(*n));
        let counts: Vec<String> = counts.iter().map(|(l, n)| format!("{n} {l}")).collect();
        write!(
            f,
            "{} segment{} dropped ({})",
            self.segments.len(),
            if self.segments.len() == 1 { "" } else { "s" },
            counts.join(", ")
        )?;
        let first: Vec<String> = self
            .segments
            .iter()
            .take(Self::FIRST)
            .map(|d| format!("{:.3}-{:.3} s {}", d.start_s, d.end_s, d.reason))
            .collect();
        let more = if self.segments.len() > Self::FIRST {
            ", ..."
        } else {
            ""
        };
        write!(f, "; the first: {}{more}", first.join(", "))
    }
}
