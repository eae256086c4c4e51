//! One `cdsp.ingest` record for demonstrations gathered from several places: recordings ingested
//! together (`cdsp-ingest … --merge`) or demos files learned from together (`cdsp-learn a.mcap b.mcap`).

use crate::demos_file::IngestRecord;
use crate::source::SourceRef;
use serde::Serialize;

/// Where one part of a merged set came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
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

/// One part: its origin, how many demonstrations it gives, and its own record.
#[derive(Debug, Clone, PartialEq)]
pub struct Part<'a> {
    /// Where the part came from.
    pub origin: Origin,
    /// How many demonstrations the part gives.
    pub demos: usize,
    /// The part's own `cdsp.ingest` record.
    pub record: &'a IngestRecord,
}

#[derive(Serialize)]
struct Entry<'a> {
    #[serde(flatten)]
    origin: &'a Origin,
    first_demo: usize,
    demos: usize,
    summary: &'a serde_json::Value,
}

/// The record of the parts' demonstrations concatenated in order. Joint, frame, dimension, settings and tool
/// version are the first part's (callers check beforehand that the parts can be merged); `sources` lists every
/// part's recordings once, in order; `user` is kept only when every part has the same; `summary` is
/// `{"merged": [{"source" | "demos_file": …, "first_demo": k, "demos": n, "summary": …}, …]}` with each part's
/// own summary. `None` without parts.
pub fn merge(parts: &[Part<'_>]) -> Option<IngestRecord> {
    let first = parts.first()?.record;
    let mut sources: Vec<SourceRef> = Vec::new();
    for s in parts.iter().flat_map(|p| &p.record.sources) {
        if !sources.contains(s) {
            sources.push(s.clone());
        }
    }
    let mut first_demo = 0;
    let entries: Vec<serde_json::Value> = parts
        .iter()
        .map(|p| {
            let entry = Entry {
                origin: &p.origin,
                first_demo,
                demos: p.demos,
                summary: &p.record.summary,
            };
            first_demo += p.demos;
            serde_json::to_value(entry).unwrap_or_default()
        })
        .collect();
    let user = parts
        .iter()
        .all(|p| p.record.user == first.user)
        .then(|| first.user.clone())
        .flatten();
    Some(IngestRecord {
        sources,
        user,
        summary: serde_json::json!({ "merged": entries }),
        ..first.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::Format;

    fn record(path: &str, user: Option<&str>, demos: usize) -> IngestRecord {
        IngestRecord {
            tool_version: "0.1.0".into(),
            sources: vec![SourceRef {
                path: path.into(),
                sha256: "ab".repeat(32),
                format: Format::Ros1Bag,
            }],
            joint: "right_hand".into(),
            user: user.map(Into::into),
            frame_id: "openni_depth_frame".into(),
            dim: 3,
            settings: serde_json::json!({"smoothing": 9}),
            summary: serde_json::json!({ "demos": vec![0; demos] }),
        }
    }

    #[test]
    fn parts_are_numbered_on_and_sources_listed_once() {
        let (a, b) = (record("a.bag", Some("1"), 2), record("b.bag", Some("2"), 3));
        let parts = [
            Part {
                origin: Origin::Recording(a.sources[0].clone()),
                demos: 2,
                record: &a,
            },
            Part {
                origin: Origin::DemosFile {
                    path: "b.demos.mcap".into(),
                    sha256: "cd".repeat(32),
                },
                demos: 3,
                record: &b,
            },
            Part {
                origin: Origin::Recording(a.sources[0].clone()),
                demos: 2,
                record: &a,
            },
        ];
        let merged = merge(&parts).unwrap();
        assert_eq!(
            merged.sources,
            vec![a.sources[0].clone(), b.sources[0].clone()]
        );
        assert_eq!(merged.user, None, "the users differ");
        let entries = merged.summary["merged"].as_array().unwrap();
        assert_eq!(entries[0]["source"]["path"], "a.bag");
        assert_eq!(entries[1]["demos_file"]["path"], "b.demos.mcap");
        assert_eq!(entries[1]["first_demo"], 2);
        assert_eq!(entries[2]["first_demo"], 5);
        assert_eq!(entries[1]["summary"], b.summary);
        assert_eq!(merged.settings, a.settings);
    }

    #[test]
    fn a_common_user_is_kept_and_nothing_merges_to_nothing() {
        let (a, b) = (record("a.bag", Some("1"), 1), record("b.bag", Some("1"), 1));
        let part = |r| Part {
            origin: Origin::DemosFile {
                path: "x".into(),
                sha256: "y".into(),
            },
            demos: 1,
            record: r,
        };
        assert_eq!(
            merge(&[part(&a), part(&b)]).unwrap().user.as_deref(),
            Some("1")
        );
        assert!(merge(&[]).is_none());
    }
}
