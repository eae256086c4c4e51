//! One recording through the library (read, cut, hash) and the demos file it gives, shared by the three
//! modes; the spinner shown while a large recording is read; how failures of a batch are reported.

use crate::args::Cli;
use anyhow::{anyhow, bail, Context, Result};
use cli::progress::ProgressBar;
use contract::{AtomicOutput, Ros2McapWriter};
use ingest::pipeline::select::DEFAULT_JOINT;
use ingest::pipeline::Settings;
use ingest::sources::{self, SourceOptions};
use ingest::{IngestRecord, Outcome, Recording, SampleStore, SourceRef};
use serde_json::json;
use std::panic::AssertUnwindSafe;
use std::path::Path;
use std::sync::mpsc::RecvTimeoutError;
use std::time::{Duration, Instant};

/// One recording read and cut into demonstrations.
pub struct Ingested {
    pub source: SourceRef,
    pub dim: usize,
    pub settings: Settings,
    pub outcome: Outcome,
    /// Kept only when the skeleton is written or a viewer shown; recordings can be large.
    pub recording: Option<Recording>,
}

/// A recording's demos file whose demonstrations are written, not yet its `cdsp.ingest` record
/// ([`Ingested::finish`]).
pub struct DemosOutput(Ros2McapWriter<AtomicOutput>);

/// Reads `input`, cuts it into demonstrations and hashes it.
pub fn ingest_one(
    cli: &Cli,
    input: &Path,
    content: &Path,
    keep_recording: bool,
    spinner: bool,
) -> Result<Ingested> {
    ingest_then(cli, input, content, keep_recording, spinner, |_| Ok(())).map(|(item, ())| item)
}

/// [`ingest_one`], writing the demonstrations to `output` while the input is still being hashed (the
/// hash of a large bag takes longer than reading and cutting it); [`Ingested::finish`] completes it.
pub fn ingest_into(
    cli: &Cli,
    input: &Path,
    content: &Path,
    keep_recording: bool,
    spinner: bool,
    output: AtomicOutput,
) -> Result<(Ingested, DemosOutput)> {
    ingest_then(cli, input, content, keep_recording, spinner, |outcome| {
        let mut writer = Ros2McapWriter::new(output)?;
        ingest::write_demo_messages(&mut writer, &outcome.demos)?;
        Ok(DemosOutput(writer))
    })
}

/// Reads, cuts and hashes `input`, doing `then` with the demonstrations beside the hashing.
fn ingest_then<T: Send>(
    cli: &Cli,
    input: &Path,
    content: &Path,
    keep_recording: bool,
    spinner: bool,
    then: impl FnOnce(&Outcome) -> Result<T> + Send,
) -> Result<(Ingested, T)> {
    let options = SourceOptions {
        // Without a skeleton to write or show, only the samples of the joint learnt from are needed.
        only_joint: (!keep_recording).then(|| {
            cli.joint
                .clone()
                .unwrap_or_else(|| DEFAULT_JOINT.to_owned())
        }),
        ..cli.source_options()
    };
    // Hashing a large bag takes about as long as reading it: it runs beside the reading and the pipeline,
    // as a task of the same thread pool, so that the hash and the decoding share the cores rather than
    // three threads two.
    let (sha256, cut) = rayon::join(
        || contract::sha256_file(content),
        || -> Result<_> {
            let recording = if spinner {
                read(input, &options)?
            } else {
                sources::open(input, &options)?
            };
            let settings = cli.settings(recording.dim)?;
            // The pipeline's errors do not name the file (the source readers' do).
            let outcome = ingest::run_pipeline(&recording, &settings)
                .with_context(|| input.display().to_string())?;
            let done = then(&outcome)?;
            Ok((recording, settings, outcome, done))
        },
    );
    let (recording, settings, outcome, done) = cut?;
    let sha256 = sha256.with_context(|| format!("hashing {}", content.display()))?;
    let item = Ingested {
        source: SourceRef {
            path: input.display().to_string(),
            sha256,
            format: recording.format,
        },
        dim: recording.dim,
        settings,
        outcome,
        recording: keep_recording.then_some(recording),
    };
    Ok((item, done))
}

impl Ingested {
    fn settings_json(&self, cli: &Cli) -> Result<serde_json::Value> {
        let mut settings = serde_json::to_value(&self.settings)?;
        settings["topic"] = json!(cli.topic);
        settings["skeleton"] = json!(cli.skeleton);
        Ok(settings)
    }

    /// The `cdsp.ingest` record of a file holding this recording's demonstrations alone.
    pub fn record(&self, cli: &Cli) -> Result<IngestRecord> {
        let report = &self.outcome.report;
        Ok(IngestRecord {
            tool_version: contract::TOOL_VERSION.into(),
            sources: vec![self.source.clone()],
            joint: report.joint.clone(),
            user: report.user.clone(),
            frame_id: report.frame_id.clone(),
            dim: self.dim,
            settings: self.settings_json(cli)?,
            summary: serde_json::to_value(report)?,
        })
    }

    /// Completes `output` ([`ingest_into`]): the record, and with --skeleton the chosen person's raw
    /// skeleton.
    pub fn finish(&self, cli: &Cli, output: DemosOutput) -> Result<()> {
        let DemosOutput(mut writer) = output;
        ingest::write_ingest_record(&mut writer, &self.record(cli)?)?;
        if let (true, Some(recording)) = (cli.skeleton, &self.recording) {
            let person: Vec<&ingest::Track> = recording
                .tracks
                .iter()
                .filter(|t| t.user == self.outcome.report.user)
                .collect();
            ingest::write_skeleton(&mut writer, &person)?;
        }
        writer.finish()?.commit()?;
        Ok(())
    }
}

