//! `rerun-importer-cdsp`: a Rerun external importer for the files cdsp reads.
//!
//! The Rerun viewer runs every executable on PATH named `rerun-importer-*` with the path of a file it is
//! asked to open, and reads an `.rrd` stream from its stdout. An importer that does not handle the file
//! exits with code 66 (`EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE`) and the viewer tries the others.
//! With this on PATH, `rerun kinect.bag` shows the skeleton and the demonstrations cdsp would cut from it,
//! and `rerun model.mcap` also shows the learned model.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

use anyhow::Context;
use clap::Parser;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewer_blueprints::{
    Layout, RecordingName, Target, Viewer, EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE,
};

const NAME: &str = "rerun-importer-cdsp";

/// Rerun importer for cdsp: streams Kinect recordings (ROS bags, rosbag2, CSV/JSON/.skeleton
/// exports, LASA .mat) and cdsp model files to stdout as a Rerun recording.
///
/// Called by the Rerun viewer, not by hand (its stdout is binary). Files it does not handle make it
/// exit with code 66, Rerun's "not mine" code.
#[derive(Parser)]
#[command(name = NAME, version, about)]
struct Args {
    /// The file the viewer was asked to open.
    path: PathBuf,
    /// Application id the viewer suggests. Ignored: cdsp recordings use their stage's application
    /// id (`cdsp-ingest`, `cdsp-learn`) so that the stage's blueprint applies.
    #[arg(long)]
    application_id: Option<String>,
    /// Application id of the recording currently open in the viewer (ignored, see above).
    #[arg(long)]
    opened_application_id: Option<String>,
    /// Recording id to log into, shared with other loaders of the same file.
    #[arg(long)]
    recording_id: Option<String>,
    /// Recording id currently open in the viewer (ignored).
    #[arg(long)]
    opened_recording_id: Option<String>,
    /// Prefix for entity paths. Not supported: cdsp's blueprints name fixed paths; a prefix is
    /// reported on stderr and ignored.
    #[arg(long)]
    entity_path_prefix: Option<String>,
    /// Log everything as static (ignored: cdsp data is inherently temporal).
    #[arg(long = "static")]
    static_: bool,
    /// Timeline values the viewer wants data logged at (`name=value`, ignored: cdsp logs on its own
    /// `sample_time`, `iteration` and `step` timelines).
    #[arg(long = "time_sequence")]
    time_sequence: Vec<String>,
    /// See `--time_sequence`.
    #[arg(long = "time_duration_nanos")]
    time_duration_nanos: Vec<String>,
    /// See `--time_sequence`.
    #[arg(long = "time_timestamp_nanos")]
    time_timestamp_nanos: Vec<String>,
}

/// What the file is, as far as this loader is concerned.
enum Kind {
    /// A recording of a person that ingest reads.
    Recording,
    /// A cdsp model file (an MCAP with the model attachment).
    Model,
}

fn classify(path: &Path) -> Option<Kind> {
    match ingest::sources::detect(path) {
        Ok(ingest::sources::Format::Rosbag2Mcap) => classify_mcap(path),
        Ok(_) => Some(Kind::Recording),
        Err(_) => None,
    }
}

/// Model files get the learn view. cdsp's other outputs (demos, rollouts: a `cdsp.*` metadata
/// record) are left to Rerun's built-in MCAP importer; other MCAP files are rosbag2 recordings.
fn classify_mcap(path: &Path) -> Option<Kind> {
    let file = contract::McapFile::open(path).ok()?;
    let summary = file.summary();
    if summary
        .attachment_indexes
        .iter()
        .any(|a| a.name == contract::topics::MODEL_ATTACHMENT)
    {
        Some(Kind::Model)
    } else if summary
        .metadata_indexes
        .iter()
        .any(|m| m.name.starts_with("cdsp."))
    {
        None
    } else {
        Some(Kind::Recording)
    }
}

fn load_model(args: &Args, name: &RecordingName) -> anyhow::Result<()> {
    let path = &args.path;
    let file = model::ModelFile::read(path)?;
    let viewer = Viewer::open(&Target::Stdout, Layout::Learn, name, &[])?;
    model_viewer::log_model(
        viewer.stream(),
        &file.model,
        &file.demos.demos,
        &file.progress,
    )?;
    viewer.finish()?;
    Ok(())
}

fn load_recording(args: &Args, name: &RecordingName) -> anyhow::Result<()> {
    let recording = ingest::sources::open(&args.path, &Default::default())?;
    // The pipeline's own defaults choose the joint (right_hand, or the only one) and say what exists.
    let settings = ingest::Settings::defaults_for(recording.dim);
    let outcome = ingest::run_pipeline(&recording, &settings)
        .with_context(|| format!("ingesting {}", args.path.display()))?;
    let viewer = Viewer::open(&Target::Stdout, Layout::Ingest, name, &[])?;
    ingest::viewer::log_ingest(viewer.stream(), &recording, &outcome)?;
    viewer.finish()?;
    Ok(())
}

/// How the viewer lists the recording; the id is the viewer's when it passes one (other importers of the
/// same file log into it too).
fn recording_name(args: &Args, layout: Layout) -> anyhow::Result<RecordingName> {
    let name = match &args.recording_id {
        Some(id) => RecordingName::of_inputs(layout, &[(&args.path, "")]).with_id(id.clone()),
        None => {
            let content = ingest::sources::content_file(&args.path)?;
            let sha256 = contract::sha256_file(&content)
                .with_context(|| format!("cannot read {}", content.display()))?;
            RecordingName::of_inputs(layout, &[(&args.path, &sha256)])
        }
    };
    Ok(name)
}

fn main() -> ExitCode {
    // Run by the viewer, which shows its stderr: warnings and errors only.
    cli::LogArgs {
        quiet: true,
        verbose: 0,
    }
    .init();
    let args = Args::parse();
    let Some(kind) = classify(&args.path) else {
        return ExitCode::from(EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE as u8);
    };
    if let Some(prefix) = &args.entity_path_prefix {
        tracing::warn!(
            "--entity-path-prefix {prefix} is ignored: cdsp's blueprints use fixed entity paths"
        );
    }
    let result = match kind {
        Kind::Recording => {
            recording_name(&args, Layout::Ingest).and_then(|name| load_recording(&args, &name))
        }
        Kind::Model => {
            recording_name(&args, Layout::Learn).and_then(|name| load_model(&args, &name))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{NAME}: error: {}", cli::error_text(&e));
            ExitCode::from(cli::FAILURE)
        }
    }
}

#[cfg(test)]
mod tests;
