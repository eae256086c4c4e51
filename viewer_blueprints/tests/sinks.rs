//! `Viewer::open` for each target: files appear whole or not at all, inputs are never overwritten,
//! and a missing viewer is a clear error.

use std::net::TcpListener;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use viewer_blueprints::{Layout, RecordingName, Target, Viewer, ViewerError};

fn log_something(viewer: &Viewer) {
    viewer
        .stream()
        .log_static(
            "world/goal",
            &re_sdk_types::archetypes::Points3D::new([[1.0f32, 2.0, 3.0]]),
        )
        .unwrap();
}

fn entries(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn rrd_appears_only_when_finished() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    let viewer = Viewer::open(
        &Target::Rrd(path.clone()),
        Layout::Replay,
        &RecordingName::new("sink-test", "sink-test"),
        &[],
    )
    .unwrap();
    log_something(&viewer);
    viewer.stream().flush_blocking().unwrap();
    assert!(!path.exists(), "the .rrd must not appear before finish");
    viewer.finish().unwrap();
    assert_eq!(
        entries(dir.path()),
        ["run.rrd"],
        "only the finished file remains"
    );
    testkit::rerun_rrd_verify(&[&path]);
}

#[test]
fn abandoned_rrd_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    let viewer = Viewer::open(
        &Target::Rrd(path.clone()),
        Layout::Replay,
        &RecordingName::new("sink-test", "sink-test"),
        &[],
    )
    .unwrap();
    log_something(&viewer);
    drop(viewer);
    assert!(
        entries(dir.path()).is_empty(),
        "left behind: {:?}",
        entries(dir.path())
    );
}

#[test]
fn rrd_never_overwrites_an_input_and_needs_its_directory() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("model.mcap");
    std::fs::write(&input, b"not to be touched").unwrap();
    let err = Viewer::open(
        &Target::Rrd(input.clone()),
        Layout::Replay,
        &RecordingName::new("t", "t"),
        &[&input],
    )
    .err()
    .expect("refused");
    assert!(
        matches!(
            err,
            ViewerError::Output(contract::OutputError::SameAsInput { .. })
        ),
        "{err}"
    );
    assert_eq!(std::fs::read(&input).unwrap(), b"not to be touched");

    let err = Viewer::open(
        &Target::Rrd(dir.path().join("no/such/dir/run.rrd")),
        Layout::Replay,
        &RecordingName::new("t", "t"),
        &[],
    )
    .err()
    .expect("refused");
    assert!(err.to_string().contains("does not exist"), "{err}");
}

#[test]
fn connect_without_a_viewer_says_so() {
    // A port that was free a moment ago: nothing listens there.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let err = Viewer::open(
        &Target::Connect(url.clone()),
        Layout::Replay,
        &RecordingName::new("t", "t"),
        &[],
    )
    .err()
    .expect("no viewer");
    assert!(matches!(err, ViewerError::NoViewer { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains(&url) && msg.contains("pip install rerun-sdk==0.36.3"),
        "{msg}"
    );
}

#[test]
fn connect_rejects_addresses_that_are_not_viewers() {
    for url in [
        "http://127.0.0.1:9876",
        "rerun+http://127.0.0.1:9876/catalog",
        "not a url",
    ] {
        let err = Viewer::open(
            &Target::Connect(url.into()),
            Layout::Replay,
            &RecordingName::new("t", "t"),
            &[],
        )
        .err()
        .expect("bad url");
        assert!(matches!(err, ViewerError::BadUrl { .. }), "{url}: {err}");
    }
}

#[test]
fn connect_streams_to_a_running_server() {
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    // Stopped (SIGTERM, then SIGKILL) when the test ends or fails.
    let _server = testkit::Child::spawn(
        Command::new(testkit::rerun_cli())
            .args(["--serve-grpc", "--port", &port.to_string()])
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
        Duration::from_secs(120),
    );
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let deadline = Instant::now() + Duration::from_secs(30);
    let viewer = loop {
        match Viewer::open(
            &Target::Connect(url.clone()),
            Layout::Replay,
            &RecordingName::new("t", "t"),
            &[],
        ) {
            Ok(v) => break v,
            Err(ViewerError::NoViewer { .. }) if Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(200))
            }
            Err(e) => panic!("{e}"),
        }
    };
    log_something(&viewer);
    // The SDK's flush waits for the server's acknowledgement without a limit of its own.
    testkit::process::finishes_within("flushing to the server", Duration::from_secs(60), || {
        viewer.finish()
    })
    .expect("the server received everything");
}