/// A recording that gave no demonstration may have been cut into thousands of segments; the error
/// summarises them. With --json every one is printed on stdout, beside the error; without, the message says
/// so.
pub fn nothing_left(cli: &Cli, input: &Path, e: anyhow::Error) -> anyhow::Error {
    let Some(ingest::PipelineError::NothingLeft(dropped)) = e.downcast_ref() else {
        return e;
    };
    if cli.json {
        let failed = json!({ "input": input.display().to_string(), "ok": false,
            "error": cli::error_text(&e), "dropped": dropped.segments });
        println!("{failed:#}");
        e
    } else if dropped.segments.len() > ingest::pipeline::Dropped::FIRST {
        let n = dropped.segments.len();
        anyhow!(
            "{}\n  `cdsp-ingest --json` lists all {n} dropped segments",
            cli::error_text(&e)
        )
    } else {
        e
    }
}

/// The error of a failed recording of a batch, naming the recording once (most errors name it already).
pub fn failure(input: &Path, e: &anyhow::Error) -> String {
    let text = cli::error_text(e);
    let name = input.display().to_string();
    if text.contains(&name) {
        text
    } else {
        format!("{name}: {text}")
    }
}

/// The `cdsp.ingest` record of a merged file (`formats::merge`), after checking that the recordings give the
/// same joint, frame and dimension.
pub fn merged_record(cli: &Cli, items: &[Ingested]) -> Result<IngestRecord> {
    let first = items
        .first()
        .ok_or_else(|| anyhow!("no recordings to merge"))?;
    let r0 = &first.outcome.report;
    for item in &items[1..] {
        let r = &item.outcome.report;
        for (what, a, b) in [
            ("joint", &r0.joint, &r.joint),
            ("frame", &r0.frame_id, &r.frame_id),
        ] {
            if a != b {
                bail!(
                    "cannot merge: {} gives {what} {a:?} but {} gives {b:?}",
                    first.source.path,
                    item.source.path
                );
            }
        }
        if item.dim != first.dim {
            bail!(
                "cannot merge: {} is {}-D but {} is {}-D",
                first.source.path,
                first.dim,
                item.source.path,
                item.dim
            );
        }
    }
    let records = items
        .iter()
        .map(|i| i.record(cli))
        .collect::<Result<Vec<_>>>()?;
    let parts: Vec<formats::merge::Part> = items
        .iter()
        .zip(&records)
        .map(|(i, record)| formats::merge::Part {
            origin: formats::merge::Origin::Recording(i.source.clone()),
            demos: i.outcome.demos.len(),
            record,
        })
        .collect();
    formats::merge::merge(&parts).ok_or_else(|| anyhow!("no recordings to merge"))
}

/// Reads the recording on a worker thread, showing a spinner (on a terminal) if it takes over a second.
/// The source readers report no byte progress, so the spinner shows the file size and elapsed time.
/// The samples go into `S` (every sample, or for `--list` a summary of each track).
pub fn read<S: SampleStore>(path: &Path, options: &SourceOptions) -> Result<Recording<S>> {
    let started = Instant::now();
    // The reading runs on this thread (its decoding on the thread pool); a second thread shows the
    // spinner if it takes over a second, and is told at once when the reading is done.
    let recording = std::thread::scope(|scope| {
        let (done, finished) = std::sync::mpsc::channel::<()>();
        scope.spawn(move || {
            if let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(Duration::from_secs(1)) {
                let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
                let bar = cli::progress::spinner("{spinner} {msg} [{elapsed}]")
                    .with_elapsed(started.elapsed())
                    .with_message(format!(
                        "reading {} ({:.1} MB)",
                        path.display(),
                        size as f64 / 1e6
                    ));
                bar.enable_steady_tick(Duration::from_millis(100));
                let _ = finished.recv();
                bar.finish_and_clear();
            }
        });
        let recording =
            std::panic::catch_unwind(AssertUnwindSafe(|| sources::open_into(path, options)))
                .map_err(|_| anyhow!("the reader of {} crashed", path.display()));
        drop(done);
        recording
    })??;
    tracing::info!(
        "read {} ({}, {} tracks) in {:.2} s",
        path.display(),
        recording.format,
        recording.tracks.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(recording)
}

/// The pool batch ingest reads recordings on (`--jobs`, default: one thread per core).
pub fn thread_pool(cli: &Cli) -> Result<rayon::ThreadPool> {
    if cli.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    Ok(rayon::ThreadPoolBuilder::new()
        .num_threads(cli.jobs.unwrap_or(0))
        .build()?)
}

/// Progress over the recordings of a batch.
pub fn batch_bar(len: usize) -> ProgressBar {
    cli::progress::bar(
        len as u64,
        "{spinner} [{bar:30}] {pos}/{len} recordings [{elapsed}] {msg}",
    )
}

/// What `--merge` prints: the range of demonstrations each recording gave (`--json`: the merged summary).
pub fn print_merged(
    cli: &Cli,
    output_path: &Path,
    items: &[Ingested],
    record: &IngestRecord,
    demos: usize,
) -> Result<()> {
    if cli.json {
        let summary = json!({ "mode": "merged", "output": output_path.display().to_string(), "sources": record.sources,
            "demos": demos, "inputs": record.summary["merged"] });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        let mut first = 0;
        for item in items {
            let n = item.outcome.demos.len();
            println!(
                "{:>4}..{:<4} {} ({} demonstrations)",
                first,
                first + n,
                item.source.path,
                n
            );
            first += n;
        }
        println!(
            "{} demonstrations from {} recordings in {}",
            demos,
            items.len(),
            output_path.display()
        );
    }
    Ok(())
}
