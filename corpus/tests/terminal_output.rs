//! What the tools print, the same way for all three (`cli::LogArgs`): off a terminal (a log file, a pipe,
//! CI) plain text, without colour codes or progress bars; on a terminal coloured log lines, unless
//! `NO_COLOR` is set; `-q` leaves warnings and errors only, `-v` adds debug lines. The terminal is a real
//! pseudo-terminal, from util-linux's `script` (in every Debian install).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use testkit::succeeded;

struct Sample {
    _dir: tempfile::TempDir,
    tools: PathBuf,
    bag: PathBuf,
    demos: PathBuf,
    model: PathBuf,
}

fn sample() -> Sample {
    let tools = testkit::build_tools();
    let dir = tempfile::tempdir().unwrap();
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let (demos, model) = (dir.path().join("demos.mcap"), dir.path().join("model.mcap"));
    let s = Sample {
        _dir: dir,
        tools,
        bag,
        demos,
        model,
    };
    succeeded(s.run("cdsp-ingest", &[&s.bag, "-o".as_ref(), &s.demos], &[]));
    succeeded(s.run("cdsp-learn", &[&s.demos, "-o".as_ref(), &s.model], &[]));
    s
}

impl Sample {
    /// `tool args` with stdout and stderr piped, as in a log file.
    fn run(&self, tool: &str, args: &[&Path], env: &[(&str, &str)]) -> Output {
        testkit::output(
            Command::new(self.tools.join(tool))
                .args(args)
                .envs(env.iter().copied())
                .env_remove("RUST_LOG"),
        )
    }

    /// `tool args` on a pseudo-terminal; returns what the terminal showed (stdout and stderr).
    fn on_terminal(&self, tool: &str, args: &[&str], env: &[(&str, &str)]) -> String {
        let command = std::iter::once(self.tools.join(tool).display().to_string())
            .chain(args.iter().map(|a| a.to_string()))
            .collect::<Vec<_>>()
            .join(" ");
        // util-linux `script`, in every Debian install.
        let out = testkit::output(
            Command::new("script")
                .args(["-qec", &command, "/dev/null"])
                .env_remove("RUST_LOG")
                .env_remove("NO_COLOR")
                .envs(env.iter().copied()),
        );
        let shown = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{command}: {shown}");
        shown
    }
}

/// An SGR colour sequence (`ESC [ digits/semicolons m`), what a coloured log line holds.
fn has_colour(s: &str) -> bool {
    s.split('\x1b').skip(1).any(|rest| {
        rest.strip_prefix('[').is_some_and(|seq| {
            let end = seq.find(|c: char| !(c.is_ascii_digit() || c == ';'));
            end.is_some_and(|i| seq[i..].starts_with('m'))
        })
    })
}

