//! Ctrl-C in the middle of writing an output leaves neither the output nor its `.partial` temporary
//! (contract::output's interrupt handler), and the tool exits with status 130.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use testkit::{Child, Signal};

fn tool(name: &str) -> PathBuf {
    testkit::build_tools().join(name)
}

#[test]
fn ctrl_c_while_writing_leaves_no_output() {
    let (ingest, learn, replay) = (tool("cdsp-ingest"), tool("cdsp-learn"), tool("cdsp-replay"));
    let work = tempfile::tempdir().unwrap();
    let demos = work.path().join("demos.mcap");
    let model = work.path().join("model.mcap");
    let sample = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let ok = |c: &mut Command| assert!(testkit::status(c.stderr(Stdio::null())).success());
    ok(Command::new(&ingest).arg(&sample).arg("-o").arg(&demos));
    ok(Command::new(&learn)
        .arg(&demos)
        .arg("-o")
        .arg(&model)
        // A quick fit of the paper's network, whose slow tail gives long rollouts to write.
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

    // 20000 rollouts: generating them takes a few seconds and writing the 100 MB file several more, so
    // the signal lands while the `.partial` file is being written.
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("rollouts.mcap");
    let mut child = Child::spawn(
        Command::new(&replay)
            .arg(&model)
            .args(["--starts", "random:20000", "-o"])
            .arg(&out)
            .env_remove("RUST_BACKTRACE")
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
        Duration::from_secs(600),
    );
    let start = Instant::now();
    let partial = || {
        std::fs::read_dir(out_dir.path()).unwrap().any(|e| {
            e.unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".partial")
        })
    };
    while !partial() {
        assert!(
            child.try_wait().is_none(),
            "replay finished before its output was being written"
        );
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no .partial file appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Let it write for a moment, so the temporary file holds data.
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        child.try_wait().is_none(),
        "replay finished too quickly for the test"
    );
    child.signal(Signal::SIGINT);
    let output = child.wait();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "stderr:\n{stderr}");
    assert!(stderr.contains("interrupted"), "stderr:\n{stderr}");
    let left: Vec<_> = std::fs::read_dir(out_dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind after Ctrl-C: {left:?}");
}

/// As a background job of a non-interactive shell runs it (SIGINT ignored, inherited by every child): the
/// signal still reaches the tool and still cleans up.
#[test]
fn ctrl_c_passes_with_sigint_ignored() {
    testkit::process::passes_with_sigint_ignored("ctrl_c_while_writing_leaves_no_output");
}
