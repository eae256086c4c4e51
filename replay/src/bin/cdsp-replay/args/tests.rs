//! Every option of `cdsp-replay`: accepted where it applies, refused as a usage error (exit status 2)
//! naming what it belongs to elsewhere.

use super::Args;
use clap::CommandFactory;
use testkit::options::{check_every_option, OptionCase as C};

const CASES: &[C] = &[
    C::accepted("", "model", &["m.mcap", "-o", "r.mcap"]),
    C::accepted("", "json", &["m.mcap", "-o", "r.mcap", "--json"]),
    C::accepted("", "output", &["m.mcap", "--output", "r.mcap"]),
    C::accepted("", "plot", &["m.mcap", "--plot", "r.png"]),
    C::accepted(
        "",
        "starts",
        &["m.mcap", "-o", "r.mcap", "--starts", "grid:3x3"],
    ),
    C::accepted(
        "",
        "seed",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--starts",
            "random:10",
            "--seed",
            "3",
        ],
    )
    .refused_in(
        &["m.mcap", "-o", "r.mcap", "--seed", "3"],
        "--starts random:N or --perturb",
    ),
    C::accepted(
        "",
        "goal",
        &["m.mcap", "-o", "r.mcap", "--goal", "0.1,-0.2,0.3"],
    ),
    C::accepted(
        "",
        "goal_xyz",
        &["m.mcap", "-o", "r.mcap", "--goal-xyz", "0.7,-0.4,0.1"],
    )
    .refused_in(
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--goal-xyz",
            "0.7,-0.4,0.1",
            "--goal",
            "0,0,0",
        ],
        "--goal",
    ),
    C::accepted("", "task", &["m.mcap", "-o", "r.mcap", "--task", "t.toml"]).refused_in(
        &[
            "m.mcap", "-o", "r.mcap", "--task", "t.toml", "--goal", "0,0,0",
        ],
        "--goal",
    ),
    C::accepted(
        "",
        "perturb",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--perturb",
            "step=5,max=0.1",
            "--seed",
            "2",
        ],
    ),
    C::accepted(
        "",
        "obstacles",
        &["m.mcap", "-o", "r.mcap", "--obstacles", "s.toml"],
    ),
    C::accepted(
        "",
        "integrator",
        &["m.mcap", "-o", "r.mcap", "--integrator", "dopri"],
    ),
    C::accepted("", "step", &["m.mcap", "-o", "r.mcap", "--step", "0.01"]),
    C::accepted(
        "",
        "rtol",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--integrator",
            "dopri",
            "--rtol",
            "1e-5",
        ],
    )
    .refused_in(
        &["m.mcap", "-o", "r.mcap", "--rtol", "1e-5"],
        "--integrator dopri",
    ),
    C::accepted(
        "",
        "atol",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--integrator",
            "dopri",
            "--atol",
            "1e-7",
        ],
    )
    .refused_in(
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--integrator",
            "rk4",
            "--atol",
            "1e-7",
        ],
        "--integrator dopri",
    ),
    C::accepted("", "tol", &["m.mcap", "-o", "r.mcap", "--tol", "0.001"]),
    C::accepted(
        "",
        "time_limit",
        &["m.mcap", "-o", "r.mcap", "--time-limit", "20"],
    ),
    C::accepted(
        "",
        "workspace",
        &["m.mcap", "-o", "r.mcap", "--workspace", "-1,-1,-1,1,1,1"],
    ),
    C::accepted(
        "",
        "start_box",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--starts",
            "random:5",
            "--start-box",
            "-1,-1,-1,1,1,1",
        ],
    )
    .refused_in(
        &["m.mcap", "-o", "r.mcap", "--start-box", "-1,-1,-1,1,1,1"],
        "--starts random:N or grid",
    ),
    C::accepted(
        "",
        "start_margin",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--starts",
            "grid:3x3x3",
            "--start-margin",
            "0.1",
        ],
    )
    .refused_in(
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--task",
            "t.toml",
            "--start-margin",
            "0.1",
        ],
        "--starts random:N or grid",
    ),
    C::accepted(
        "",
        "allow_uncertified",
        &["m.mcap", "-o", "r.mcap", "--allow-uncertified"],
    ),
    C::accepted(
        "",
        "robot",
        &["m.mcap", "-o", "r.mcap", "--robot", "baxter"],
    )
    .refused_in(
        &["m.mcap", "-o", "r.mcap", "--robot", "pr2"],
        "possible values: baxter",
    ),
    C::accepted(
        "",
        "arm",
        &[
            "m.mcap", "-o", "r.mcap", "--robot", "baxter", "--arm", "left",
        ],
    )
    .refused_in(&["m.mcap", "-o", "r.mcap", "--arm", "left"], "--robot"),
    C::accepted(
        "",
        "urdf",
        &[
            "m.mcap", "-o", "r.mcap", "--robot", "baxter", "--urdf", "b.urdf",
        ],
    )
    .refused_in(&["m.mcap", "-o", "r.mcap", "--urdf", "b.urdf"], "--robot"),
    C::accepted(
        "",
        "frame",
        &[
            "m.mcap", "-o", "r.mcap", "--robot", "baxter", "--frame", "f.toml",
        ],
    )
    .refused_in(&["m.mcap", "-o", "r.mcap", "--frame", "f.toml"], "--robot"),
    C::accepted(
        "",
        "initial",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--robot",
            "baxter",
            "--initial",
            "neutral",
        ],
    )
    .refused_in(
        &["m.mcap", "-o", "r.mcap", "--initial", "neutral"],
        "--robot",
    ),
    C::accepted(
        "",
        "pointing_down",
        &[
            "m.mcap",
            "-o",
            "r.mcap",
            "--robot",
            "baxter",
            "--pointing-down",
        ],
    )
    .refused_in(&["m.mcap", "-o", "r.mcap", "--pointing-down"], "--robot"),
    C::accepted(
        "",
        "keep_rollout_timing",
        &["m.mcap", "-o", "r.mcap", "--keep-rollout-timing"],
    ),
    C::accepted(
        "",
        "joints_plot",
        &["m.mcap", "--robot", "baxter", "--joints-plot", "j.png"],
    )
    .refused_in(&["m.mcap", "--joints-plot", "j.png"], "--robot"),
    C::accepted("", "rrd", &["m.mcap", "--rrd", "r.rrd"]),
    C::accepted("", "spawn", &["m.mcap", "--spawn"]),
    C::accepted(
        "",
        "connect",
        &["m.mcap", "--connect", "rerun+http://127.0.0.1:9876/proxy"],
    ),
    C::accepted("", "quiet", &["m.mcap", "-o", "r.mcap", "--quiet"]),
    C::accepted("", "verbose", &["m.mcap", "-o", "r.mcap", "-v"]),
    C::accepted("", "help", &["--help"]),
    C::accepted("", "version", &["--version"]),
    C::accepted("info", "rollouts", &["info", "r.mcap"]),
    C::accepted("info", "json", &["info", "r.mcap", "--json"]),
    C::accepted("info", "help", &["info", "--help"]),
];

