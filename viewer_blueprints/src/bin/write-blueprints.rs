//! Writes every cdsp layout as an `.rbl` file (by default into `viewer_blueprints/`, where they are
//! committed). The `blueprint_files` test fails when the committed files no longer match the code.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

use anyhow::Context;
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use viewer_blueprints::{write_rbl, Layout};

/// Write cdsp's Rerun blueprints (ingest, learn, replay, baxter) as `.rbl` files.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Directory to write `<layout>.rbl` into (must exist).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR")))]
    out_dir: PathBuf,
    #[command(flatten)]
    log: cli::LogArgs,
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.log.init();
    cli::exit_status(write_all(&args))
}

fn write_all(args: &Args) -> anyhow::Result<ExitCode> {
    for layout in Layout::ALL {
        let path = args.out_dir.join(layout.file_name());
        write_rbl(layout, &path).with_context(|| format!("writing {}", path.display()))?;
        tracing::info!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
