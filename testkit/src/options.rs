//! Every option of a tool checked: each argument of its clap `Command` (and of each subcommand) has an
//! [`OptionCase`] saying in which command line it is accepted and, where it applies only with some other
//! choices (a `--model`, a mode, a subcommand), one in which it is refused as a usage error. The list of
//! arguments comes from the `Command` itself, so an option added without an entry fails the test.

use std::collections::BTreeSet;

/// One argument of a tool, and what its command line does with it.
pub struct OptionCase {
    /// The subcommand it belongs to; `""` for the tool itself (and for its global options).
    pub subcommand: &'static str,
    /// The argument's id: its field's name, or clap's `help` and `version`.
    pub id: &'static str,
    /// A command line (without the program's name) that gives the argument and is accepted: parsed and
    /// checked without a usage error (`--help` and `--version` print and exit with 0).
    pub accepted: &'static [&'static str],
    /// For an argument that applies only with some choices: a command line that gives it with another
    /// choice, and text the usage error (exit status 2) must hold: what the argument belongs to.
    pub refused: Option<(&'static [&'static str], &'static str)>,
}

impl OptionCase {
    /// `id` of `subcommand` (`""`: the tool's own), accepted in the command line `argv`.
    pub const fn accepted(
        subcommand: &'static str,
        id: &'static str,
        argv: &'static [&'static str],
    ) -> Self {
        Self {
            subcommand,
            id,
            accepted: argv,
            refused: None,
        }
    }

    /// The same, refused in `argv` with a usage error that names `belongs` (what the option belongs to).
    pub const fn refused_in(self, argv: &'static [&'static str], belongs: &'static str) -> Self {
        Self {
            refused: Some((argv, belongs)),
            ..self
        }
    }
}

/// `(subcommand, id)` of every argument of `command`: the tool's own (with the global ones) and each
/// subcommand's, the globals it inherits left out.
fn arguments(command: &mut clap::Command) -> BTreeSet<(String, String)> {
    command.build();
    let mut all = BTreeSet::new();
    let mut globals = BTreeSet::new();
    for arg in command.get_arguments() {
        all.insert((String::new(), arg.get_id().to_string()));
        if arg.is_global_set() {
            globals.insert(arg.get_id().to_string());
        }
    }
    for sub in command.get_subcommands() {
        for arg in sub.get_arguments() {
            let id = arg.get_id().to_string();
            if !globals.contains(&id) {
                all.insert((sub.get_name().to_string(), id));
            }
        }
    }
    all
}

/// How `id` is written on a command line, if it is an option (`--long`, or `-s` without a long name).
fn spelling(command: &clap::Command, subcommand: &str, id: &str) -> Option<Vec<String>> {
    let owner = match subcommand {
        "" => command,
        name => command.find_subcommand(name)?,
    };
    let arg = owner.get_arguments().find(|a| a.get_id() == id)?;
    let mut forms: Vec<String> = Vec::new();
    if let Some(long) = arg.get_long() {
        forms.push(format!("--{long}"));
        forms.extend(
            arg.get_all_aliases()
                .into_iter()
                .flatten()
                .map(|a| format!("--{a}")),
        );
    }
    if let Some(short) = arg.get_short() {
        forms.push(format!("-{short}"));
    }
    (!forms.is_empty()).then_some(forms)
}

/// Whether `argv` gives the option written as one of `forms` (`--x`, `--x=v`, `-x`, `-vv`).
fn gives(argv: &[&str], forms: &[String]) -> bool {
    argv.iter().any(|a| {
        forms.iter().any(|f| {
            a == f
                || a.starts_with(&format!("{f}="))
                || (f.len() == 2 && !a.starts_with("--") && a.starts_with(f.as_str()))
        })
    })
}

/// Checks that `cases` hold one entry per argument of `command` and that `parse` (the tool's parsing and
/// checks of an argument list, program name first) accepts and refuses each command line as its entry
/// says. Panics with every problem found.
pub fn check_every_option(
    program: &str,
    mut command: clap::Command,
    cases: &[OptionCase],
    parse: impl Fn(Vec<String>) -> Result<(), clap::Error>,
) {
    let arguments = arguments(&mut command);
    let listed: BTreeSet<(String, String)> = cases
        .iter()
        .map(|c| (c.subcommand.to_string(), c.id.to_string()))
        .collect();
    let mut problems = Vec::new();
    for (sub, id) in arguments.difference(&listed) {
        problems.push(format!("no entry for argument `{id}` of `{program} {sub}`"));
    }
    for (sub, id) in listed.difference(&arguments) {
        problems.push(format!(
            "entry for `{id}` of `{program} {sub}`, which has no such argument"
        ));
    }
    if listed.len() != cases.len() {
        problems.push("an argument has two entries".into());
    }
    let run = |argv: &[&str]| {
        let args = std::iter::once(program)
            .chain(argv.iter().copied())
            .map(String::from)
            .collect();
        parse(args)
    };
    for case in cases {
        let forms = spelling(&command, case.subcommand, case.id);
        let mut lines = vec![case.accepted];
        lines.extend(case.refused.map(|(argv, _)| argv));
        for argv in lines {
            if forms.as_ref().is_some_and(|f| !gives(argv, f)) {
                problems.push(format!("`{}`: {argv:?} does not give it", case.id));
            }
        }
        match run(case.accepted) {
            Ok(()) => {}
            Err(e) if e.exit_code() == 0 => {}
            Err(e) => problems.push(format!(
                "`{}`: {:?} is refused (exit {}): {e}",
                case.id,
                case.accepted,
                e.exit_code()
            )),
        }
        if let Some((argv, belongs)) = case.refused {
            match run(argv) {
                Ok(()) => problems.push(format!("`{}`: {argv:?} is accepted", case.id)),
                Err(e) if e.exit_code() != 2 || !e.to_string().contains(belongs) => {
                    problems.push(format!(
                        "`{}`: {argv:?} exits with {}, not 2 naming {belongs:?}: {e}",
                        case.id,
                        e.exit_code()
                    ))
                }
                Err(_) => {}
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