fn parse(argv: &[&str]) -> Result<Args, clap::Error> {
    cli::try_parse_from::<Args, _, _>(std::iter::once("cdsp-replay").chain(argv.iter().copied()))
}

#[test]
fn every_option_is_accepted_where_it_applies_and_refused_elsewhere() {
    check_every_option("cdsp-replay", Args::command(), CASES, |argv| {
        cli::try_parse_from::<Args, _, _>(argv).map(drop)
    });
}

#[test]
fn a_run_without_outputs_and_the_run_options_beside_info_are_usage_errors() {
    for argv in [&["m.mcap"][..], &["info", "r.mcap", "-o", "x.mcap"]] {
        let e = parse(argv).err().expect("refused");
        assert_eq!(e.exit_code(), 2, "{argv:?}: {e}");
    }
    let e = parse(&["m.mcap"]).err().expect("refused");
    assert!(e.to_string().contains("nothing to write"), "{e}");
    let e = parse(&["info", "r.mcap", "--plot", "p.png"])
        .err()
        .expect("refused");
    let text = e.to_string();
    assert!(
        text.contains("--plot applies only to 'cdsp-replay' without a subcommand"),
        "{text}"
    );
}

#[test]
fn numbers_that_cannot_mean_anything_are_usage_errors() {
    let cases: [(&[&str], &str); 6] = [
        (&["--goal", "1,nan,2"], "--goal"),
        (&["--goal", "1,x"], "--goal"),
        (&["--step", "0"], "--step must be a positive number, got 0"),
        (&["--step=-0.01"], "--step must be a positive number"),
        (&["--tol", "inf"], "--tol must be a positive number"),
        (
            &["--time-limit", "nan"],
            "--time-limit must be a positive number",
        ),
    ];
    for (extra, expected) in cases {
        let argv: Vec<&str> = ["m.mcap", "-o", "r.mcap"]
            .iter()
            .chain(extra)
            .copied()
            .collect();
        let e = parse(&argv).err().expect("refused");
        assert_eq!(e.exit_code(), 2, "{argv:?}: {e}");
        assert!(e.to_string().contains(expected), "{argv:?}: {e}");
    }
    assert!(parse(&[
        "m.mcap",
        "-o",
        "r.mcap",
        "--goal",
        "0.6,0.3,0.1",
        "--step",
        "0.01"
    ])
    .is_ok());
}
