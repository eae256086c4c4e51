//! Writes every cdsp layout as an `.rbl` file (by default into `viewer_blueprints/`, where they are
//! committed). The `blueprint_files` test fails when the committed files no longer match the code.

use anyhow::Context;
use clap::Parser;
use std::path::PathBuf;
use viewer_blueprints::{write_rbl, Layout};

/// Write cdsp's Rerun blueprints (ingest, learn, replay, baxter) as `.rbl` files.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Directory to write `<layout>.rbl` into (must exist).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR")))]
    out_dir: PathBuf,
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .init();
    let args = Args::parse();
    for layout in Layout::ALL {
        let path = args.out_dir.join(layout.file_name());
        write_rbl(layout, &path).with_context(|| format!("writing {}", path.display()))?;
        tracing::info!("wrote {}", path.display());
    }
    Ok(())
}
