//! The arguments of `cdsp-learn` (their doc comments are its `--help`) and what they mean as settings.

use clap::{Args, Parser, Subcommand, ValueEnum};
use learn::fit::{Family, FitSettings, MetricMode};
use learn::training::DataOptions;
use model::settings::FlowSettings;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "cdsp-learn",
    version,
    about = "Learn a provably contracting vector field from demonstrations (demos.mcap -> model.mcap)",
    long_about = "Fits a vector field x_dot = s*f((x-goal)/s) to the demonstrations of a demos.mcap (from \
cdsp-ingest) and certifies that it is contracting: every trajectory converges exponentially to the goal. The \
default model (--model auto) is a certified flow: f(z) = J_phi(z)^-1 (-K (phi(z) - phi(0))) with phi a global \
diffeomorphism made of ridge shears (cubic splines) and K contracting, fitted end to end to the demonstrations' \
trajectories; the detail of phi is chosen on held-out demonstrations. --model paper fits the paper's network \
f(z) = -Kz + W^T(sigma(U^T z + b) - sigma(b)). Without a subcommand it fits: `cdsp-learn DEMOS... -o MODEL`; \
several demos files are learned together (same frame, dimension and goal), and the model names each with its \
sha256.",
    after_help = "Exit status: 0 on success; 1 when the input is refused or the fit fails, or `certify` finds no \
valid certificate; 2 for invalid options. With --json every subcommand prints one JSON object on stdout \
(keys in docs/pipeline.md); messages and progress go to stderr.",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub fit: FitArgs,
    #[command(flatten)]
    pub log: cli::LogArgs,
}

