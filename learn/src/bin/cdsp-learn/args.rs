//! The arguments of `cdsp-learn` (their doc comments are its `--help`) and what they mean as settings.

use clap::{Args, Parser, Subcommand};
use learn::options::{Choice, FitOptions};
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
    /// Print a JSON summary of the fit on stdout instead of the text lines.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub options: FitOptions,
}

impl cli::CheckedArgs for Cli {
    fn check(&self, given: &cli::Given) -> Result<(), String> {
        match self.command {
            // clap refuses the fit's options beside a subcommand.
            Some(_) => Ok(()),
            None => match self.fit.options.misplaced(&|id| given.has(id)) {
                Some(m) => Err(format!(
                    "{} applies only to {}, not to {}",
                    given.flag(m.option),
                    flags(m.applies_to),
                    flags(m.chosen)
                )),
                None => Ok(()),
            },
        }
    }
}

/// `--model paper or warp`.
fn flags(choice: Choice) -> String {
    format!("--{} {}", choice.key, choice.values.join(" or "))
}

#[cfg(test)]
mod tests;
