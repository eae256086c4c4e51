//! Task files (TOML): a sequence of named reaching segments, each for the `left` or `right` arm,
//! with a goal, an optional explicit start (otherwise the arm continues from where its last segment
//! ended, or from the arm's home), and a dwell time at the goal. One goal-relative model drives every
//! segment (the paper's Experiment 4).
//!
//! ```toml
//! [workspace]                     # optional: every goal must lie inside
//! min = [0.40, -0.70, -0.20]
//! max = [0.80, 0.70, 0.30]
//! [home]
//! left = [0.55, 0.45, 0.20]
//! right = [0.55, -0.45, 0.20]
//! [[segment]]
//! name = "pick"
//! arm = "left"
//! goal = [0.65, 0.35, -0.10]
//! dwell_s = 0.5                   # optional, default 0
//! # start = [..]                  # optional
//! ```

use crate::starts::Aabb;
use model::field::MAX_DIM;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A task file that cannot be used.
#[derive(Debug, Error)]
pub enum TaskError {
    /// The file cannot be read.
    #[error("cannot read task file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error reading it.
        source: std::io::Error,
    },
    /// Not valid TOML, or a key or type the format does not have.
    #[error("task file {path}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// toml's message (with line, column and the offending line).
        message: String,
    },
    /// A value is wrong: a point of the wrong length or not finite, an inverted workspace, a negative
    /// dwell, a time limit that is not positive, or an arm's first segment without a start or home.
    #[error("task file {path}, line {line}: {what}: field `{field}` {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The line of the table the value is in.
        line: usize,
        /// The table (`workspace`, `home`, `segment 2 (pick)`).
        what: String,
        /// The field.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The file has no segments.
    #[error("task file {path} has no [[segment]] tables")]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// Which arm a segment moves (stored in the rows of the rollouts file, so the type is `cdsp-formats`'s).
pub use formats::rollouts_file::Arm;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    name: Option<String>,
    workspace: Option<toml::Spanned<BoxEntry>>,
    #[serde(default)]
    home: HomeEntry,
    #[serde(default)]
    segment: Vec<toml::Spanned<SegmentEntry>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxEntry {
    min: Vec<f64>,
    max: Vec<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct HomeEntry {
    left: Option<Vec<f64>>,
    right: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentEntry {
    name: String,
    arm: Arm,
    goal: Vec<f64>,
    start: Option<Vec<f64>>,
    dwell_s: Option<f64>,
    time_limit_s: Option<f64>,
}

/// One reaching motion of a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// The segment's name (used as the rollout's label).
    pub name: String,
    /// The arm that moves.
    pub arm: Arm,
    /// Where it goes, in the model's frame (coordinates past the model's dimension are 0).
    #[serde(with = "crate::state_serde")]
    pub goal: [f64; MAX_DIM],
    /// `None`: continue from where this arm's previous segment ended (or from its home).
    #[serde(with = "crate::state_serde::option")]
    pub start: Option<[f64; MAX_DIM]>,
    /// How long the arm holds still at the end, in seconds (0 for none).
    pub dwell_s: f64,
    /// Overrides the run's time limit for this segment.
    pub time_limit_s: Option<f64>,
    /// The task file line of the segment's table, for messages.
    #[serde(skip)]
    pub line: usize,
}

/// A parsed task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// The file's `name`, or else its file stem.
    pub name: String,
    /// The box every goal must lie in, if the file has `[workspace]`.
    pub workspace: Option<Aabb>,
    /// Where the left arm starts if its first segment has no start.
    #[serde(with = "crate::state_serde::option")]
    pub home_left: Option<[f64; MAX_DIM]>,
    /// Where the right arm starts if its first segment has no start.
    #[serde(with = "crate::state_serde::option")]
    pub home_right: Option<[f64; MAX_DIM]>,
    /// The segments, in the order they run.
    pub segments: Vec<Segment>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

impl Task {
    /// Reads and parses the task file at `path` for a `dim`-D model.
    pub fn load(path: &Path, dim: usize) -> Result<Self, TaskError> {
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
            path: path.into(),
            source,
        })?;
        Self::parse(&text, path, dim)
    }

    /// Parses a task for a `dim`-D model; `path` is only used in messages.
    pub fn parse(text: &str, path: &Path, dim: usize) -> Result<Self, TaskError> {
        let file: TaskFile = toml::from_str(text).map_err(|e| TaskError::Syntax {
            path: path.into(),
            message: e.to_string(),
        })?;
        let check = Check { text, path, dim };
        let workspace = file.workspace.map(|b| check.workspace(b)).transpose()?;
        let [home_left, home_right] = check.home(&file.home)?;
        if file.segment.is_empty() {
            return Err(TaskError::Empty { path: path.into() });
        }
        // Whether each arm (left, right) has a position to start its next segment from.
        let mut has_start = [home_left.is_some(), home_right.is_some()];
        let segments = file
            .segment
            .into_iter()
            .enumerate()
            .map(|(k, spanned)| check.segment(k, spanned, &mut has_start))
            .collect::<Result<Vec<_>, _>>()?;
        let name = file.name.unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        Ok(Task {
            name,
            workspace,
            home_left,
            home_right,
            segments,
        })
    }

    /// The home of `arm`, if the file gives one.
    pub fn home(&self, arm: Arm) -> Option<[f64; MAX_DIM]> {
        match arm {
            Arm::Left => self.home_left,
            Arm::Right => self.home_right,
        }
    }
}

/// Checks the values of a task file against a `dim`-D model; messages name `path` and the line.
struct Check<'a> {
    text: &'a str,
    path: &'a Path,
    dim: usize,
}

