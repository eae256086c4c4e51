//! Ctrl-C (SIGINT) or SIGTERM in the middle of writing an output leaves neither the output nor its
//! `.partial` temporary (the tools' handler, `cli::remove_outputs_on_interrupt`), and the tool exits with
//! status 130.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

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
        let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("interrupt");
        let _ = std::fs::remove_dir_all(&work);
        std::fs::create_dir_all(&work).unwrap();
        let demos = work.join("demos.mcap");
        let model = work.join("model.mcap");
        let sample = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
        let ok = |c: &mut Command| {
            let mut child = c
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            let status = wait_until(&mut child, Instant::now() + DEADLINE);
            assert!(status.is_some_and(|s| s.success()), "{c:?}: {status:?}");
        };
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

/// The child's exit status once it exits before `deadline`; else it is stopped (SIGTERM, then SIGKILL)
/// and `None`.
fn wait_until(child: &mut Child, deadline: Instant) -> Option<std::process::ExitStatus> {
    while Instant::now() < deadline {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(child.id(), "TERM");
    let grace = Instant::now() + Duration::from_secs(5);
    while Instant::now() < grace {
        if child.try_wait().unwrap().is_some() {
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

fn signal(pid: u32, name: &str) {
    let status = Command::new("kill")
        .args([&format!("-{name}"), &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success(), "kill -{name} {pid}");
}

fn partial_in(dir: &Path) -> bool {
    std::fs::read_dir(dir).unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".partial")
    })
}

/// Starts `command` (its outputs in `out_dir`), sends it `signal_name` once a `.partial` file exists there
/// and has been written for a moment, and checks what it leaves: exit status 130, nothing in `out_dir`.
fn interrupted_while_writing(mut command: Command, out_dir: &Path, signal_name: &str) {
    let mut child = command
        .env_remove("RUST_BACKTRACE")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr_pipe = child.stderr.take().unwrap();
    let stderr = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr_pipe.read_to_string(&mut text);
        text
    });
    let deadline = Instant::now() + DEADLINE;
    while !partial_in(out_dir) {
        if child.try_wait().unwrap().is_some() || Instant::now() > deadline {
            let status = wait_until(&mut child, Instant::now());
            panic!(
                "no .partial file while it ran ({status:?}): {}",
                stderr.join().unwrap()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // Let it write for a moment, so the temporary file holds data.
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        child.try_wait().unwrap().is_none(),
        "finished too quickly for the test"
    );
    signal(child.id(), signal_name);
    let status = wait_until(&mut child, Instant::now() + DEADLINE);
    let stderr = stderr.join().unwrap();
    assert_eq!(
        status.and_then(|s| s.code()),
        Some(130),
        "stderr:\n{stderr}"
    );
    assert!(stderr.contains("interrupted"), "stderr:\n{stderr}");
    let left: Vec<_> = std::fs::read_dir(out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        left.is_empty(),
        "left behind after SIG{signal_name}: {left:?}"
    );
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
        "INT",
    );
}

#[test]
fn sigterm_while_writing_leaves_no_output() {
    let out_dir = tempfile::tempdir().unwrap();
    interrupted_while_writing(
        replay_of_many_rollouts(out_dir.path()),
        out_dir.path(),
        "TERM",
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
    interrupted_while_writing(command, out_dir.path(), "TERM");
}
