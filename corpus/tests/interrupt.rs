//! Ctrl-C (SIGINT) or SIGTERM in the middle of writing an output leaves neither the output nor its
//! `.partial` temporary (the tools' handler, `cli::remove_outputs_on_interrupt`), and the tool exits with
//! status 130.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use testkit::{Child, Signal};

/// Longer than any run here takes on a loaded machine; a hang fails the test instead of stalling it.
const DEADLINE: Duration = Duration::from_secs(300);

fn tool(name: &str) -> PathBuf {
    testkit::build_tools().join(name)
}

/// The sample's demonstrations and a quick fit of the paper's network on them (`demos`, `model`), made
/// once per run of these tests.
fn fixture() -> &'static (PathBuf, PathBuf) {
    static FIXTURE: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        // One directory per process: `ctrl_c_passes_with_sigint_ignored` runs this binary again beside the
        // running tests, and a shared directory would be removed under them.
        let work = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("interrupt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&work);
        std::fs::create_dir_all(&work).unwrap();
        let demos = work.join("demos.mcap");
        let model = work.join("model.mcap");
        let sample = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
        let ok = |c: &mut Command| assert!(testkit::status(c.stderr(Stdio::null())).success());
        ok(Command::new(tool("cdsp-ingest"))
            .arg(&sample)
            .arg("-o")
            .arg(&demos));
        // The paper's network, whose slow tail gives long rollouts to write.
        ok(Command::new(tool("cdsp-learn"))
            .arg(&demos)
            .arg("-o")
            .arg(&model)
            .args([
                "--model",
                "paper",
                "--hidden",
                "3",
                "--iterations",
                "3",
                "--restarts",
                "1",
            ]));
        (demos, model)
    })
}

fn partial_in(dir: &Path) -> bool {
    std::fs::read_dir(dir).unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".partial")
    })
}

/// Starts `command` (its outputs in `out_dir`), sends it `signal` once a `.partial` file exists there and
/// has been written for a moment, and checks what it leaves: exit status 130, nothing in `out_dir`.
fn interrupted_while_writing(mut command: Command, out_dir: &Path, signal: Signal) {
    let mut child = Child::spawn(
        command
            .env_remove("RUST_BACKTRACE")
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
        DEADLINE,
    );
    let start = Instant::now();
    while !partial_in(out_dir) {
        if child.try_wait().is_some() {
            let output = child.wait();
            panic!(
                "finished ({}) before its output was being written; stderr:\n{}",
                output.status,
                String::from_utf8_lossy(&output.stderr)
            );
        }
        assert!(start.elapsed() < DEADLINE, "no .partial file appeared");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Let it write for a moment, so the temporary file holds data.
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        child.try_wait().is_none(),
        "finished too quickly for the test"
    );
    child.signal(signal);
    let output = child.wait();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "stderr:\n{stderr}");
    assert!(stderr.contains("interrupted"), "stderr:\n{stderr}");
    let left: Vec<_> = std::fs::read_dir(out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind after {signal}: {left:?}");
}

/// 20000 rollouts: generating them takes a few seconds and writing the 100 MB file several more, so the
/// signal lands while the `.partial` file is being written.
fn replay_of_many_rollouts(out_dir: &Path) -> Command {
    let mut command = Command::new(tool("cdsp-replay"));
    command
        .arg(&fixture().1)
        .args(["--starts", "random:20000", "-o"])
        .arg(out_dir.join("rollouts.mcap"));
    command
}

#[test]
fn ctrl_c_while_writing_leaves_no_output() {
    let out_dir = tempfile::tempdir().unwrap();
    interrupted_while_writing(
        replay_of_many_rollouts(out_dir.path()),
        out_dir.path(),
        Signal::SIGINT,
    );
}

/// As a background job of a non-interactive shell runs it (SIGINT ignored, inherited by every child): the
/// signal still reaches the tool and still cleans up.
#[test]
fn ctrl_c_passes_with_sigint_ignored() {
    testkit::process::passes_with_sigint_ignored("ctrl_c_while_writing_leaves_no_output");
}

#[test]
fn sigterm_while_writing_leaves_no_output() {
    let out_dir = tempfile::tempdir().unwrap();
    interrupted_while_writing(
        replay_of_many_rollouts(out_dir.path()),
        out_dir.path(),
        Signal::SIGTERM,
    );
}

/// cdsp-learn opens its `.rrd` before the fit (a bad path fails fast), so it is being written all through
/// the fit; the model file would come after.
#[test]
fn sigterm_during_a_fit_leaves_neither_model_nor_recording() {
    let out_dir = tempfile::tempdir().unwrap();
    let mut command = Command::new(tool("cdsp-learn"));
    command
        .arg(&fixture().0)
        .arg("-o")
        .arg(out_dir.path().join("model.mcap"))
        .arg("--rrd")
        .arg(out_dir.path().join("train.rrd"))
        .args(["--model", "paper"]);
    interrupted_while_writing(command, out_dir.path(), Signal::SIGTERM);
}
