//! The chain from a model back to the recordings it was learned from: recording (path, format, sha256)
//! → demos file(s) (sha256, and the path when known) → model (path, sha256). `cdsp-learn info` prints it,
//! `cdsp-replay` extends it with the rollouts; both give it as JSON under the same keys (docs/pipeline.md).

use crate::file::Provenance;
use formats::SourceRef;
use serde::{Deserialize, Serialize};
use std::fmt;

/// One demos file a model was fitted on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemosInput {
    /// The path as given on the command line.
    pub path: String,
    /// SHA-256 of the file, lower-case hex.
    pub sha256: String,
    /// How many demonstrations the file holds; file `i`'s come after those of files `0..i`.
    pub demos: usize,
}

/// A file in the chain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileRef {
    /// As given to the tool that read it; absent when no record names it (a model's single demos file was
    /// recorded by sha256 only before models listed their inputs).
    pub path: Option<String>,
    /// SHA-256 of the file, lower-case hex.
    pub sha256: String,
}

/// Where a model (and what was made from it) came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lineage {
    /// Every recording the demonstrations came from.
    pub recordings: Vec<SourceRef>,
    /// The demos file(s) the model was fitted on, in order.
    pub demos: Vec<FileRef>,
    /// The model file.
    pub model: FileRef,
}

impl Lineage {
    /// The lineage of the model with provenance `p`, read from `path` whose content hashes to `sha256`.
    pub fn of_model(p: &Provenance, path: &str, sha256: &str) -> Self {
        let demos = if p.inputs.is_empty() {
            p.demos_sha256
                .iter()
                .map(|s| FileRef {
                    path: None,
                    sha256: s.clone(),
                })
                .collect()
        } else {
            p.inputs
                .iter()
                .map(|DemosInput { path, sha256, .. }| FileRef {
                    path: Some(path.clone()),
                    sha256: sha256.clone(),
                })
                .collect()
        };
        Self {
            recordings: p.sources.clone(),
            demos,
            model: FileRef {
                path: Some(path.into()),
                sha256: sha256.into(),
            },
        }
    }
}

impl fmt::Display for FileRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(p) => write!(f, "{p} sha256 {}", self.sha256),
            None => write!(f, "sha256 {}", self.sha256),
        }
    }
}

/// One line per link, oldest first: `recording …`, `-> demos …`, `-> model …`.
impl fmt::Display for Lineage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for r in &self.recordings {
            writeln!(
                f,
                "   recording {} ({}) sha256 {}",
                r.path, r.format, r.sha256
            )?;
        }
        for d in &self.demos {
            writeln!(f, "-> demos     {d}")?;
        }
        write!(f, "-> model     {}", self.model)
    }
}
