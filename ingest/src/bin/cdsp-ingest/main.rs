//! `cdsp-ingest`: a recording (ROS bag, skeleton export, LASA .mat) in, `demos.mcap` out.
//! A thin CLI over the library: `args` parses the command line; this file runs the three modes (one file, one
//! file per recording, one merged file) with `ingest::job` and prints `ingest::summary`'s reports.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

mod args;

use anyhow::{anyhow, bail, Context, Result};
use args::{Cli, Mode};
use cli::progress::ProgressBar;
use contract::AtomicOutput;
use ingest::job::{self, Ingested, Job, JobError};
use ingest::listing::{Listing, TrackSummary};
use ingest::pipeline::Dropped;
use ingest::summary::{self, FileOutcome, Merged, NothingLeft, PerInput, Single};
use ingest::{batch, sources};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::mpsc::RecvTimeoutError;
use std::time::{Duration, Instant};

// Reading a bag allocates and frees each piece's samples on worker threads; glibc's allocator hands
// such memory back to the kernel and faults it in again, window after window.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    cli::remove_outputs_on_interrupt();
    let cli: Cli = cli::parse();
    cli.log.init();
    cli::exit_status(run(&cli))
}

fn run(cli: &Cli) -> Result<ExitCode> {
    if cli.list {
        let [input] = cli.inputs.as_slice() else {
            return Err(cli::usage("--list shows one recording; give just one"));
        };
        let recording = reading(input, || {
            job::read::<TrackSummary>(input, &cli.options.source_options(true))
        })?;
        let listing = Listing::of(input, &recording);
        cli::print(cli.json, &serde_json::to_value(&listing)?, &listing)?;
        return Ok(ExitCode::SUCCESS);
    }
    let settings = |dim| Ok(cli.options.settings(dim));
    let job = |batch| cli.options.job(&settings, batch);
    match cli.mode()? {
        Mode::Single { input, output } => {
            single(cli, &job(false), &input, &output).map(|()| ExitCode::SUCCESS)
        }
        Mode::PerInput { dir } => per_input(cli, &job(true), &dir),
        Mode::Merge { output } => merge(cli, &job(true), &output).map(|()| ExitCode::SUCCESS),
    }
}

fn single(cli: &Cli, job: &Job, input: &Path, output_path: &Path) -> Result<()> {
    // Refuse a bad output before the (possibly long) read; a rosbag2 directory's storage file is an input too.
    let content = sources::content_file(input)?;
    let run = contract::RunOutputs::hold();
    let output = AtomicOutput::create(output_path, &[input, content.as_path()])?;
    let with_viewer = cli.viewer.target().is_some();
    let (item, demos) = reading(input, || {
        job.ingest_into(input, &content, cli.options.skeleton || with_viewer, output)
    })
    .map_err(|e| nothing_left(cli, input, e))?;
    // Opened once the input is hashed: the recording's id follows its contents (reading is quick).
    let layout = viewer_blueprints::Layout::Ingest;
    let name = viewer_blueprints::RecordingName::of_inputs(layout, &[(input, &item.source.sha256)]);
    let viewer = cli
        .viewer
        .open(layout, &name, &[input, content.as_path(), output_path])?;
    item.finish(job, demos)?;
    let outcome = &item.outcome;
    if let Some(viewer) = viewer {
        let recording = item.recording.as_ref().expect("kept for the viewer");
        ingest::viewer::log_ingest(viewer.stream(), recording, outcome)?;
        viewer.finish()?;
        tracing::info!("sent the Rerun recording");
    }
    // demos.mcap and the .rrd appear together, once both are complete.
    run.commit()?;
    tracing::info!(
        "wrote {} demonstrations to {}",
        outcome.demos.len(),
        output_path.display()
    );
    let summary = Single {
        output: output_path,
        item: &item,
    };
    cli::print(cli.json, &summary.json(), &summary)
}

/// A recording that gave no demonstration may have been cut into thousands of segments; the error
/// summarises them. With --json every one is printed on stdout, beside the error; without, the message says
/// so.
fn nothing_left(cli: &Cli, input: &Path, e: JobError) -> anyhow::Error {
    let e = anyhow::Error::new(e);
    let Some(dropped) = e.downcast_ref::<JobError>().and_then(JobError::dropped) else {
        return e;
    };
    let error = cli::error_text(&e);
    if cli.json {
        let failed = NothingLeft {
            input,
            error,
            dropped,
        };
        match cli::print(true, &failed.json(), &failed) {
            Ok(()) => e,
            Err(printing) => printing,
        }
    } else if dropped.segments.len() > Dropped::FIRST {
        let n = dropped.segments.len();
        anyhow!("{error}\n  `cdsp-ingest --json` lists all {n} dropped segments")
    } else {
        e
    }
}

