//! Usage errors: a command line that cannot be run as given, whatever its input files hold. They exit with
//! [`USAGE`] (2), as clap's own do (an unknown option, a value that does not parse, a missing argument,
//! options that conflict). [`parse`] adds each tool's rules that clap's derive cannot say
//! ([`CheckedArgs::check`]: an option that does not apply to the model or mode chosen), and [`usage`] marks
//! one found later (e.g. once a directory was found to hold several recordings).

use clap::error::ErrorKind;
use clap::parser::ValueSource;
use clap::{ArgMatches, Command};
use std::ffi::OsString;

/// Exit status of a usage error, clap's.
pub const USAGE: u8 = 2;

/// A usage error found after parsing; [`crate::exit_status`] gives it exit status [`USAGE`].
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(String);

/// A usage error: `message` says what is wrong with the command line (and how to say it instead).
pub fn usage(message: impl std::fmt::Display) -> anyhow::Error {
    UsageError(message.to_string()).into()
}

/// A tool's arguments with the rules clap's derive cannot say.
pub trait CheckedArgs: clap::Parser {
    /// Refuses a command line the tool cannot run, with the message to print; `given` tells the options
    /// given on the command line from those left at their defaults.
    fn check(&self, given: &Given) -> Result<(), String>;
}

/// Which arguments a command line gave, for [`CheckedArgs::check`].
pub struct Given<'a> {
    command: &'a Command,
    matches: &'a ArgMatches,
}

impl Given<'_> {
    /// Whether the argument `id` (its field's name) was given on the command line, rather than left at its
    /// default.
    pub fn has(&self, id: &str) -> bool {
        self.matches.value_source(id) == Some(ValueSource::CommandLine)
    }

    /// Refuses each of the options `ids` given on the command line unless `applies`: they belong to `to`
    /// (e.g. `--model warp`), which the command line did not choose (`here`, e.g. `--model auto`).
    pub fn only_for(
        &self,
        ids: &[&str],
        applies: bool,
        to: &str,
        here: &str,
    ) -> Result<(), String> {
        match ids.iter().find(|id| !applies && self.has(id)) {
            Some(id) => Err(format!(
                "{} applies only to {to}, not to {here}",
                self.flag(id)
            )),
            None => Ok(()),
        }
    }

    /// The argument `id` as a user writes it: `--long`, `-s`, or `<VALUE>` for a positional one.
    pub fn flag(&self, id: &str) -> String {
        let arg = self.command.get_arguments().find(|a| a.get_id() == id);
        match arg {
            Some(a) => match (a.get_long(), a.get_short()) {
                (Some(long), _) => format!("--{long}"),
                (None, Some(short)) => format!("-{short}"),
                (None, None) => match a.get_value_names().and_then(|v| v.first()) {
                    Some(name) => format!("<{name}>"),
                    None => format!("<{id}>"),
                },
            },
            None => id.to_string(),
        }
    }
}

/// Parses the process's arguments: a usage error (clap's, or [`CheckedArgs::check`]'s) is printed with the
/// usage and exits with [`USAGE`]; `--help` and `--version` print and exit with 0.
pub fn parse<C: CheckedArgs>() -> C {
    try_parse_from(std::env::args_os()).unwrap_or_else(|e| e.exit())
}

/// [`parse`] of `args` (the program's name first): the error [`parse`] would print and exit with.
pub fn try_parse_from<C, I, T>(args: I) -> Result<C, clap::Error>
where
    C: CheckedArgs,
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let mut command = C::command();
    let matches = command.try_get_matches_from_mut(args)?;
    let parsed = C::from_arg_matches(&matches).map_err(|e| e.format(&mut command))?;
    let given = Given {
        command: &command,
        matches: &matches,
    };
    match parsed.check(&given) {
        Ok(()) => Ok(parsed),
        Err(message) => Err(command.error(ErrorKind::ArgumentConflict, message)),
    }
}
