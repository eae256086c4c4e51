//! A run's outputs appear together or not at all: when the last one cannot be written, the run fails and
//! leaves none of the others either (a pipeline step must not look done). The "full disk" is a file size
//! limit (`ulimit -f`) that the small MCAP outputs fit under and the last output, the Rerun recording, does
//! not; the kernel then refuses the write (EFBIG) as it refuses one on a full disk (ENOSPC).

use std::path::Path;
use std::process::{Command, Output};
use testkit::succeeded;

/// 100 KB in bash's `ulimit -f` units (1024 bytes): the sample's demos, model and rollouts files are
/// 30-40 KB, its recordings 170-480 KB, the replay picture about 380 KB.
const LIMIT_KB: u32 = 100;

/// `tool args` under the file size limit, with SIGXFSZ ignored so that the write fails instead of the
/// signal killing the process (which would leave its temporary files behind).
fn limited(tool: &Path, args: &[&str], dir: &Path) -> Output {
    testkit::output(
        Command::new("bash")
            .arg("-c")
            .arg(format!("ulimit -f {LIMIT_KB}; trap '' XFSZ; exec \"$@\""))
            .arg("limited")
            .arg(tool)
            .args(args)
            .current_dir(dir)
            .env_remove("RUST_BACKTRACE"),
    )
}

fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_run_whose_last_output_fails_leaves_none_of_its_outputs() {
    let tools = testkit::build_tools();
    let bag = testkit::workspace_root().join("sample_logs/kinect_reach.bag");
    let inputs = tempfile::tempdir().unwrap();
    let demos = inputs.path().join("demos.mcap");
    let model = inputs.path().join("model.mcap");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    succeeded(testkit::output(
        Command::new(tools.join("cdsp-ingest")).args([&s(&bag), "-o", &s(&demos), "-q"]),
    ));
    succeeded(testkit::output(
        Command::new(tools.join("cdsp-learn")).args([&s(&demos), "-o", &s(&model), "-q"]),
    ));

    let replay = vec![
        s(&model),
        "--starts".into(),
        "demos".into(),
        "-o".into(),
        "rollouts.mcap".into(),
    ];
    // (tool, arguments that write its first output, that output, the last output added to them)
    let cases: [(&str, Vec<String>, &str, [&str; 2]); 4] = [
        (
            "cdsp-ingest",
            vec![s(&bag), "-o".into(), "demos.mcap".into()],
            "demos.mcap",
            ["--rrd", "run.rrd"],
        ),
        (
            "cdsp-learn",
            vec![s(&demos), "-o".into(), "model.mcap".into()],
            "model.mcap",
            ["--rrd", "run.rrd"],
        ),
        (
            "cdsp-replay",
            replay.clone(),
            "rollouts.mcap",
            ["--rrd", "run.rrd"],
        ),
        (
            "cdsp-replay",
            replay,
            "rollouts.mcap",
            ["--plot", "replay.png"],
        ),
    ];
    for (tool, args, first, last) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        // The first output alone is written: the limit lets it through.
        let alone = tempfile::tempdir().unwrap();
        succeeded(limited(&tools.join(tool), &args, alone.path()));
        assert_eq!(files(alone.path()), [first], "{tool}");

        // With the last output too, the run fails and leaves nothing.
        let dir = tempfile::tempdir().unwrap();
        let both: Vec<&str> = args.iter().copied().chain(last).collect();
        let out = limited(&tools.join(tool), &both, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{tool} {last:?}: {stderr}");
        assert!(stderr.contains("File too large"), "{tool}: {stderr}");
        assert!(stderr.contains(last[1]), "{tool}: {stderr}");
        assert!(
            files(dir.path()).is_empty(),
            "{tool} {last:?} left {:?}: {stderr}",
            files(dir.path())
        );
    }
}
