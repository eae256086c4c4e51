//! `cdsp-ingest`: a recording (ROS bag, skeleton export, LASA .mat) in, `demos.mcap` out.
//! A thin CLI over the library: `sources::open` → `pipeline::run` → `write_demos`; `args` parses the
//! command line, `job` runs one recording, this file the three modes.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

mod args;
mod job;

use anyhow::{bail, Context, Result};
use args::{Cli, Mode};
use contract::{AtomicOutput, Ros2McapWriter};
use ingest::batch;
use ingest::listing::{Listing, TrackSummary};
use ingest::sources;
use job::{
    batch_bar, failure, ingest_into, ingest_one, merged_record, nothing_left, print_merged, read,
    thread_pool, Ingested,
};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
        let recording = read::<TrackSummary>(input, &cli.source_options())?;
        let listing = Listing::of(input, &recording);
        cli::print(cli.json, &serde_json::to_value(&listing)?, &listing)?;
        return Ok(ExitCode::SUCCESS);
    }
    match cli.mode()? {
        Mode::Single { input, output } => single(cli, &input, &output).map(|()| ExitCode::SUCCESS),
        Mode::PerInput { dir } => per_input(cli, &dir),
        Mode::Merge { output } => merge(cli, &output).map(|()| ExitCode::SUCCESS),
    }
}

fn single(cli: &Cli, input: &Path, output_path: &Path) -> Result<()> {
    // Refuse a bad output before the (possibly long) read; a rosbag2 directory's storage file is an input too.
    let content = sources::content_file(input)?;
    let run = contract::RunOutputs::hold();
    let output = AtomicOutput::create(output_path, &[input, content.as_path()])?;
    let with_viewer = cli.viewer.target().is_some();
    let (item, demos) = ingest_into(
        cli,
        input,
        &content,
        cli.skeleton || with_viewer,
        true,
        output,
    )
    .map_err(|e| nothing_left(cli, input, e))?;
    // Opened once the input is hashed: the recording's id follows its contents (reading is quick).
    let layout = viewer_blueprints::Layout::Ingest;
    let name = viewer_blueprints::RecordingName::of_inputs(layout, &[(input, &item.source.sha256)]);
    let viewer = cli
        .viewer
        .open(layout, &name, &[input, content.as_path(), output_path])?;
    item.finish(cli, demos)?;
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

    if cli.json {
        let summary = json!({ "output": output_path.display().to_string(), "source": item.source, "report": outcome.report });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{}", outcome.report);
    }
    Ok(())
}

/// One demos file per recording. Every recording is attempted; each failure is reported with its file
/// name, and the exit status is 1 if any failed.
fn per_input(cli: &Cli, dir: &Path) -> Result<ExitCode> {
    let recordings = batch::discover(&cli.inputs, Some(dir))?;
    cli.check_batch(recordings.len())?;
    let jobs = batch::outputs(&recordings, dir)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;

    let bar = batch_bar(jobs.len());
    let results: Vec<Result<Ingested>> = thread_pool(cli)?.install(|| {
        jobs.par_iter()
            .map(|(input, output)| {
                let result = (|| {
                    let content = sources::content_file(input)?;
                    let out = AtomicOutput::create(output, &[input.as_path(), content.as_path()])?;
                    let (item, demos) =
                        ingest_into(cli, input, &content, cli.skeleton, false, out)?;
                    item.finish(cli, demos)?;
                    Ok(item)
                })();
                bar.inc(1);
                result
            })
            .collect()
    });
    bar.finish_and_clear();

    let mut files = Vec::new();
    let mut failed = 0;
    for ((input, output), result) in jobs.iter().zip(&results) {
        match result {
            Ok(item) => {
                tracing::info!(
                    "{} -> {}: {} demonstrations",
                    input.display(),
                    output.display(),
                    item.outcome.demos.len()
                );
                files.push(json!({ "input": input.display().to_string(), "output": output.display().to_string(),
                    "ok": true, "source": item.source, "demos": item.outcome.demos.len() }));
            }
            Err(e) => {
                failed += 1;
                tracing::error!("{}", failure(input, e));
                files.push(json!({ "input": input.display().to_string(), "output": output.display().to_string(),
                    "ok": false, "error": failure(input, e) }));
            }
        }
    }
    if cli.json {
        let summary = json!({ "mode": "per-input", "files": files, "succeeded": jobs.len() - failed, "failed": failed });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        for ((input, output), result) in jobs.iter().zip(&results) {
            match result {
                Ok(item) => println!(
                    "ok      {} -> {} ({} demonstrations)",
                    input.display(),
                    output.display(),
                    item.outcome.demos.len()
                ),
                Err(e) => println!("FAILED  {}", failure(input, e)),
            }
        }
        println!(
            "{} of {} recordings ingested",
            jobs.len() - failed,
            jobs.len()
        );
    }
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// Every recording's demonstrations in one file; any failure writes nothing.
fn merge(cli: &Cli, output_path: &Path) -> Result<()> {
    if cli.skeleton {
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
    let results: Vec<Result<Ingested>> = thread_pool(cli)?.install(|| {
        recordings
            .par_iter()
            .zip(&contents)
            .map(|(input, content)| {
                let r = ingest_one(cli, input, content, false, false);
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
                tracing::error!("{}", failure(input, &e));
                errors.push(failure(input, &e));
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

    let record = merged_record(cli, &items)?;
    let demos: Vec<ingest::Demonstration> = items
        .iter()
        .flat_map(|i| i.outcome.demos.iter().cloned())
        .collect();
    let mut writer = Ros2McapWriter::new(output)?;
    ingest::write_demos(&mut writer, &demos, &record)?;
    writer.finish()?.commit()?;
    tracing::info!(
        "wrote {} demonstrations from {} recordings to {}",
        demos.len(),
        items.len(),
        output_path.display()
    );
    print_merged(cli, output_path, &items, &record, demos.len())
}
