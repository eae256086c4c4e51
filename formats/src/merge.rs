//! One `cdsp.ingest` record for demonstrations gathered from several places: recordings ingested
//! together (`cdsp-ingest … --merge`) or demos files learned from together (`cdsp-learn a.mcap b.mcap`).

pub use crate::ingest_record::Origin;
use crate::ingest_record::{IngestRecord, IngestSummary, MergedPart};
use crate::source::SourceRef;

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
    let merged = parts
        .iter()
        .map(|p| {
            let part = MergedPart {
                origin: p.origin.clone(),
                first_demo,
                demos: p.demos,
                summary: p.record.summary.clone(),
            };
            first_demo += p.demos;
            part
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
        summary: IngestSummary::Merged { merged },
        ..first.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::record;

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
        let IngestSummary::Merged { merged: entries } = &merged.summary else {
            panic!("not merged: {:?}", merged.summary);
        };
        assert_eq!(entries[0].origin, Origin::Recording(a.sources[0].clone()));
        assert_eq!(entries[1].origin, parts[1].origin);
        let firsts: Vec<usize> = entries.iter().map(|e| e.first_demo).collect();
        assert_eq!(firsts, [0, 2, 5]);
        assert_eq!(entries[1].summary, b.summary);
        assert_eq!(merged.summary.part_of(4), Some(&entries[1]));
        assert_eq!(merged.summary.part_of(7), None);
        assert_eq!(merged.settings, a.settings);
        // Stored as the contract says: each part under its origin's key, with its own summary.
        let json = serde_json::to_value(&merged.summary).unwrap();
        assert_eq!(json["merged"][0]["source"]["path"], "a.bag");
        assert_eq!(json["merged"][1]["demos_file"]["path"], "b.demos.mcap");
        assert_eq!(json["merged"][1]["summary"]["demos"][2]["index"], 2);
        let back: IngestSummary = serde_json::from_value(json).unwrap();
        assert_eq!(back, merged.summary);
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
