//! Every option of `cdsp-ingest`: accepted where it applies, refused as a usage error (exit status 2)
//! naming what it belongs to elsewhere.

use super::Cli;
use clap::CommandFactory;
use testkit::options::{check_every_option, OptionCase as C};

const CASES: &[C] = &[
    C::accepted("", "inputs", &["a.bag", "-o", "d.mcap"]),
    C::accepted("", "output", &["a.bag", "--output", "d.mcap"]),
    C::accepted("", "output_dir", &["a.bag", "b.bag", "--output-dir", "out"])
        .refused_in(&["a.bag", "--output-dir", "out", "--list"], "--list"),
    C::accepted(
        "",
        "merge",
        &["a.bag", "b.bag", "-o", "all.mcap", "--merge"],
    )
    .refused_in(&["a.bag", "--list", "--merge"], "--output"),
    C::accepted("", "jobs", &["a.bag", "b.bag", "-o", "out/", "--jobs", "2"])
        .refused_in(&["a.bag", "-o", "d.mcap", "-j", "2"], "batch ingest"),
    C::accepted("", "list", &["a.bag", "--list"]),
    C::accepted(
        "",
        "joint",
        &["a.bag", "-o", "d.mcap", "--joint", "left_hand"],
    )
    .refused_in(&["a.bag", "--list", "--joint", "left_hand"], "--list"),
    C::accepted("", "user", &["a.bag", "-o", "d.mcap", "--user", "2"])
        .refused_in(&["a.bag", "--list", "--user", "2"], "--list"),
    C::accepted("", "topic", &["a.bag", "--list", "--topic", "/hand"]),
    C::accepted(
        "",
        "segments",
        &["a.bag", "-o", "d.mcap", "--segment", "1:2"],
    )
    .refused_in(&["a.bag", "--list", "--segment", "1:2"], "--list"),
    C::accepted("", "keep_all", &["a.bag", "-o", "d.mcap", "--keep-all"])
        .refused_in(&["a.bag", "--list", "--keep-all"], "--list"),
    C::accepted("", "smooth", &["a.bag", "-o", "d.mcap", "--smooth", "7,2"])
        .refused_in(&["a.bag", "--list", "--smooth", "none"], "--list"),
    C::accepted(
        "",
        "rest_speed",
        &["a.bag", "-o", "d.mcap", "--rest-speed", "0.06"],
    )
    .refused_in(
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--segment",
            "1:2",
            "--rest-speed",
            "0.06",
        ],
        "cutting at rest",
    ),
    C::accepted(
        "",
        "move_speed",
        &["a.bag", "-o", "d.mcap", "--move-speed", "0.3"],
    )
    .refused_in(
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--segment",
            "1:2",
            "--move-speed",
            "0.3",
        ],
        "cutting at rest",
    ),
    C::accepted(
        "",
        "min_duration",
        &["a.bag", "-o", "d.mcap", "--min-duration", "0.5"],
    )
    .refused_in(
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--segment",
            "1:2",
            "--min-duration",
            "0.5",
        ],
        "cutting at rest",
    ),
    C::accepted(
        "",
        "max_speed",
        &["a.bag", "-o", "d.mcap", "--max-speed", "none"],
    )
    .refused_in(&["a.bag", "--list", "--max-speed", "3"], "--list"),
    C::accepted(
        "",
        "max_gap",
        &["a.bag", "-o", "d.mcap", "--max-gap", "0.2"],
    )
    .refused_in(&["a.bag", "--list", "--max-gap", "0.2"], "--list"),
    C::accepted(
        "",
        "goal_radius",
        &["a.bag", "-o", "d.mcap", "--goal-radius", "0.05"],
    )
    .refused_in(&["a.bag", "--list", "--goal-radius", "0.05"], "--list"),
    C::accepted("", "skeleton", &["a.bag", "-o", "d.mcap", "--skeleton"])
        .refused_in(&["a.bag", "--list", "--skeleton"], "--list"),
    C::accepted("", "json", &["a.bag", "--list", "--json"]),
    C::accepted("", "quiet", &["a.bag", "-o", "d.mcap", "-q"]),
    C::accepted("", "verbose", &["a.bag", "-o", "d.mcap", "--verbose"]),
    C::accepted("", "rrd", &["a.bag", "-o", "d.mcap", "--rrd", "i.rrd"])
        .refused_in(&["a.bag", "--list", "--rrd", "i.rrd"], "--list"),
    C::accepted("", "spawn", &["a.bag", "-o", "d.mcap", "--spawn"])
        .refused_in(&["a.bag", "--list", "--spawn"], "--list"),
    C::accepted(
        "",
        "connect",
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--connect",
            "rerun+http://127.0.0.1:9876/proxy",
        ],
    )
    .refused_in(
        &[
            "a.bag",
            "--list",
            "--connect",
            "rerun+http://127.0.0.1:9876/proxy",
        ],
        "--list",
    ),
    C::accepted(
        "",
        "joint_state",
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--joint-state",
            "/js",
            "--arm",
            "right",
        ],
    )
    .refused_in(
        &["a.bag", "-o", "d.mcap", "--joint-state", "/js"],
        "--joints",
    ),
    C::accepted(
        "",
        "joints",
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--joint-state",
            "/js",
            "--joints",
            "a,b",
        ],
    )
    .refused_in(
        &["a.bag", "-o", "d.mcap", "--joints", "a,b"],
        "--joint-state",
    ),
    C::accepted(
        "",
        "arm",
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--joint-state",
            "/js",
            "--arm",
            "left",
        ],
    )
    .refused_in(&["a.bag", "-o", "d.mcap", "--arm", "left"], "--joint-state"),
    C::accepted(
        "",
        "prismatic",
        &[
            "a.bag",
            "-o",
            "d.mcap",
            "--joint-state",
            "/js",
            "--joints",
            "a,b",
            "--prismatic",
            "b",
        ],
    )
    .refused_in(
        &["a.bag", "-o", "d.mcap", "--prismatic", "b"],
        "--joint-state",
    ),
    C::accepted("", "help", &["--help"]),
    C::accepted("", "version", &["--version"]),
];

