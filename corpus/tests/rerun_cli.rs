//! The three tools' `--rrd`, `--connect` and `--spawn` options end to end, against the real `rerun`
//! binary of rerun-sdk 0.36.3 (a headless `rerun --save` server stands in for a live viewer), and
//! `rerun-importer-cdsp` as the viewer itself calls it (`rerun FILE` with the importer on PATH).

use serde_json::Value;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};
use testkit::succeeded as ok;
use testkit::{Child, Signal};

fn bag() -> PathBuf {
    testkit::workspace_root().join("sample_logs/kinect_reach.bag")
}

fn run(tools: &Path, tool: &str, args: &[&str]) -> Output {
    testkit::output(Command::new(tools.join(tool)).args(args))
}

/// Every recording in an `.rrd`, read with rerun-sdk's `RrdReader`.
fn dump(rrd: &Path) -> Value {
    let script = testkit::workspace_root().join("viewer_blueprints/tests/py/check_rrd_dump.py");
    serde_json::from_str(&testkit::run_python(&script, &[rrd.to_str().unwrap()])).unwrap()
}

fn entities(d: &Value) -> Vec<String> {
    d["recordings"][0]["entities"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect()
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// How long a `rerun` server of these tests may run: its start, a tool's run that streams to it, its stop.
const SERVER_DEADLINE: Duration = Duration::from_secs(180);

/// `rerun --save OUT --port P`: a headless gRPC server that writes what it receives to OUT (until it
/// is interrupted: it keeps listening after a sender disconnects).
fn save_server(port: u16, out: &Path) -> Child {
    let child = Child::spawn(
        Command::new(testkit::rerun_cli()).args([
            "--port",
            &port.to_string(),
            "--save",
            out.to_str().unwrap(),
        ]),
        SERVER_DEADLINE,
    );
    let deadline = Instant::now() + Duration::from_secs(60);
    let address = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    while TcpStream::connect_timeout(&address, Duration::from_secs(1)).is_err() {
        assert!(Instant::now() < deadline, "rerun never listened on {port}");
        std::thread::sleep(Duration::from_millis(100));
    }
    child
}

/// Ctrl-C for the server, which then closes its file (SIGTERM would end it without closing it).
fn interrupt(child: Child) {
    child.signal(Signal::SIGINT);
    child.wait();
}

/// Ingest → learn → replay, each with `--rrd`; every recording verifies, carries its stage's
/// application id and blueprint, is named after the stage and its input file, has an id without the
/// (absolute, temporary) directory the files are in, and has the stage's entities.
#[test]
fn every_tool_writes_a_recording_with_its_blueprint() {
    let tools = testkit::build_tools();
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let bag = bag();
    ok(run(
        &tools,
        "cdsp-ingest",
        &[
            bag.to_str().unwrap(),
            "-o",
            &p("demos.mcap"),
            "--rrd",
            &p("demos.rrd"),
        ],
    ));
    ok(run(
        &tools,
        "cdsp-learn",
        &[
            &p("demos.mcap"),
            "-o",
            &p("model.mcap"),
            "--rrd",
            &p("train.rrd"),
        ],
    ));
    ok(run(
        &tools,
        "cdsp-replay",
        &[
            &p("model.mcap"),
            "--starts",
            "random:20",
            "-o",
            &p("rollouts.mcap"),
            "--rrd",
            &p("run.rrd"),
        ],
    ));
    let rrds = [p("demos.rrd"), p("train.rrd"), p("run.rrd")];
    let paths: Vec<&Path> = rrds.iter().map(Path::new).collect();
    testkit::rerun_rrd_verify(&paths);
    let dir_name = dir.path().to_str().unwrap();
    for (rrd, app, input, entity) in [
        (
            &rrds[0],
            "cdsp-ingest",
            "kinect_reach.bag",
            "/world/skeleton/joints",
        ),
        (&rrds[1], "cdsp-learn", "demos.mcap", "/training/objective"),
        (
            &rrds[2],
            "cdsp-replay",
            "model.mcap",
            "/world/rollouts/heads",
        ),
    ] {
        let d = dump(Path::new(rrd));
        let recording = &d["recordings"][0];
        assert_eq!(recording["application_id"], app, "{rrd}");
        assert_eq!(recording["name"], format!("{app} {input}"), "{rrd}");
        let id = recording["recording_id"].as_str().unwrap();
        assert!(id.starts_with(&format!("{app}:{input}:")), "{rrd}: {id}");
        assert!(!id.contains(dir_name) && !id.contains('/'), "{rrd}: {id}");
        assert_eq!(d["blueprints"], serde_json::json!([app]), "{rrd}");
        assert!(
            entities(&d).iter().any(|e| e == entity),
            "{rrd}: {:?}",
            entities(&d)
        );
    }
}

/// `--connect` streams to a running Rerun server; what it saved is the replay recording.
#[test]
fn connect_streams_to_a_running_viewer() {
    let tools = testkit::build_tools();
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    ok(run(
        &tools,
        "cdsp-ingest",
        &[bag().to_str().unwrap(), "-o", &p("demos.mcap")],
    ));
    ok(run(
        &tools,
        "cdsp-learn",
        &[&p("demos.mcap"), "-o", &p("model.mcap")],
    ));
    let port = free_port();
    let server = save_server(port, Path::new(&p("live.rrd")));
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let out = run(
        &tools,
        "cdsp-replay",
        &[&p("model.mcap"), "--starts", "random:5", "--connect", &url],
    );
    // cdsp-replay returns once the server has acknowledged everything; give its file writer a moment.
    std::thread::sleep(Duration::from_secs(2));
    interrupt(server);
    ok(out);
    // An interrupted `--save` file has no footer (so `rrd verify` rejects it); the reader scans it.
    let d = dump(Path::new(&p("live.rrd")));
    assert_eq!(d["recordings"][0]["application_id"], "cdsp-replay");
    assert!(entities(&d).iter().any(|e| e == "/world/rollouts/heads"));
}

/// A background job of a non-interactive shell (`(setsid nohup scripts/test.sh &)`, some CI runners) starts
/// with SIGINT ignored, and so would the server above, which then never stops: the test passes there too.
#[test]
fn connect_passes_with_sigint_ignored() {
    testkit::process::passes_with_sigint_ignored("connect_streams_to_a_running_viewer");
}

/// No viewer at the address, or no `rerun` to spawn: a clear error before any work, and none of the
/// run's outputs appear.
#[test]
fn missing_viewer_is_a_clear_error_without_outputs() {
    let tools = testkit::build_tools();
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let url = format!("rerun+http://127.0.0.1:{}/proxy", free_port());
    let out = run(
        &tools,
        "cdsp-ingest",
        &[
            bag().to_str().unwrap(),
            "-o",
            &p("demos.mcap"),
            "--connect",
            &url,
        ],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no Rerun viewer is listening"), "{err}");
    assert!(!Path::new(&p("demos.mcap")).exists());

    let out = testkit::output(
        Command::new(tools.join("cdsp-ingest"))
            .args([bag().to_str().unwrap(), "-o", &p("demos.mcap"), "--spawn"])
            .env("PATH", dir.path()),
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("pip install rerun-sdk==0.36.3"), "{err}");
    assert!(!Path::new(&p("demos.mcap")).exists());

    // A run that fails on its input leaves no recording behind.
    std::fs::write(p("empty.bag"), b"").unwrap();
    let out = run(
        &tools,
        "cdsp-ingest",
        &[
            &p("empty.bag"),
            "-o",
            &p("demos.mcap"),
            "--rrd",
            &p("demos.rrd"),
        ],
    );
    assert!(!out.status.success());
    assert!(!Path::new(&p("demos.rrd")).exists());
    assert!(!Path::new(&p("demos.mcap")).exists());
}

/// `rerun FILE --save OUT` with exactly `dirs` in front of PATH: the viewer's own import of FILE
/// through whichever importers it finds there. Returns its stderr.
fn rerun_with_importers(file: &Path, dirs: &[&Path], out: &Path) -> String {
    let path = std::env::join_paths(dirs.iter().map(|d| d.to_path_buf()).chain(
        std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()),
    ))
    .unwrap();
    let output = testkit::output(
        Command::new(testkit::rerun_cli())
            .args([
                "--port",
                &free_port().to_string(),
                "--save",
                out.to_str().unwrap(),
            ])
            .arg(file)
            .env("PATH", path),
    );
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "{stderr}");
    stderr
}

/// The importer alone in a directory of its own (target/ may hold other `rerun-importer-*` or
/// `rerun-loader-*` binaries of older builds, which the viewer would run too).
fn importer_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let built = testkit::build_tools().join("rerun-importer-cdsp");
    std::fs::copy(built, dir.path().join("rerun-importer-cdsp")).unwrap();
    dir
}

