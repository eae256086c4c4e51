//! Several demos files as one training set: `cdsp-learn a.mcap b.mcap -o model.mcap`.
//!
//! The demonstrations are concatenated in the order the files are given (so `--demos` indices and the
//! model's `demos_used` count through the files in that order), after checking that the files can be
//! learned together: the same dimension, the same frame, and end points at the same goal, since a model is
//! one vector field towards one goal. The model's provenance lists every file with its sha256.

use formats::merge::{merge, Origin, Part};
use formats::{DemoSet, IngestRecord};
pub use model::lineage::DemosInput;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why demos files cannot be learned together.
#[derive(Debug, Error)]
pub enum CombineError {
    /// The list of files is empty.
    #[error("no demos file given")]
    NoInput,
    /// A set carries no file sha256 (it was not read from a file), so the provenance could not name it.
    #[error("{path} was read without its sha256; it cannot be named in the model's provenance")]
    NoSha {
        /// The file given for that set.
        path: PathBuf,
    },
    /// Two files hold demonstrations of different dimensions.
    #[error("{first} holds {first_dim}-D demonstrations but {other} holds {other_dim}-D ones; they cannot be learned together")]
    MixedDims {
        /// The first file.
        first: PathBuf,
        /// Its dimension (2 or 3).
        first_dim: usize,
        /// The file that differs.
        other: PathBuf,
        /// Its dimension.
        other_dim: usize,
    },
    /// Two files' positions are in different frames (`frame_id`).
    #[error("{first} is in frame {first_frame:?} but {other} in frame {other_frame:?}; positions in different frames cannot be learned together")]
    MixedFrames {
        /// The first file.
        first: PathBuf,
        /// Its frame.
        first_frame: String,
        /// The file that differs.
        other: PathBuf,
        /// Its frame.
        other_frame: String,
    },
    /// A file's mean end point lies further from the mean over all files than `max_goal_spread` allows.
    #[error("the files' demonstrations end at different goals: mean end points {ends} lie up to {spread:.4} from their common mean, more than {threshold:.4} ({relative} of the motion size); a model reaches one goal, so learn each file on its own")]
    Goals {
        /// Every file with its mean end point, as text.
        ends: String,
        /// The largest distance of a file's mean end point from the common mean (the demos' units).
        spread: f64,
        /// The largest distance allowed: `relative` times the motion size.
        threshold: f64,
        /// The `max_goal_spread` fraction asked for.
        relative: f64,
    },
}

