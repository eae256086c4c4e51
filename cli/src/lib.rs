//! What cdsp's command-line tools (`cdsp-ingest`, `cdsp-learn`, `cdsp-replay`, `rerun-importer-cdsp`) do the
//! same way, so that a user meets one convention:
//!
//! - [`LogArgs`]: `-q/--quiet` (warnings and errors only, no progress bars) and `-v`/`-vv` (debug, trace);
//!   `RUST_LOG` overrides both;
//! - log lines are coloured only when stderr is a terminal (and `NO_COLOR` is unset), and progress bars
//!   ([`progress`]) are drawn only on a terminal, so a log file or a pipe gets plain text;
//! - [`print()`]: stdout holds either the text lines or, with `--json`, exactly one JSON object;
//! - [`exit_status`]: an error is printed once, as `error: ` and its causes, each named once ([`error_text`]),
//!   and gives exit status 1; a usage error gives 2 ([`USAGE`]: clap's, those of each tool's own rules
//!   ([`parse`], [`CheckedArgs`]) and those found later ([`usage`]));
//! - [`remove_outputs_on_interrupt`]: Ctrl-C or SIGTERM removes the outputs being written and exits with
//!   130 ([`INTERRUPTED`]).

mod error;
mod interrupt;
mod log;
mod output;
pub mod progress;
mod usage;

pub use error::{error_text, exit_code, exit_status, with_hint, FAILURE};
pub use interrupt::{remove_outputs_on_interrupt, INTERRUPTED};
pub use log::LogArgs;
pub use output::print;
pub use usage::{parse, try_parse_from, usage, CheckedArgs, Given, UsageError, USAGE};