/// Rows of the skeleton's joints in a recording: how often the bag was imported.
fn joint_rows(d: &Value) -> usize {
    d["recordings"][0]["entities"]["/world/skeleton/joints"]["rows"]
        .as_array()
        .map_or(0, Vec::len)
}

/// `rerun kinect.bag` with `rerun-importer-cdsp` on PATH: the viewer runs the importer and gets the
/// skeleton and the demonstrations, named after the stage and the bag, and warns about nothing.
#[test]
fn the_viewer_opens_a_kinect_bag_through_the_importer() {
    let dir = tempfile::tempdir().unwrap();
    let importer = importer_dir();
    let out = dir.path().join("bag.rrd");
    let stderr = rerun_with_importers(&bag(), &[importer.path()], &out);
    assert!(!stderr.to_lowercase().contains("deprecat"), "{stderr}");
    let d = dump(&out);
    assert_eq!(d["recordings"].as_array().unwrap().len(), 1);
    assert_eq!(d["recordings"][0]["application_id"], "cdsp-ingest");
    assert_eq!(d["recordings"][0]["name"], "cdsp-ingest kinect_reach.bag");
    let e = entities(&d);
    assert!(e.iter().any(|e| e == "/world/skeleton/bones"), "{e:?}");
    assert!(
        e.iter().filter(|e| e.ends_with("/path")).count() >= 5,
        "{e:?}"
    );
    assert!(joint_rows(&d) > 100);
}