fn parse(argv: &[&str]) -> Result<Cli, clap::Error> {
    cli::try_parse_from::<Cli, _, _>(std::iter::once("cdsp-ingest").chain(argv.iter().copied()))
}

#[test]
fn every_option_is_accepted_where_it_applies_and_refused_elsewhere() {
    check_every_option("cdsp-ingest", Cli::command(), CASES, |argv| {
        cli::try_parse_from::<Cli, _, _>(argv).map(drop)
    });
}

#[test]
fn values_no_recording_can_be_ingested_with_and_several_recordings_into_one_file_are_usage_errors()
{
    for argv in [
        &["a.bag", "-o", "d.mcap", "--rest-speed", "0.5"][..],
        &["a.bag", "-o", "d.mcap", "--max-gap=-1"],
        &["a.bag", "b.bag", "-o", "d.mcap"],
    ] {
        let e = parse(argv).expect_err("refused");
        assert_eq!(e.exit_code(), 2, "{argv:?}: {e}");
    }
}

#[test]
fn joint_states_need_their_joints_once_and_no_skeleton_options() {
    let js = ["a.bag", "-o", "d.mcap", "--joint-state", "/js"];
    for (extra, needle) in [
        (&["--arm", "right", "--joints", "a,b"][..], "not both"),
        (&["--joints", "a"][..], "1 joints given"),
        (&["--joints", "a,b,c,d,e,f,g,h,i"][..], "9 joints given"),
        (&["--joints", "a,b,a"][..], "joint a is given twice"),
        (&["--joints", "a,,b"][..], "no name"),
        (&["--arm", "right", "--skeleton"][..], "--skeleton"),
        (&["--arm", "right", "--topic", "/tf"][..], "--topic"),
        (&["--arm", "right", "--joint", "right_hand"][..], "--joint"),
        (&["--arm", "right", "--rrd", "x.rrd"][..], "--rrd"),
    ] {
        let argv: Vec<&str> = js.iter().chain(extra).copied().collect();
        let err = parse(&argv)
            .err()
            .unwrap_or_else(|| panic!("{argv:?} accepted"));
        assert!(err.to_string().contains(needle), "{argv:?}: {err}");
        assert_eq!(err.exit_code(), 2, "{argv:?}");
    }
    let cli = parse(&[&js[..], &["--arm", "right"]].concat()).unwrap();
    let request = cli.options.source_options(false).joint_state.unwrap();
    assert_eq!(request.joints[0], "right_s0");
    assert_eq!(request.joints.len(), 7);
    let cli = parse(&[&js[..], &["--joints", "j2, j1"]].concat()).unwrap();
    assert_eq!(
        cli.options
            .source_options(false)
            .joint_state
            .unwrap()
            .joints,
        ["j2", "j1"]
    );
}