impl Check<'_> {
    fn invalid(&self, line: usize, what: &str, field: &str, problem: String) -> TaskError {
        TaskError::Invalid {
            path: self.path.into(),
            line,
            what: what.into(),
            field: field.into(),
            problem,
        }
    }

    /// `dim` finite numbers, padded to a point.
    fn point(
        &self,
        line: usize,
        what: &str,
        field: &str,
        v: &[f64],
    ) -> Result<[f64; MAX_DIM], TaskError> {
        let dim = self.dim;
        if v.len() != dim {
            return Err(self.invalid(
                line,
                what,
                field,
                format!(
                    "needs {dim} numbers (the model is {dim}-D), got {}",
                    v.len()
                ),
            ));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(self.invalid(
                line,
                what,
                field,
                format!("needs finite numbers, got {v:?}"),
            ));
        }
        let mut p = [0.0; MAX_DIM];
        p[..dim].copy_from_slice(v);
        Ok(p)
    }

    fn workspace(&self, spanned: toml::Spanned<BoxEntry>) -> Result<Aabb, TaskError> {
        let line = line_of(self.text, spanned.span().start);
        let b = spanned.into_inner();
        let (min, max) = (
            self.point(line, "workspace", "min", &b.min)?,
            self.point(line, "workspace", "max", &b.max)?,
        );
        if (0..self.dim).any(|i| min[i] >= max[i]) {
            return Err(self.invalid(
                line,
                "workspace",
                "max",
                format!("must exceed min in every coordinate ({min:?} .. {max:?})"),
            ));
        }
        Ok(Aabb { min, max })
    }

    /// The left and the right arm's home, if given.
    fn home(&self, home: &HomeEntry) -> Result<[Option<[f64; MAX_DIM]>; 2], TaskError> {
        // `[home]` is read without a span (it may be absent), so messages find its line by its header.
        let line = self
            .text
            .lines()
            .position(|l| l.trim() == "[home]")
            .map(|i| i + 1)
            .unwrap_or(1);
        let arm = |field: &str, v: &Option<Vec<f64>>| {
            v.as_deref()
                .map(|v| self.point(line, "home", field, v))
                .transpose()
        };
        Ok([arm("left", &home.left)?, arm("right", &home.right)?])
    }

    /// Segment `k`; an arm's first segment needs a start unless the arm has a home (`has_start`).
    fn segment(
        &self,
        k: usize,
        spanned: toml::Spanned<SegmentEntry>,
        has_start: &mut [bool; 2],
    ) -> Result<Segment, TaskError> {
        let line = line_of(self.text, spanned.span().start);
        let s = spanned.into_inner();
        let what = format!("segment {k} ({})", s.name);
        let goal = self.point(line, &what, "goal", &s.goal)?;
        let start = s
            .start
            .as_deref()
            .map(|v| self.point(line, &what, "start", v))
            .transpose()?;
        let slot = &mut has_start[s.arm as usize];
        if start.is_none() && !*slot {
            return Err(self.invalid(
                line,
                &what,
                "start",
                format!(
                    "is needed: this is the {} arm's first segment and [home] has no {} entry",
                    s.arm.name(),
                    s.arm.name()
                ),
            ));
        }
        *slot = true;
        let dwell_s = s.dwell_s.unwrap_or(0.0);
        if !(dwell_s.is_finite() && dwell_s >= 0.0) {
            return Err(self.invalid(
                line,
                &what,
                "dwell_s",
                format!("must be a number >= 0, got {dwell_s}"),
            ));
        }
        if let Some(t) = s.time_limit_s.filter(|t| !(t.is_finite() && *t > 0.0)) {
            return Err(self.invalid(
                line,
                &what,
                "time_limit_s",
                format!("must be a positive number, got {t}"),
            ));
        }
        Ok(Segment {
            name: s.name,
            arm: s.arm,
            goal,
            start,
            dwell_s,
            time_limit_s: s.time_limit_s,
            line,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = "[workspace]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n[home]\nleft = [0.5, 0.5, 0.5]\n\n[[segment]]\nname = \"pick\"\narm = \"left\"\ngoal = [0.2, 0.2, 0.2]\ndwell_s = 1\n[[segment]]\nname = \"r\"\narm = \"right\"\nstart = [0.1, 0.1, 0.1]\ngoal = [0.9, 0.9, 0.9]\n";

    #[test]
    fn a_task_parses() {
        let t = Task::parse(OK, Path::new("t.toml"), 3).unwrap();
        assert_eq!(t.segments.len(), 2);
        assert_eq!(t.segments[0].line, 7);
        assert_eq!(t.segments[0].start, None);
        assert_eq!(t.segments[1].arm, Arm::Right);
        assert_eq!(&t.workspace.unwrap().max[..3], [1.0, 1.0, 1.0]);
    }

    #[test]
    fn errors_name_line_and_field() {
        let e = Task::parse(
            &OK.replace("goal = [0.2, 0.2, 0.2]", "goal = [0.2, 0.2]"),
            Path::new("t.toml"),
            3,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 7") && e.contains("`goal`"), "{e}");
        let e = Task::parse(
            &OK.replace("arm = \"left\"", "arm = \"middle\""),
            Path::new("t.toml"),
            3,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 9") && e.contains("middle"), "{e}");
        let e = Task::parse(
            &OK.replace("start = [0.1, 0.1, 0.1]\n", ""),
            Path::new("t.toml"),
            3,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 12") && e.contains("`start`"), "{e}");
    }
}
