//! The bad-input corpus (tests/corpus/cases.toml): every case runs a built cdsp tool on a broken input
//! and checks the exit code, the error message, the absence of a panic, that the error is printed once,
//! names each cause once and holds no terminal colour codes (stderr is a pipe here), that no output (nor
//! a `.partial` temporary) is left behind, and that the inputs are unchanged.
//!
//! The binaries are built here with the same cargo and profile as this test, because a test cannot name
//! another package's binaries (`CARGO_BIN_EXE_*` only covers its own); the broken binary inputs are
//! written by tests/corpus/make_corpus.py from the sample bag and from files the tools write.

use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

#[derive(Deserialize)]
struct Manifest {
    case: Vec<Case>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    tool: String,
    args: Vec<String>,
    exit: i32,
    stderr: String,
    /// `[from, to]`: a file copied before the run (e.g. an input inside the output directory).
    #[serde(default)]
    setup_copy: Option<[String; 2]>,
}

/// No case needs more than a few seconds; a hang is a failure, not a stuck CI job.
const CASE_TIMEOUT: Duration = Duration::from_secs(120);

fn root() -> PathBuf {
    testkit::workspace_root()
}

fn substitute(arg: &str, dirs: &BTreeMap<&str, PathBuf>) -> String {
    let mut s = arg.to_string();
    for (key, dir) in dirs {
        s = s.replace(&format!("{{{key}}}"), dir.to_str().unwrap());
    }
    assert!(!s.contains('{'), "unknown placeholder in {arg:?}");
    s
}

/// The files under `dir` with their sha256, for "nothing appeared, nothing changed" checks.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let hash = contract::sha256_file(&p).unwrap();
                out.insert(p, hash);
            }
        }
    }
    out
}

/// A clause that `line` names twice. Error chains are joined with `: ` and lists with `; `, so the
/// clauses are the pieces between them; a cause printed by its error and again as the next link of the
/// chain shows up as the same clause twice.
fn repeated_clause(line: &str) -> Option<&str> {
    let mut seen = BTreeSet::new();
    line.split(": ")
        .flat_map(|c| c.split("; "))
        .map(str::trim)
        .filter(|c| c.len() > 3)
        .find(|c| !seen.insert(*c))
}

/// What is wrong with how a failing run reported its error (besides its wording, `Case::stderr`).
fn report_problems(stdout: &str, stderr: &str) -> Vec<String> {
    let mut problems = Vec::new();
    if stderr.contains('\x1b') || stdout.contains('\x1b') {
        problems.push("terminal escape codes in the output of a pipe".into());
    }
    let errors = stderr.lines().filter(|l| l.starts_with("error: ")).count();
    if errors != 1 {
        problems.push(format!("{errors} lines start with `error: `, not one"));
    }
    for line in stderr.lines() {
        if let Some(clause) = repeated_clause(line) {
            problems.push(format!("{clause:?} is named twice in {line:?}"));
        }
    }
    problems
}

fn run_case(case: &Case, bin_dir: &Path, dirs: &BTreeMap<&str, PathBuf>) -> Result<(), String> {
    let out_dir = tempfile::tempdir().unwrap();
    let mut dirs = dirs.clone();
    dirs.insert("out", out_dir.path().to_path_buf());
    if let Some([from, to]) = &case.setup_copy {
        std::fs::copy(substitute(from, &dirs), substitute(to, &dirs)).unwrap();
    }
    let args: Vec<String> = case.args.iter().map(|a| substitute(a, &dirs)).collect();
    let inputs: Vec<&Path> = [&dirs["gen"], &dirs["files"], &dirs["sample"]]
        .into_iter()
        .map(PathBuf::as_path)
        .collect();
    let before: Vec<_> = inputs.iter().map(|d| snapshot(d)).collect();
    let out_before = snapshot(out_dir.path());

    let tool = bin_dir.join(format!("cdsp-{}", case.tool));
    let output = testkit::Child::spawn(
        Command::new(&tool)
            .args(&args)
            .current_dir(out_dir.path())
            // Backtraces would bury the message; panics print `panicked` either way.
            .env_remove("RUST_BACKTRACE")
            .env_remove("RUST_LIB_BACKTRACE")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
        CASE_TIMEOUT,
    )
    .wait_or_stop()
    .map_err(|e| e.to_string())?;
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut problems = Vec::new();
    if output.status.code() != Some(case.exit) {
        problems.push(format!(
            "exit status {} (expected {})",
            output.status, case.exit
        ));
    }
    if !stderr.contains(&case.stderr) {
        problems.push(format!("stderr lacks {:?}", case.stderr));
    }
    if stderr.contains("panicked") {
        problems.push("stderr reports a panic".into());
    }
    problems.extend(report_problems(
        &String::from_utf8_lossy(&output.stdout),
        &stderr,
    ));
    let out_after = snapshot(out_dir.path());
    if out_after != out_before {
        let new: Vec<_> = out_after
            .keys()
            .filter(|k| out_before.get(*k) != out_after.get(*k))
            .collect();
        problems.push(format!("output directory changed: {new:?}"));
    }
    for (dir, before) in inputs.iter().zip(&before) {
        if &snapshot(dir) != before {
            problems.push(format!("files under {} changed or appeared", dir.display()));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{}\n  {} {}\n  stderr:\n{}",
            problems.join("; "),
            tool.display(),
            args.join(" "),
            stderr
        ))
    }
}

#[test]
fn the_report_check_finds_what_it_is_for() {
    // The chain the issue quotes: one cause, three times.
    let tripled = "error: cannot load model missing.mcap: cannot read missing.mcap: No such file or directory (os error 2): cannot read missing.mcap: No such file or directory (os error 2): No such file or directory (os error 2)";
    assert_eq!(repeated_clause(tripled), Some("cannot read missing.mcap"));
    assert!(!report_problems("", tripled).is_empty());
    let once = "error: cannot read missing.mcap: No such file or directory (os error 2)";
    assert!(report_problems("", once).is_empty());
    assert!(!report_problems("", &format!("\x1b[2m{once}\x1b[0m")).is_empty());
    assert!(!report_problems("", &format!("{once}\n{once}")).is_empty());
}

#[test]
fn every_bad_input_fails_cleanly() {
    let manifest: Manifest =
        toml::from_str(&std::fs::read_to_string(root().join("tests/corpus/cases.toml")).unwrap())
            .unwrap();
    assert!(
        manifest.case.len() >= 40,
        "the corpus needs at least 40 cases, has {}",
        manifest.case.len()
    );
    let bin_dir = testkit::build_tools();
    let gen = tempfile::tempdir().unwrap();
    testkit::run_python(
        &root().join("tests/corpus/make_corpus.py"),
        &[gen.path().to_str().unwrap(), bin_dir.to_str().unwrap()],
    );
    let dirs: BTreeMap<&str, PathBuf> = BTreeMap::from([
        ("gen", gen.path().to_path_buf()),
        ("files", root().join("tests/corpus/files")),
        ("sample", root().join("sample_logs")),
    ]);
    let mut by_tool: BTreeMap<&str, usize> = BTreeMap::new();
    let mut failures = Vec::new();
    for case in &manifest.case {
        *by_tool.entry(case.tool.as_str()).or_default() += 1;
        if let Err(e) = run_case(case, &bin_dir, &dirs) {
            failures.push(format!("case {:?}: {e}", case.name));
        }
    }
    assert_eq!(by_tool.len(), 3, "cases for every tool: {by_tool:?}");
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        manifest.case.len(),
        failures.join("\n")
    );
}
