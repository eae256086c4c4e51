//! Log verbosity and colour.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use tracing_subscriber::EnvFilter;

/// Set by [`LogArgs::init`] with `--quiet`: progress bars stay hidden even on a terminal.
static QUIET: AtomicBool = AtomicBool::new(false);

pub(crate) fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// `-q` / `-v`, flattened into each tool's clap parser (and valid after any subcommand).
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct LogArgs {
    /// Print only warnings and errors on stderr, and no progress bars.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// More log output on stderr: -v debug, -vv trace (RUST_LOG, e.g. RUST_LOG=ingest=debug, overrides both).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

impl LogArgs {
    /// The level of every log line shown.
    pub fn level(&self) -> &'static str {
        match (self.quiet, self.verbose) {
            (true, _) => "warn",
            (false, 0) => "info",
            (false, 1) => "debug",
            (false, _) => "trace",
        }
    }

    /// Installs the logger: to stderr, at [`LogArgs::level`] unless `RUST_LOG` says otherwise, coloured only
    /// on a terminal.
    pub fn init(&self) {
        QUIET.store(self.quiet, Ordering::Relaxed);
        let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| self.level().into());
        tracing_subscriber::fmt()
            .with_writer(std::io::stderr)
            .with_ansi(colour())
            .with_env_filter(filter)
            .init();
    }
}

/// Colour codes only for a person at a terminal who has not asked for none (https://no-color.org).
fn colour() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}
