//! What `cdsp-ingest` prints after a run, each as text (`Display`) and as the JSON object of `--json`
//! (`docs/pipeline.md`): one recording ([`Single`]), one demos file per recording ([`PerInput`]), one merged file
//! ([`Merged`]), and the object printed beside the error of a recording that gave no demonstration
//! ([`NothingLeft`]). Building these here keeps the binary to parsing arguments. (`--list` prints
//! [`crate::listing::Listing`].)

use crate::job::Ingested;
use crate::pipeline::Dropped;
use formats::{IngestRecord, IngestSummary};
use serde_json::{json, Value};
use std::fmt;
use std::path::Path;

/// One recording written to `output`.
pub struct Single<'a> {
    /// The demos file written.
    pub output: &'a Path,
    /// The recording and what the pipeline made of it.
    pub item: &'a Ingested,
}

impl Single<'_> {
    /// The `--json` object: the output, the recording and the report.
    pub fn json(&self) -> Value {
        json!({ "output": self.output.display().to_string(), "source": self.item.source,
            "report": self.item.outcome.report })
    }
}

/// The report's table.
impl fmt::Display for Single<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The table ends every line, the last one too; the printer ends the text with a line of its own.
        let table = self.item.outcome.report.to_string();
        f.write_str(table.strip_suffix('\n').unwrap_or(&table))
    }
}

/// One recording of a batch and its demos file, or why it gave none.
pub struct FileOutcome<'a> {
    /// The recording.
    pub input: &'a Path,
    /// Its demos file.
    pub output: &'a Path,
    /// The recording ingested, or the error (naming the recording: [`naming`]).
    pub result: Result<Ingested, String>,
}

/// One demos file per recording.
pub struct PerInput<'a> {
    /// Every recording, in batch order.
    pub files: Vec<FileOutcome<'a>>,
}

impl PerInput<'_> {
    /// How many recordings gave no demos file.
    pub fn failed(&self) -> usize {
        self.files.iter().filter(|f| f.result.is_err()).count()
    }

    /// The `--json` object: every file with its outcome, and the counts.
    pub fn json(&self) -> Value {
        let files: Vec<Value> = self
            .files
            .iter()
            .map(|f| {
                let (input, output) = (
                    f.input.display().to_string(),
                    f.output.display().to_string(),
                );
                match &f.result {
                    Ok(item) => json!({ "input": input, "output": output, "ok": true,
                        "source": item.source, "demos": item.outcome.demos.len() }),
                    Err(error) => {
                        json!({ "input": input, "output": output, "ok": false, "error": error })
                    }
                }
            })
            .collect();
        let failed = self.failed();
        json!({ "mode": "per-input", "files": files, "succeeded": self.files.len() - failed,
            "failed": failed })
    }
}

/// A line per recording, then the count.
impl fmt::Display for PerInput<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for file in &self.files {
            match &file.result {
                Ok(item) => writeln!(
                    f,
                    "ok      {} -> {} ({} demonstrations)",
                    file.input.display(),
                    file.output.display(),
                    item.outcome.demos.len()
                )?,
                Err(error) => writeln!(f, "FAILED  {error}")?,
            }
        }
        let n = self.files.len();
        write!(f, "{} of {n} recordings ingested", n - self.failed())
    }
}

/// Every recording's demonstrations in one file.
pub struct Merged<'a> {
    /// The demos file written.
    pub output: &'a Path,
    /// The recordings, in the file's order.
    pub items: &'a [Ingested],
    /// The file's `cdsp.ingest` record.
    pub record: &'a IngestRecord,
    /// How many demonstrations the file holds.
    pub demos: usize,
}

impl Merged<'_> {
    /// The `--json` object: the output, the recordings, and each one's part of the merged summary.
    pub fn json(&self) -> Value {
        let inputs = match &self.record.summary {
            IngestSummary::Merged { merged } => json!(merged),
            IngestSummary::Recording(_) => Value::Null,
        };
        json!({ "mode": "merged", "output": self.output.display().to_string(),
            "sources": self.record.sources, "demos": self.demos, "inputs": inputs })
    }
}

/// The range of demonstrations each recording gave, then the count.
impl fmt::Display for Merged<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = 0;
        for item in self.items {
            let n = item.outcome.demos.len();
            writeln!(
                f,
                "{:>4}..{:<4} {} ({} demonstrations)",
                first,
                first + n,
                item.source.path,
                n
            )?;
            first += n;
        }
        write!(
            f,
            "{} demonstrations from {} recordings in {}",
            self.demos,
            self.items.len(),
            self.output.display()
        )
    }
}

/// A recording that gave no demonstration: its error (which summarises the dropped segments) and every
/// segment, printed with `--json` beside the error.
pub struct NothingLeft<'a> {
    /// The recording.
    pub input: &'a Path,
    /// The error as printed.
    pub error: String,
    /// Every segment it was cut into.
    pub dropped: &'a Dropped,
}

impl NothingLeft<'_> {
    /// The `--json` object.
    pub fn json(&self) -> Value {
        json!({ "input": self.input.display().to_string(), "ok": false, "error": self.error,
            "dropped": self.dropped.segments })
    }
}

/// The error as printed.
impl fmt::Display for NothingLeft<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.error)
    }
}

/// The error of a failed recording of a batch, naming the recording once (most errors name it already).
pub fn naming(input: &Path, error: String) -> String {
    let name = input.display().to_string();
    if error.contains(&name) {
        error
    } else {
        format!("{name}: {error}")
    }
}
