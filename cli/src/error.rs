//! Printing an error and choosing the exit status.

use crate::usage::USAGE;
use std::process::ExitCode;

/// Exit status of a run that failed on its input, its options' values or an output.
pub const FAILURE: u8 = 1;

/// `e` and its causes on one line, separated by `: `, each cause named once (`contract::error_text`, which the
/// Python package's messages use too).
pub fn error_text(e: &anyhow::Error) -> String {
    contract::error_text(e.as_ref())
}

/// `e` with the tool's own hint after its message (`what is wrong; hint`): what a library says is wrong,
/// the tool says what to do about it, e.g. the option that allows what was refused. `e` stays the cause.
pub fn with_hint<E>(e: E, hint: &str) -> anyhow::Error
where
    E: std::error::Error + Send + Sync + 'static,
{
    let text = format!("{e}; {hint}");
    anyhow::Error::new(e).context(text)
}

/// The exit status an error gives: [`USAGE`] for a [`UsageError`](crate::UsageError) anywhere in its
/// chain, else [`FAILURE`].
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<crate::UsageError>()) {
        USAGE
    } else {
        FAILURE
    }
}

/// The exit status of a tool's `main`: the run's own on success; on an error, prints `error: ` and
/// [`error_text`] to stderr and returns [`exit_code`].
pub fn exit_status(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_text(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    /// A library error that both prints its source and returns it, as thiserror's `{source}` does.
    #[derive(Debug)]
    struct CannotRead(std::io::Error);
    impl std::fmt::Display for CannotRead {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "cannot read missing.mcap: {}", self.0)
        }
    }
    impl std::error::Error for CannotRead {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    fn missing() -> std::io::Error {
        std::io::Error::from(std::io::ErrorKind::NotFound)
    }

    #[test]
    fn a_source_printed_by_its_error_is_not_repeated() {
        let e = anyhow::Error::new(CannotRead(missing())).context("cannot load model missing.mcap");
        let text = error_text(&e);
        assert_eq!(text.matches("entity not found").count(), 1, "{text}");
        assert_eq!(
            text,
            "cannot load model missing.mcap: cannot read missing.mcap: entity not found"
        );
    }

    #[test]
    fn distinct_causes_are_all_kept() {
        let e = Err::<(), _>(missing())
            .context("reading demos.mcap")
            .context("fitting")
            .unwrap_err();
        assert_eq!(
            error_text(&e),
            "fitting: reading demos.mcap: entity not found"
        );
    }

    #[test]
    fn usage_errors_exit_2_with_or_without_context_and_others_1() {
        let e = crate::usage("--list shows one recording").context("ingesting");
        assert_eq!(exit_code(&e), USAGE);
        assert_eq!(error_text(&e), "ingesting: --list shows one recording");
        assert_eq!(exit_code(&anyhow::Error::new(missing())), FAILURE);
    }

    #[test]
    fn a_hint_follows_the_message_once() {
        let e = with_hint(CannotRead(missing()), "give another file");
        assert_eq!(
            error_text(&e),
            "cannot read missing.mcap: entity not found; give another file"
        );
        assert!(e.chain().any(|c| c.is::<CannotRead>()));
    }

    #[test]
    fn a_context_that_its_cause_repeats_gives_way_to_it() {
        let e = anyhow::anyhow!("x.bag: no demonstration").context("x.bag");
        assert_eq!(error_text(&e), "x.bag: no demonstration");
        let e = anyhow::anyhow!("x.bag").context("x.bag: no demonstration");
        assert_eq!(error_text(&e), "x.bag: no demonstration");
    }
}