/// The demonstrations of every file as one set, and the files for the provenance.
///
/// A single file is returned as it was read (its record and sha256 unchanged). For several, the record is
/// the first file's with the sources of every file (each recording once, in order), the summary
/// `{"merged": [{"demos_file": {"path", "sha256"}, "first_demo", "demos", "summary"}, …]}` with each file's
/// own summary, and no single file sha256 (the [`DemosInput`] list names them all).
/// `max_goal_spread` is the fraction of the motion size (largest distance of a start from the mean end
/// point) by which the files' mean end points may differ, as `DataOptions::max_goal_spread` for single end
/// points.
pub fn combine(
    files: Vec<(PathBuf, DemoSet)>,
    max_goal_spread: f64,
) -> Result<(DemoSet, Vec<DemosInput>), CombineError> {
    let inputs = files
        .iter()
        .map(|(path, set)| {
            Ok(DemosInput {
                path: path.display().to_string(),
                sha256: set
                    .file_sha256
                    .clone()
                    .ok_or_else(|| CombineError::NoSha { path: path.clone() })?,
                demos: set.demos.len(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut files = files.into_iter();
    let (first_path, first) = files.next().ok_or(CombineError::NoInput)?;
    let rest: Vec<(PathBuf, DemoSet)> = files.collect();
    if rest.is_empty() {
        return Ok((first, inputs));
    }
    for (path, set) in &rest {
        check_compatible(&first_path, &first.record, path, &set.record)?;
    }
    let all: Vec<(&Path, &DemoSet)> = std::iter::once((first_path.as_path(), &first))
        .chain(rest.iter().map(|(p, s)| (p.as_path(), s)))
        .collect();
    check_goals(&all, first.record.dim, max_goal_spread)?;

    let parts: Vec<Part> = all
        .iter()
        .zip(&inputs)
        .map(|((_, set), input)| Part {
            origin: Origin::DemosFile {
                path: input.path.clone(),
                sha256: input.sha256.clone(),
            },
            demos: input.demos,
            record: &set.record,
        })
        .collect();
    let record = merge(&parts).ok_or(CombineError::NoInput)?;
    let demos = all
        .iter()
        .flat_map(|(_, s)| s.demos.iter().cloned())
        .collect();
    Ok((
        DemoSet {
            demos,
            record,
            file_sha256: None,
        },
        inputs,
    ))
}

fn check_compatible(
    first_path: &Path,
    first: &IngestRecord,
    path: &Path,
    record: &IngestRecord,
) -> Result<(), CombineError> {
    if record.dim != first.dim {
        return Err(CombineError::MixedDims {
            first: first_path.into(),
            first_dim: first.dim,
            other: path.into(),
            other_dim: record.dim,
        });
    }
    if record.frame_id != first.frame_id {
        return Err(CombineError::MixedFrames {
            first: first_path.into(),
            first_frame: first.frame_id.clone(),
            other: path.into(),
            other_frame: record.frame_id.clone(),
        });
    }
    Ok(())
}

/// Each file's mean end point must lie near the mean over all files.
fn check_goals(
    files: &[(&Path, &DemoSet)],
    dim: usize,
    max_goal_spread: f64,
) -> Result<(), CombineError> {
    let mean = |points: &mut dyn Iterator<Item = formats::Point>| {
        let (sum, n) = points.fold((formats::Point::zeros(), 0usize), |(s, n), p| {
            (s + p, n + 1)
        });
        (n > 0).then(|| sum / n as f64)
    };
    let ends: Vec<(&Path, formats::Point)> = files
        .iter()
        .filter_map(|(p, s)| Some((*p, mean(&mut s.demos.iter().filter_map(|d| d.end()))?)))
        .collect();
    let Some(overall) = mean(
        &mut files
            .iter()
            .flat_map(|(_, s)| s.demos.iter().filter_map(|d| d.end())),
    ) else {
        return Ok(()); // no demonstrations at all: the training step says so
    };
    let size = files
        .iter()
        .flat_map(|(_, s)| s.demos.iter().filter_map(|d| d.start()))
        .map(|s| (s - overall).rows(0, dim).norm())
        .fold(0.0, f64::max);
    let spread = ends
        .iter()
        .map(|(_, e)| (e - overall).rows(0, dim).norm())
        .fold(0.0, f64::max);
    let threshold = max_goal_spread * size;
    if spread > threshold {
        let ends = ends
            .iter()
            .map(|(p, e)| format!("{}: {:?}", p.display(), &e.as_slice()[..dim]))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(CombineError::Goals {
            ends,
            spread,
            threshold,
            relative: max_goal_spread,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::ingest_record::Report;
    use formats::{Demonstration, IngestSummary, SourceRef};

    /// A straight 3-D motion from `start` to `end` in `frame`.
    fn set(start: [f64; 3], end: [f64; 3], frame: &str, sha: &str) -> DemoSet {
        let (a, b) = (formats::point::padded(&start), formats::point::padded(&end));
        let positions: Vec<formats::Point> =
            (0..=10).map(|i| a + (b - a) * (i as f64 / 10.0)).collect();
        let demo = Demonstration {
            frame_id: frame.into(),
            dim: 3,
            stamps_ns: (0..=10).map(|i| i * 100_000_000).collect(),
            velocities: vec![b - a; positions.len()],
            positions,
        };
        DemoSet {
            demos: vec![demo.clone(), demo],
            record: IngestRecord {
                sources: vec![SourceRef {
                    path: format!("{sha}.bag"),
                    sha256: format!("bag-{sha}"),
                    format: formats::Format::Ros1Bag,
                }],
                user: Some("1".into()),
                // Each file's summary its own (the merged record must keep each one's).
                summary: match testkit::placeholder_ingest_record("right_hand", frame, 3).summary {
                    IngestSummary::Recording(report) => {
                        IngestSummary::Recording(Box::new(Report {
                            recording_start_ns: sha.bytes().map(u64::from).sum(),
                            ..*report
                        }))
                    }
                    merged => merged,
                },
                ..testkit::placeholder_ingest_record("right_hand", frame, 3)
            },
            file_sha256: Some(sha.into()),
        }
    }

    #[test]
    fn one_file_is_passed_through_unchanged() {
        let a = set([1.0, 0.0, 0.0], [0.0; 3], "f", "a");
        let (combined, inputs) = combine(vec![("a.mcap".into(), a.clone())], 0.1).unwrap();
        assert_eq!(combined, a);
        assert_eq!(
            inputs,
            [DemosInput {
                path: "a.mcap".into(),
                sha256: "a".into(),
                demos: 2
            }]
        );
    }

    #[test]
    fn several_files_are_concatenated_in_order_with_every_source() {
        let a = set([1.0, 0.0, 0.0], [0.0; 3], "f", "a");
        let b = set([0.0, 1.0, 0.0], [0.01, 0.0, 0.0], "f", "b");
        let (combined, inputs) = combine(
            vec![("a.mcap".into(), a.clone()), ("b.mcap".into(), b.clone())],
            0.1,
        )
        .unwrap();
        assert_eq!(combined.demos.len(), 4);
        assert_eq!(combined.demos[2], b.demos[0]);
        assert_eq!(combined.file_sha256, None);
        let shas: Vec<&str> = combined
            .record
            .sources
            .iter()
            .map(|s| s.sha256.as_str())
            .collect();
        assert_eq!(shas, ["bag-a", "bag-b"]);
        let IngestSummary::Merged { merged } = &combined.record.summary else {
            panic!("not merged: {:?}", combined.record.summary);
        };
        assert_eq!(merged[1].first_demo, 2);
        assert_eq!(
            merged[1].origin,
            Origin::DemosFile {
                path: "b.mcap".into(),
                sha256: "b".into()
            }
        );
        assert_eq!(merged[0].summary, a.record.summary);
        assert_ne!(merged[1].summary, a.record.summary);
        let names: Vec<(&str, &str, usize)> = inputs
            .iter()
            .map(|i| (i.path.as_str(), i.sha256.as_str(), i.demos))
            .collect();
        assert_eq!(names, [("a.mcap", "a", 2), ("b.mcap", "b", 2)]);
    }

    #[test]
    fn files_that_cannot_be_learned_together_are_refused() {
        let a = set([1.0, 0.0, 0.0], [0.0; 3], "f", "a");
        let other_frame = set([1.0, 0.0, 0.0], [0.0; 3], "g", "b");
        let err = combine(
            vec![("a.mcap".into(), a.clone()), ("b.mcap".into(), other_frame)],
            0.1,
        )
        .unwrap_err();
        assert!(matches!(err, CombineError::MixedFrames { .. }), "{err}");
        assert!(err.to_string().contains("b.mcap"), "{err}");

        let far_goal = set([1.0, 0.0, 0.0], [0.5, 0.5, 0.0], "f", "c");
        let err =
            combine(vec![("a.mcap".into(), a), ("c.mcap".into(), far_goal)], 0.1).unwrap_err();
        assert!(matches!(err, CombineError::Goals { .. }), "{err}");
        assert!(
            err.to_string().contains("a.mcap") && err.to_string().contains("c.mcap"),
            "{err}"
        );
    }
}