#[derive(Subcommand)]
pub enum Command {
    /// Recompute the model's contraction certificate from its parameters; exit non-zero if it fails.
    Certify {
        /// The model file (model.mcap).
        model: PathBuf,
        /// Print the result as JSON on stdout (also when the certificate fails; the exit status is 1 then).
        #[arg(long)]
        json: bool,
    },
    /// Print the architecture, goal, rate, fit errors, provenance and lineage of a model: recording(s)
    /// with sha256 -> demos file(s) -> the model.
    Info {
        /// The model file (model.mcap).
        model: PathBuf,
        /// Print everything as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Score a model on demonstrations: vRMSE, SEA (2-D), DTWD, final distance, grid convergence.
    Eval {
        /// The model file (model.mcap).
        model: PathBuf,
        /// The demonstrations to score against (a demos.mcap; a model file works too).
        demos: PathBuf,
        /// Print the scores as JSON on stdout, or with a value write them to that file (`--json=-` is stdout).
        /// Put it after the two files, or use `--json=OUT.json`, so that it does not take one of them.
        #[arg(long, value_name = "OUT.json", num_args = 0..=1, default_missing_value = "-")]
        json: Option<PathBuf>,
        /// Grid points per axis for the convergence test (default 20 in 2-D, 8 in 3-D).
        #[arg(long)]
        grid: Option<usize>,
        /// DTWD on every N-th sample of the demonstration and the rollout (the LASA benchmark uses 10).
        #[arg(long, default_value_t = 1)]
        dtw_stride: usize,
    },
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// The certified flow, its detail chosen on held-out demonstrations (needs 3 or more; with fewer, the
    /// smooth flow).
    Auto,
    /// The certified flow with the --flow-* settings as given.
    Flow,
    /// The paper's network (Ravichandar & Dani 2015) with a sound certificate: --hidden, --rate, --metric.
    Paper,
    /// The paper's network behind a certified residual warp (--warp-layers, default 4, --warp-hidden).
    Warp,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum MetricArg {
    /// M = I (the paper's choice).
    Identity,
    /// Learn M by alternating SDPs over the metric with the network steps.
    Learn,
}

#[derive(Args)]
pub struct FitArgs {
    /// The demonstrations (demos.mcap from cdsp-ingest); several files are learned together, their
    /// demonstrations numbered through the files in the order given (as --demos counts them).
    #[arg(value_name = "DEMOS", required = true)]
    pub inputs: Vec<PathBuf>,
    /// Where to write the model (model.mcap); never the input file.
    #[arg(short, long, value_name = "MODEL", required = true)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub viewer: viewer_blueprints::ViewerArgs,
    /// Indices of the demonstrations to fit on, comma-separated (default: all).
    #[arg(long = "demos", value_name = "LIST", value_delimiter = ',')]
    pub select: Option<Vec<usize>>,
    /// Goal in world units, comma-separated (default: mean end point of the demonstrations).
    #[arg(
        long,
        value_name = "X,Y[,Z]",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub goal: Option<Vec<f64>>,
    /// Refuse the default goal if an end point lies farther than this fraction of the motion size from
    /// the mean end point.
    #[arg(long, default_value_t = DataOptions::default().max_goal_spread)]
    pub max_goal_spread: f64,
    /// Fit on at most this many samples (evenly strided per demonstration); evaluation uses all.
    #[arg(long, default_value_t = DataOptions::default().max_train_samples)]
    pub max_train_samples: usize,
    /// Which model to fit (see the values); the default is the most accurate certified model the data
    /// supports. The options marked with a model apply to it only: with another, they are refused.
    #[arg(long, value_enum, default_value = "auto")]
    pub model: ModelArg,
    /// --model flow: number of ridge-shear layers of the flow.
    #[arg(long, default_value_t = FlowSettings::default().layers)]
    pub flow_layers: usize,
    /// --model flow: spline pieces per profile (on the finest of --flow-levels coarse-to-fine levels).
    #[arg(long, default_value_t = FlowSettings::default().segments)]
    pub flow_segments: usize,
    /// --model flow: coarse-to-fine levels (the splines start with segments / 2^(levels-1) pieces).
    #[arg(long, default_value_t = FlowSettings::default().levels)]
    pub flow_levels: usize,
    /// --model flow: weight of the splines' slope penalty (larger: a smoother, less detailed flow).
    #[arg(long, default_value_t = FlowSettings::default().shear)]
    pub flow_shear: f64,
    /// --model paper, warp: number of hidden sigmoid units h.
    #[arg(long, default_value_t = FitSettings::default().hidden)]
    pub hidden: usize,
    /// --model paper, warp: weight α of the (normalised) velocity error.
    #[arg(long, default_value_t = FitSettings::default().alpha)]
    pub alpha: f64,
    /// --model paper, warp: weight β of the regulariser |W|² + |U|² + |b|².
    #[arg(long, default_value_t = FitSettings::default().beta)]
    pub beta: f64,
    /// --model paper, warp: certified contraction rate λ in 1/s: |z(t)|_M <= exp(-λt)|z(0)|_M (the flow
    /// certifies the rate its fit gives).
    #[arg(long, default_value_t = FitSettings::default().rate)]
    pub rate: f64,
    /// --model paper, warp: maximum number of certified (sequential convex) steps.
    #[arg(long, default_value_t = FitSettings::default().iterations)]
    pub iterations: usize,
    /// --model paper, warp: maximum Levenberg–Marquardt iterations per restart of the warm start.
    #[arg(long, default_value_t = FitSettings::default().lm_iterations)]
    pub lm_iterations: usize,
    /// --model paper, warp: number of seeded random restarts of the warm start.
    #[arg(long, default_value_t = FitSettings::default().restarts)]
    pub restarts: usize,
    /// --model paper, warp: seed of the restarts (same seed and data: byte-identical model file; the
    /// flow's fit has no random start).
    #[arg(long, default_value_t = FitSettings::default().seed)]
    pub seed: u64,
    /// --model paper, warp: metric of the certificate.
    #[arg(long, value_enum, default_value = "identity")]
    pub metric: MetricArg,
    /// --metric learn: number of metric updates.
    #[arg(long, default_value_t = FitSettings::default().metric_rounds)]
    pub metric_rounds: usize,
    /// --model paper, warp: Levenberg–Marquardt only, the paper's Experiment 2 baseline, with no
    /// certificate.
    #[arg(long)]
    pub unconstrained: bool,
    /// Print a JSON summary of the fit on stdout instead of the text lines.
    #[arg(long)]
    pub json: bool,
    /// --model warp: residual layers of the certified warp φ in front of the network (y = φ(z) − φ(0),
    /// y_dot = g(y)).
    #[arg(long, default_value_t = 4)]
    pub warp_layers: usize,
    /// --model warp: hidden tanh units per warp layer.
    #[arg(long, default_value_t = FitSettings::default().warp_hidden)]
    pub warp_hidden: usize,
}

impl cli::CheckedArgs for Cli {
    fn check(&self, given: &cli::Given) -> Result<(), String> {
        match self.command {
            // clap refuses the fit's options beside a subcommand.
            Some(_) => Ok(()),
            None => self.fit.check(given),
        }
    }
}

/// The options of one family of models: refused with another `--model`.
const FLOW_OPTIONS: [&str; 4] = ["flow_layers", "flow_segments", "flow_levels", "flow_shear"];
const NETWORK_OPTIONS: [&str; 10] = [
    "hidden",
    "alpha",
    "beta",
    "rate",
    "iterations",
    "lm_iterations",
    "restarts",
    "seed",
    "metric",
    "unconstrained",
];
const WARP_OPTIONS: [&str; 2] = ["warp_layers", "warp_hidden"];

impl FitArgs {
    /// Options of another model than `--model` chooses are refused, naming the model they belong to.
    fn check(&self, given: &cli::Given) -> Result<(), String> {
        let model = match self.model {
            ModelArg::Auto => "--model auto",
            ModelArg::Flow => "--model flow",
            ModelArg::Paper => "--model paper",
            ModelArg::Warp => "--model warp",
        };
        let network = matches!(self.model, ModelArg::Paper | ModelArg::Warp);
        let flow = self.model == ModelArg::Flow;
        given.only_for(&FLOW_OPTIONS, flow, "--model flow", model)?;
        given.only_for(&NETWORK_OPTIONS, network, "--model paper or warp", model)?;
        given.only_for(
            &WARP_OPTIONS,
            self.model == ModelArg::Warp,
            "--model warp",
            model,
        )?;
        let learned = network && matches!(self.metric, MetricArg::Learn);
        let here = if network { "--metric identity" } else { model };
        given.only_for(&["metric_rounds"], learned, "--metric learn", here)
    }

    /// Which demonstrations and goal.
    pub fn data(&self) -> DataOptions {
        DataOptions {
            demos: self.select.clone(),
            goal: self.goal.clone(),
            max_goal_spread: self.max_goal_spread,
            max_train_samples: self.max_train_samples,
        }
    }

    /// The fit's settings (checked by `FitSettings::validate` before any work).
    pub fn settings(&self) -> FitSettings {
        let (family, warp_layers) = match self.model {
            ModelArg::Auto => (Family::Auto, 0),
            ModelArg::Flow => (Family::Flow, 0),
            ModelArg::Paper => (Family::Network, 0),
            ModelArg::Warp => (Family::Network, self.warp_layers),
        };
        FitSettings {
            family,
            flow: FlowSettings {
                layers: self.flow_layers,
                segments: self.flow_segments,
                levels: self.flow_levels,
                shear: self.flow_shear,
                ..FlowSettings::default()
            },
            hidden: self.hidden,
            alpha: self.alpha,
            beta: self.beta,
            rate: self.rate,
            iterations: self.iterations,
            lm_iterations: self.lm_iterations,
            restarts: self.restarts,
            seed: self.seed,
            metric: match self.metric {
                MetricArg::Identity => MetricMode::Identity,
                MetricArg::Learn => MetricMode::Learn,
            },
            unconstrained: self.unconstrained,
            metric_rounds: self.metric_rounds,
            warp_layers,
            warp_hidden: self.warp_hidden,
            ..FitSettings::default()
        }
    }
}

#[cfg(test)]
mod tests;