/// One demos file per recording. Every recording is attempted; each failure is reported with its file
/// name, and the exit status is 1 if any failed.
fn per_input(cli: &Cli, job: &Job, dir: &Path) -> Result<ExitCode> {
    let recordings = batch::discover(&cli.inputs, Some(dir))?;
    cli.check_batch(recordings.len())?;
    let jobs = batch::outputs(&recordings, dir)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;

    let bar = batch_bar(jobs.len());
    let results: Vec<Result<Ingested, JobError>> = thread_pool(cli)?.install(|| {
        jobs.par_iter()
            .map(|(input, output)| {
                let result = job.write_demos_file(input, output);
                bar.inc(1);
                result
            })
            .collect()
    });
    bar.finish_and_clear();

    let files = (jobs.iter().zip(results))
        .map(|((input, output), result)| {
            let result = result.map_err(|e| summary::naming(input, cli::error_text(&e.into())));
            match &result {
                Ok(item) => {
                    let n = item.outcome.demos.len();
                    let (i, o) = (input.display(), output.display());
                    tracing::info!("{i} -> {o}: {n} demonstrations");
                }
                Err(error) => tracing::error!("{error}"),
            }
            FileOutcome {
                input,
                output,
                result,
            }
        })
        .collect();
    let summary = PerInput { files };
    cli::print(cli.json, &summary.json(), &summary)?;
    Ok(if summary.failed() == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// Every recording's demonstrations in one file; any failure writes nothing.
fn merge(cli: &Cli, job: &Job, output_path: &Path) -> Result<()> {
    if cli.options.skeleton {
        return Err(cli::usage("--skeleton cannot be combined with --merge: the recordings' skeletons would overlap in time on one /tf"));
    }
    let recordings = batch::discover(&cli.inputs, None)?;
    cli.check_batch(recordings.len())?;
    let contents = recordings
        .iter()
        .map(|r| sources::content_file(r))
        .collect::<Result<Vec<_>, _>>()?;
    let inputs: Vec<&Path> = recordings
        .iter()
        .chain(&contents)
        .map(PathBuf::as_path)
        .collect();
    let output = AtomicOutput::create(output_path, &inputs)?;

    let bar = batch_bar(recordings.len());
    let results: Vec<Result<Ingested, JobError>> = thread_pool(cli)?.install(|| {
        recordings
            .par_iter()
            .zip(&contents)
            .map(|(input, content)| {
                let r = job.ingest(input, content, false);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut items = Vec::new();
    let mut errors = Vec::new();
    for (input, result) in recordings.iter().zip(results) {
        match result {
            Ok(item) => items.push(item),
            Err(e) => {
                let error = summary::naming(input, cli::error_text(&e.into()));
                tracing::error!("{error}");
                errors.push(error);
            }
        }
    }
    if !errors.is_empty() {
        bail!(
            "{} of {} recordings failed, so {} was not written:\n  {}",
            errors.len(),
            recordings.len(),
            output_path.display(),
            errors.join("\n  ")
        );
    }

    let record = job::merged_record(job, &items)?;
    let demos = job::write_merged(output, &items, &record)?;
    tracing::info!(
        "wrote {} demonstrations from {} recordings to {}",
        demos,
        items.len(),
        output_path.display()
    );
    let summary = Merged {
        output: output_path,
        items: &items,
        record: &record,
        demos,
    };
    cli::print(cli.json, &summary.json(), &summary)
}

/// Runs `read` (reading `path`), showing a spinner (on a terminal) if it takes over a second. The source
/// readers report no byte progress, so the spinner shows the file size and elapsed time.
fn reading<T>(path: &Path, read: impl FnOnce() -> T) -> T {
    let started = Instant::now();
    // The reading runs on this thread (its decoding on the thread pool); a second thread shows the
    // spinner if it takes over a second, and is told at once when the reading is done.
    std::thread::scope(|scope| {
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
        let result = read();
        drop(done);
        result
    })
}

/// The pool batch ingest reads recordings on (`--jobs`, default: one thread per core).
fn thread_pool(cli: &Cli) -> Result<rayon::ThreadPool> {
    if cli.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    Ok(rayon::ThreadPoolBuilder::new()
        .num_threads(cli.jobs.unwrap_or(0))
        .build()?)
}

/// Progress over the recordings of a batch.
fn batch_bar(len: usize) -> ProgressBar {
    cli::progress::bar(
        len as u64,
        "{spinner} [{bar:30}] {pos}/{len} recordings [{elapsed}] {msg}",
    )
}
