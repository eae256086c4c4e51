//! Batch ingest (`docs/pipeline.md`): which recordings a list of paths names, and where each one's demos file
//! goes. Directories are searched recursively (entries sorted by name) for files whose format is detected and
//! for rosbag2 bags; the output directory and files named like batch outputs (`*.demos.mcap`) are left out,
//! so that a rerun does not read earlier outputs as recordings.

use crate::sources;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// What batch ingest names its outputs.
pub const OUTPUT_SUFFIX: &str = ".demos.mcap";

/// Why a batch's inputs or outputs cannot be worked out.
#[derive(Debug, Error)]
pub enum BatchError {
    /// A directory being searched could not be listed.
    #[error("cannot read directory {path}: {source}")]
    ReadDir {
        /// The directory.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A directory given as input holds no file of a detected format and no rosbag2 bag.
    #[error("{0} holds no recording of a known format (ROS 1 bag, rosbag2 bag, Kinect CSV/JSON/.skeleton export, LASA .mat)")]
    NoRecording(PathBuf),
    /// An input path does not exist.
    #[error("{0} does not exist")]
    Missing(PathBuf),
    /// The same file is named twice (directly or found in a searched directory), after resolving links
    /// and relative paths.
    #[error("{first} and {second} are the same recording; name it once")]
    Twice {
        /// The path it was first named by.
        first: PathBuf,
        /// The path it was named by again.
        second: PathBuf,
    },
    /// An input's file name gives no UTF-8 stem to name its output after.
    #[error("cannot name an output after {0}")]
    Unnamed(PathBuf),
    /// Two recordings would have the same output file (they have the same stem).
    #[error("{first} and {second} would both be written to {output}; ingest them into different directories or rename one")]
    SameOutput {
        /// The first input.
        first: PathBuf,
        /// The second input.
        second: PathBuf,
        /// The output both would be written to.
        output: PathBuf,
    },
}

fn is_bag_dir(dir: &Path) -> bool {
    dir.join("metadata.yaml").is_file()
}

/// Whether `path` is named like a batch output.
pub fn is_batch_output(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.ends_with(OUTPUT_SUFFIX))
}

fn walk(dir: &Path, skip: Option<&Path>, found: &mut Vec<PathBuf>) -> Result<(), BatchError> {
    let read_dir = |source| BatchError::ReadDir {
        path: dir.into(),
        source,
    };
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(read_dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<_>>()
        .map_err(read_dir)?;
    entries.sort();
    for path in entries {
        if skip.is_some_and(|s| path.canonicalize().is_ok_and(|p| p == s)) {
            continue;
        }
        if path.is_dir() {
            if is_bag_dir(&path) {
                found.push(path);
            } else {
                walk(&path, skip, found)?;
            }
        } else if sources::detect(&path).is_ok() && !is_batch_output(&path) {
            found.push(path);
        }
    }
    Ok(())
}

/// The recordings `inputs` name: files and rosbag2 bags as given, directories searched; `skip` (the output
/// directory) is left out. The same recording named twice is an error (it would be ingested twice).
pub fn discover(inputs: &[PathBuf], skip: Option<&Path>) -> Result<Vec<PathBuf>, BatchError> {
    let skip = skip.and_then(|s| s.canonicalize().ok());
    let mut found = Vec::new();
    for input in inputs {
        if input.is_dir() && !is_bag_dir(input) {
            let before = found.len();
            walk(input, skip.as_deref(), &mut found)?;
            if found.len() == before {
                return Err(BatchError::NoRecording(input.clone()));
            }
        } else if input.exists() {
            found.push(input.clone());
        } else {
            return Err(BatchError::Missing(input.clone()));
        }
    }
    let mut seen = BTreeMap::new();
    for path in &found {
        let key = path.canonicalize().unwrap_or_else(|_| path.clone());
        if let Some(first) = seen.insert(key, path) {
            return Err(BatchError::Twice {
                first: first.clone(),
                second: path.clone(),
            });
        }
    }
    Ok(found)
}

/// `a.bag` -> `a.demos.mcap`, a rosbag2 directory `run_1/` -> `run_1.demos.mcap`.
pub fn output_name(input: &Path) -> Result<String, BatchError> {
    let stem = if input.is_dir() {
        input.file_name()
    } else {
        input.file_stem()
    };
    let stem = (stem.and_then(|s| s.to_str())).ok_or_else(|| BatchError::Unnamed(input.into()))?;
    Ok(format!("{stem}{OUTPUT_SUFFIX}"))
}

/// Each recording with its output in `dir`; two recordings that would share an output are an error.
pub fn outputs(recordings: &[PathBuf], dir: &Path) -> Result<Vec<(PathBuf, PathBuf)>, BatchError> {
    let mut by_name: BTreeMap<String, &PathBuf> = BTreeMap::new();
    let mut jobs = Vec::new();
    for input in recordings {
        let name = output_name(input)?;
        if let Some(other) = by_name.insert(name.clone(), input) {
            return Err(BatchError::SameOutput {
                first: other.clone(),
                second: input.clone(),
                output: dir.join(&name),
            });
        }
        jobs.push((input.clone(), dir.join(name)));
    }
    Ok(jobs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directories_are_searched_in_order_and_outputs_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir_all(d.join("b/bag2")).unwrap();
        std::fs::write(
            d.join("b/bag2/metadata.yaml"),
            "rosbag2_bagfile_information: {}",
        )
        .unwrap();
        std::fs::write(d.join("a.csv"), "").unwrap();
        std::fs::write(d.join("c.demos.mcap"), "").unwrap();
        std::fs::write(d.join("notes.txt"), "").unwrap();
        let found = discover(&[d.to_path_buf()], None).unwrap();
        assert_eq!(found, vec![d.join("a.csv"), d.join("b/bag2")]);
        let named_twice = discover(&[d.join("a.csv"), d.to_path_buf()], None).unwrap_err();
        assert!(
            matches!(named_twice, BatchError::Twice { .. }),
            "{named_twice}"
        );
        let out = discover(&[d.join("missing.bag")], None).unwrap_err();
        assert_eq!(
            out.to_string(),
            format!("{} does not exist", d.join("missing.bag").display())
        );
    }

    #[test]
    fn outputs_are_named_after_the_recordings_and_never_shared() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let jobs = outputs(&[d.join("x/a.bag"), d.join("b.csv")], Path::new("out")).unwrap();
        assert_eq!(jobs[0].1, Path::new("out/a.demos.mcap"));
        assert_eq!(jobs[1].1, Path::new("out/b.demos.mcap"));
        let clash = outputs(&[d.join("x/a.bag"), d.join("y/a.bag")], Path::new("out")).unwrap_err();
        assert!(matches!(clash, BatchError::SameOutput { .. }), "{clash}");
    }
}
