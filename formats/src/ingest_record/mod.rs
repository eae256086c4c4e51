//! The `cdsp.ingest` metadata record of a demos file (`docs/contract.md`): [`IngestRecord`], its
//! [`IngestSettings`] and its [`IngestSummary`] — the report of one recording ([`Report`]) or the parts of a merged
//! file ([`MergedPart`]). `cdsp-ingest` writes it, and every later reader of demonstrations (learn, replay, the
//! Python package) reads it back with the same types.

pub mod report;
pub mod settings;

pub use report::Report;
pub use settings::Settings;

use crate::source::SourceRef;
use crate::space::StateSpace;
use serde::{Deserialize, Serialize};

/// The `cdsp.ingest` metadata record: provenance and every setting of the run.
///
/// In the MCAP metadata map every field is stored under its own key as JSON text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IngestRecord {
    /// The cdsp version that wrote the record.
    pub tool_version: String,
    /// Every recording the demonstrations come from, in order.
    pub sources: Vec<SourceRef>,
    /// The joint used, canonical name (`right_hand`; `pen` for LASA).
    pub joint: String,
    /// The person chosen, or `None` for single-person sources (and merges of several people).
    pub user: Option<String>,
    /// The frame of every position.
    pub frame_id: String,
    /// 2 for planar benchmarks, 3 for positions, the number of joints in joint space.
    pub dim: usize,
    /// What the coordinates are: the joints' names and units in joint space. Omitted for Cartesian data, so
    /// files of positions keep the bytes they always had (and a record without it is Cartesian).
    #[serde(default, skip_serializing_if = "StateSpace::is_cartesian")]
    pub space: StateSpace,
    /// Every option of the run.
    pub settings: IngestSettings,
    /// The report of the recording, or of each part of a merged file.
    pub summary: IngestSummary,
}

/// Every option of an ingest run: the pipeline's [`Settings`] and the two options that choose what is read and
/// written beside them. Stored as one object (the pipeline's keys, `topic` and `skeleton`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IngestSettings {
    /// The pipeline's settings.
    #[serde(flatten)]
    pub pipeline: Settings,
    /// The topic read instead of `/tf` (`--topic`), if any.
    pub topic: Option<String>,
    /// Whether the chosen person's raw skeleton was written on `/tf` (`--skeleton`).
    pub skeleton: bool,
}

/// What the demonstrations of a demos file are: one recording's [`Report`], or, for a file merged from several
/// recordings or demos files (`formats::merge`), each part's own summary with the demonstrations it gives.
/// Stored as the report itself, or as `{"merged": [part, …]}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum IngestSummary {
    /// The report of the one recording the file was made from (boxed: a report is large, a merged summary is a
    /// list of them).
    Recording(Box<Report>),
    /// The parts of a merged file, in demonstration order.
    Merged {
        /// One entry per part.
        merged: Vec<MergedPart>,
    },
}

impl IngestSummary {
    /// The part that gives demonstration `k` of a merged file (`None` for a single recording's summary, or
    /// past the last part).
    pub fn part_of(&self, k: usize) -> Option<&MergedPart> {
        match self {
            Self::Recording(_) => None,
            Self::Merged { merged } => merged
                .iter()
                .find(|p| (p.first_demo..p.first_demo + p.demos).contains(&k)),
        }
    }
}

// By hand: an untagged derive would try each shape and, on a malformed report, say only that nothing matched.
impl<'de> Deserialize<'de> for IngestSummary {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let value = serde_json::Value::deserialize(deserializer)?;
        let merged = value.get("merged").is_some();
        let parsed = if merged {
            #[derive(Deserialize)]
            struct Merged {
                merged: Vec<MergedPart>,
            }
            serde_json::from_value(value).map(|Merged { merged }| Self::Merged { merged })
        } else {
            serde_json::from_value(value).map(|report| Self::Recording(Box::new(report)))
        };
        parsed.map_err(serde::de::Error::custom)
    }
}

/// One part of a merged file: where it came from, the demonstrations it gives and its own summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MergedPart {
    /// Where the part came from (stored as its key, `source` or `demos_file`).
    #[serde(flatten)]
    pub origin: Origin,
    /// Index of the part's first demonstration in the merged file.
    pub first_demo: usize,
    /// How many demonstrations the part gives.
    pub demos: usize,
    /// The part's own summary (demos files merged by earlier builds stored it as `report`).
    #[serde(alias = "report")]
    pub summary: IngestSummary,
}

/// Where one part of a merged set came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Origin {
    /// A recording ingested in the same run.
    #[serde(rename = "source")]
    Recording(SourceRef),
    /// A demos file read as it was.
    #[serde(rename = "demos_file")]
    DemosFile {
        /// The file's path as given.
        path: String,
        /// SHA-256 of the file, lower-case hex.
        sha256: String,
    },
}
