//! Usage errors: a command line that cannot be run as given, whatever its input files hold. They exit with
//! [`USAGE`] (2), as clap's own do (an unknown option, a value that does not parse, a missing argument,
//! options that conflict). [`parse`] adds each tool's rules that clap's derive cannot say
//! ([`CheckedArgs::check`]: an option that does not apply to the model or mode chosen), and [`usage`] marks
//! one found later (e.g. once a directory was found to hold several recordings).

use clap::error::{ContextKind, ContextValue, ErrorKind};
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

/// An unknown option that is one of another subcommand's (or of the tool's own, given after a subcommand):
/// clap's error, with the tip that names where the option belongs in place of its guesses.
fn naming_its_owner(mut e: clap::Error, command: &Command) -> clap::Error {
    if e.kind() != ErrorKind::UnknownArgument {
        return e;
    }
    let Some(ContextValue::String(given)) = e.get(ContextKind::InvalidArg) else {
        return e;
    };
    let flag = given.split('=').next().unwrap_or_default().to_string();
    let Some(long) = flag.strip_prefix("--") else {
        return e;
    };
    let has = |c: &Command| {
        c.get_arguments()
            .any(|a| a.get_long() == Some(long) && !a.is_global_set())
    };
    let tool = command.get_name();
    let mut owners: Vec<String> = Vec::new();
    if has(command) {
        owners.push(format!("'{tool}' without a subcommand"));
    }
    for sub in command.get_subcommands().filter(|s| has(s)) {
        owners.push(format!("'{tool} {}'", sub.get_name()));
    }
    if owners.is_empty() {
        return e;
    }
    let tip = format!("{flag} applies only to {}", owners.join(" and "));
    e.remove(ContextKind::SuggestedArg);
    e.insert(
        ContextKind::Suggested,
        ContextValue::StyledStrs(vec![tip.into()]),
    );
    e
}

/// [`parse`] of `args` (the program's name first): the error [`parse`] would print and exit with.
pub fn try_parse_from<C, I, T>(args: I) -> Result<C, clap::Error>
where
    C: CheckedArgs,
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let mut command = C::command();
    let matches = command
        .try_get_matches_from_mut(args)
        .map_err(|e| naming_its_owner(e, &command))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A tool with a mode, an option of one mode and a subcommand with an option of its own.
    #[derive(clap::Parser)]
    #[command(name = "toy", args_conflicts_with_subcommands = true)]
    struct Toy {
        #[command(subcommand)]
        command: Option<Sub>,
        #[arg(long, value_enum, default_value = "a")]
        mode: Mode,
        /// Mode a only.
        #[arg(long, default_value_t = 1)]
        fast: u32,
    }

    #[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
    enum Mode {
        A,
        B,
    }

    #[derive(clap::Subcommand)]
    enum Sub {
        Show {
            #[arg(long)]
            deep: bool,
        },
    }

    impl CheckedArgs for Toy {
        fn check(&self, given: &Given) -> Result<(), String> {
            given.only_for(&["fast"], self.mode == Mode::A, "--mode a", "--mode b")
        }
    }

    fn parse(args: &[&str]) -> Result<Toy, clap::Error> {
        try_parse_from(std::iter::once("toy").chain(args.iter().copied()))
    }

    #[test]
    fn an_option_given_for_another_mode_is_a_usage_error_naming_it() {
        assert!(parse(&["--fast", "2"]).is_ok());
        // Its default is not "given": the other mode runs without it.
        assert!(parse(&["--mode", "b"]).is_ok());
        let e = parse(&["--mode", "b", "--fast", "2"])
            .err()
            .expect("refused");
        assert_eq!(e.exit_code(), i32::from(USAGE));
        assert!(
            e.to_string()
                .contains("--fast applies only to --mode a, not to --mode b"),
            "{e}"
        );
    }

    #[test]
    fn an_option_of_another_subcommand_names_where_it_belongs() {
        let e = parse(&["--deep"]).err().expect("refused");
        assert_eq!(e.exit_code(), i32::from(USAGE));
        assert!(
            e.to_string().contains("--deep applies only to 'toy show'"),
            "{e}"
        );
        let e = parse(&["show", "--fast=3"]).err().expect("refused");
        assert!(
            e.to_string()
                .contains("--fast applies only to 'toy' without a subcommand"),
            "{e}"
        );
    }
}
