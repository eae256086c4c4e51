//! Every option of `cdsp-learn`: accepted where it applies, refused as a usage error (exit status 2)
//! naming the model it belongs to elsewhere.

use super::Cli;
use clap::CommandFactory;
use testkit::options::{check_every_option, OptionCase as C};

const CASES: &[C] = &[
    C::accepted("", "inputs", &["a.mcap", "b.mcap", "-o", "m.mcap"]),
    C::accepted("", "output", &["d.mcap", "-o", "m.mcap"]),
    C::accepted("", "rrd", &["d.mcap", "-o", "m.mcap", "--rrd", "t.rrd"]),
    C::accepted("", "spawn", &["d.mcap", "-o", "m.mcap", "--spawn"]),
    C::accepted(
        "",
        "connect",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--connect",
            "rerun+http://127.0.0.1:9876/proxy",
        ],
    ),
    C::accepted("", "select", &["d.mcap", "-o", "m.mcap", "--demos", "0,2"]),
    C::accepted(
        "",
        "goal",
        &["d.mcap", "-o", "m.mcap", "--goal", "0.1,-0.2,0.3"],
    ),
    C::accepted(
        "",
        "max_goal_spread",
        &["d.mcap", "-o", "m.mcap", "--max-goal-spread", "0.2"],
    ),
    C::accepted(
        "",
        "max_train_samples",
        &["d.mcap", "-o", "m.mcap", "--max-train-samples", "300"],
    ),
    C::accepted("", "model", &["d.mcap", "-o", "m.mcap", "--model", "paper"]),
    C::accepted(
        "",
        "flow_layers",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "flow",
            "--flow-layers",
            "6",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--flow-layers", "6"],
        "--model flow",
    ),
    C::accepted(
        "",
        "flow_segments",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "flow",
            "--flow-segments",
            "16",
        ],
    )
    .refused_in(
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--flow-segments",
            "16",
        ],
        "--model flow",
    ),
    C::accepted(
        "",
        "flow_levels",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "flow",
            "--flow-levels",
            "2",
        ],
    )
    .refused_in(
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "warp",
            "--flow-levels",
            "2",
        ],
        "--model flow",
    ),
    C::accepted(
        "",
        "flow_shear",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "flow",
            "--flow-shear",
            "0.01",
        ],
    )
    .refused_in(
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "auto",
            "--flow-shear",
            "0.01",
        ],
        "--model flow",
    ),
    C::accepted(
        "",
        "hidden",
        &[
            "d.mcap", "-o", "m.mcap", "--model", "paper", "--hidden", "4",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--model", "flow", "--hidden", "4"],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "alpha",
        &["d.mcap", "-o", "m.mcap", "--model", "warp", "--alpha", "2"],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--alpha", "2"],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "beta",
        &[
            "d.mcap", "-o", "m.mcap", "--model", "paper", "--beta", "0.001",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--beta", "0.001"],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "rate",
        &[
            "d.mcap", "-o", "m.mcap", "--model", "paper", "--rate", "0.5",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--rate", "0.5"],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "iterations",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--iterations",
            "10",
        ],
    )
    .refused_in(
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "flow",
            "--iterations",
            "10",
        ],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "lm_iterations",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--lm-iterations",
            "50",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--lm-iterations", "50"],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "restarts",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--restarts",
            "2",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--restarts", "2"],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "seed",
        &["d.mcap", "-o", "m.mcap", "--model", "warp", "--seed", "3"],
    ),
    C::accepted(
        "",
        "metric",
        &[
            "d.mcap", "-o", "m.mcap", "--model", "paper", "--metric", "learn",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--metric", "learn"],
        "--model paper or warp",
    ),
    C::accepted(
        "",
        "metric_rounds",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--metric",
            "learn",
            "--metric-rounds",
            "2",
        ],
    )
    .refused_in(
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--metric-rounds",
            "2",
        ],
        "--metric learn",
    ),
    C::accepted(
        "",
        "unconstrained",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--unconstrained",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--unconstrained"],
        "--model paper or warp",
    ),
    C::accepted("", "json", &["d.mcap", "-o", "m.mcap", "--json"]),
    C::accepted(
        "",
        "warp_layers",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "warp",
            "--warp-layers",
            "2",
        ],
    )
    .refused_in(
        &["d.mcap", "-o", "m.mcap", "--warp-layers", "2"],
        "--model warp",
    ),
    C::accepted(
        "",
        "warp_hidden",
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "warp",
            "--warp-hidden",
            "4",
        ],
    )
    .refused_in(
        &[
            "d.mcap",
            "-o",
            "m.mcap",
            "--model",
            "paper",
            "--warp-hidden",
            "4",
        ],
        "--model warp",
    ),
    C::accepted("", "quiet", &["-q", "d.mcap", "-o", "m.mcap"]),
    C::accepted("", "verbose", &["d.mcap", "-o", "m.mcap", "-vv"]),
    C::accepted("", "help", &["--help"]),
    C::accepted("", "version", &["--version"]),
    C::accepted("certify", "model", &["certify", "m.mcap"]),
    C::accepted("certify", "json", &["certify", "m.mcap", "--json"]),
    C::accepted("certify", "help", &["certify", "--help"]),
    C::accepted("info", "model", &["info", "m.mcap"]),
    C::accepted("info", "json", &["info", "--json", "m.mcap"]),
    C::accepted("info", "help", &["info", "--help"]),
    C::accepted("eval", "model", &["eval", "m.mcap", "d.mcap"]),
    C::accepted("eval", "demos", &["eval", "m.mcap", "d.mcap"]),
    C::accepted(
        "eval",
        "json",
        &["eval", "m.mcap", "d.mcap", "--json=scores.json"],
    ),
    C::accepted("eval", "grid", &["eval", "m.mcap", "d.mcap", "--grid", "5"]).refused_in(
        &["d.mcap", "-o", "m.mcap", "--grid", "5"],
        "--grid applies only to 'cdsp-learn eval'",
    ),
    C::accepted(
        "eval",
        "dtw_stride",
        &["eval", "m.mcap", "d.mcap", "--dtw-stride", "10"],
    )
    .refused_in(
        &["info", "m.mcap", "--dtw-stride=10"],
        "--dtw-stride applies only to 'cdsp-learn eval'",
    ),
    C::accepted("eval", "help", &["eval", "--help"]),
];

#[test]
fn every_option_is_accepted_where_it_applies_and_refused_elsewhere() {
    check_every_option("cdsp-learn", Cli::command(), CASES, |argv| {
        cli::try_parse_from::<Cli, _, _>(argv).map(drop)
    });
}

#[test]
fn the_fit_options_are_refused_beside_a_subcommand() {
    let e = cli::try_parse_from::<Cli, _, _>(["cdsp-learn", "certify", "m.mcap", "--hidden", "4"])
        .err()
        .expect("refused");
    assert_eq!(e.exit_code(), 2, "{e}");
    let text = e.to_string();
    assert!(
        text.contains("--hidden applies only to 'cdsp-learn' without a subcommand"),
        "{text}"
    );
}
