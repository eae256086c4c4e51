//! Ctrl-C in the middle of writing an output leaves neither the output nor its `.partial` temporary
//! (contract::output's interrupt handler), and the tool exits with status 130.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tool(name: &str) -> PathBuf {
    testkit::build_tools().join(name)
}

fn sigint(pid: u32) {
    let status = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn ctrl_c_while_writing_leaves_no_output() {
    let (ingest, learn, replay) = (tool("cdsp-ingest"), tool("cdsp-learn"), tool("cdsp-replay"));
    let work = tempfile::tempdir().unwrap();
    let demos = work.path().join("demos.mcap");
    let model = work.path().join("model.mcap");
    let sample = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let ok = |c: &mut Command| assert!(c.stderr(Stdio::null()).status().unwrap().success());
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
    let mut child = Command::new(&replay)
        .arg(&model)
        .args(["--starts", "random:20000", "-o"])
        .arg(&out)
        .env_remove("RUST_BACKTRACE")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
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
            child.try_wait().unwrap().is_none(),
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
        child.try_wait().unwrap().is_none(),
        "replay finished too quickly for the test"
    );
    sigint(child.id());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "stderr:\n{stderr}");
    assert!(stderr.contains("interrupted"), "stderr:\n{stderr}");
    let left: Vec<_> = std::fs::read_dir(out_dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind after Ctrl-C: {left:?}");
}