fn text(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn off_a_terminal_the_output_is_plain_text() {
    let s = sample();
    let dir = tempfile::tempdir().unwrap();
    let (png, rollouts, model) = (
        dir.path().join("r.png"),
        dir.path().join("r.mcap"),
        dir.path().join("m.mcap"),
    );
    let runs = [
        s.run(
            "cdsp-ingest",
            &[&s.bag, "-o".as_ref(), &dir.path().join("d.mcap")],
            &[],
        ),
        s.run("cdsp-learn", &[&s.demos, "-o".as_ref(), &model], &[]),
        s.run(
            "cdsp-replay",
            &[&s.model, "-o".as_ref(), &rollouts, "--plot".as_ref(), &png],
            &[],
        ),
    ];
    for out in runs {
        let (stdout, stderr) = text(&succeeded(out));
        assert!(stderr.contains(" INFO "), "{stderr}");
        for printed in [&stdout, &stderr] {
            assert!(!printed.contains('\x1b'), "escape codes: {printed:?}");
            // Progress bars redraw their line with carriage returns.
            assert!(!printed.contains('\r'), "a progress bar: {printed:?}");
        }
    }
}

#[test]
fn quiet_keeps_warnings_and_errors_and_verbose_adds_debug_lines() {
    let s = sample();
    let dir = tempfile::tempdir().unwrap();
    let q: &Path = "-q".as_ref();
    let quiet = succeeded(s.run(
        "cdsp-ingest",
        &[&s.bag, "-o".as_ref(), &dir.path().join("d.mcap"), q],
        &[],
    ));
    let (stdout, stderr) = text(&quiet);
    assert_eq!(stderr, "", "-q prints no info lines");
    assert!(
        stdout.contains("rest-to-rest segmentation"),
        "the report still goes to stdout: {stdout}"
    );
    // After a subcommand too, and for every tool.
    let certify = succeeded(s.run("cdsp-learn", &["certify".as_ref(), q, &s.model], &[]));
    assert_eq!(text(&certify).1, "");
    let uncertified = dir.path().join("u.mcap");
    succeeded(s.run(
        "cdsp-learn",
        &[
            &s.demos,
            "--model".as_ref(),
            "paper".as_ref(),
            "--unconstrained".as_ref(),
            "-o".as_ref(),
            &uncertified,
            q,
        ],
        &[],
    ));
    let replay = succeeded(s.run(
        "cdsp-replay",
        &[
            &uncertified,
            "--allow-uncertified".as_ref(),
            "-o".as_ref(),
            &dir.path().join("r.mcap"),
            q,
        ],
        &[],
    ));
    let (_, stderr) = text(&replay);
    assert!(
        stderr.contains(" WARN ") && !stderr.contains(" INFO "),
        "{stderr}"
    );
    let failed = s.run(
        "cdsp-replay",
        &[
            &dir.path().join("missing.mcap"),
            "-o".as_ref(),
            &dir.path().join("x.mcap"),
            q,
        ],
        &[],
    );
    assert_eq!(failed.status.code(), Some(1));
    assert!(
        text(&failed).1.starts_with("error: "),
        "errors stay: {:?}",
        text(&failed).1
    );

    let verbose = succeeded(s.run(
        "cdsp-ingest",
        &[
            &s.bag,
            "-o".as_ref(),
            &dir.path().join("v.mcap"),
            "-v".as_ref(),
        ],
        &[],
    ));
    assert!(text(&verbose).1.contains(" DEBUG "), "{}", text(&verbose).1);
    let both = s.run(
        "cdsp-ingest",
        &[
            &s.bag,
            "-o".as_ref(),
            &dir.path().join("b.mcap"),
            q,
            "-v".as_ref(),
        ],
        &[],
    );
    assert_eq!(both.status.code(), Some(2), "-q and -v conflict");
}

#[test]
fn on_a_terminal_log_lines_are_coloured_unless_no_color() {
    let s = sample();
    let model = s.model.display().to_string();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.mcap").display().to_string();
    let replay = s.on_terminal("cdsp-replay", &[&model, "-o", &out], &[]);
    assert!(has_colour(&replay), "{replay:?}");
    // The rollout spinner draws there too (it redraws its line).
    assert!(
        replay.contains("rollouts (") && replay.contains('\r'),
        "{replay:?}"
    );
    let plain = s.on_terminal("cdsp-replay", &[&model, "-o", &out], &[("NO_COLOR", "1")]);
    assert!(plain.contains("INFO"), "{plain:?}");
    assert!(!has_colour(&plain), "{plain:?}");
}

/// A reader that closes the pipe after the first bytes (`cdsp-learn info --json model.mcap | head -c 1`): the
/// tool stops quietly with status 0 instead of panicking on the broken pipe.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    let s = sample();
    for (tool, args) in [
        ("cdsp-learn", vec!["info", "--json"]),
        ("cdsp-learn", vec!["certify"]),
    ] {
        // A pipe whose reading end is closed: the tool's first write fails with EPIPE.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = testkit::Child::spawn(
            Command::new(s.tools.join(tool))
                .args(&args)
                .arg(&s.model)
                .stdout(writer)
                .stderr(std::process::Stdio::piped()),
            testkit::process::DEADLINE,
        )
        .wait();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{tool} {args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{tool} {args:?}: {stderr}");
    }
}
