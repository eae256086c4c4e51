//! `cdsp-learn`: fit a certified contracting vector field to demonstrations, and check, inspect and
//! evaluate model files.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use learn::fit::{Family, FitSettings, MetricMode};
use learn::flow_fit::FlowSettings;
use learn::inputs::combine;
use learn::metrics::{evaluate, EvalOptions};
use learn::pipeline::{learn_model, write_learned};
use learn::training::DataOptions;
use learn::Model;
use model::certificate;
use model::lineage::Lineage;
use serde_json::json;
use std::path::{Path, PathBuf};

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
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    fit: FitArgs,
    #[command(flatten)]
    log: cli::LogArgs,
}

#[derive(Subcommand)]
enum Command {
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
enum ModelArg {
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
enum MetricArg {
    /// M = I (the paper's choice).
    Identity,
    /// Learn M by alternating SDPs over the metric with the network steps.
    Learn,
}

#[derive(Args)]
struct FitArgs {
    /// The demonstrations (demos.mcap from cdsp-ingest); several files are learned together, their
    /// demonstrations numbered through the files in the order given (as --demos counts them).
    #[arg(value_name = "DEMOS", required = true)]
    inputs: Vec<PathBuf>,
    /// Where to write the model (model.mcap); never the input file.
    #[arg(short, long, value_name = "MODEL", required = true)]
    output: Option<PathBuf>,
    #[command(flatten)]
    viewer: viewer_blueprints::ViewerArgs,
    /// Indices of the demonstrations to fit on, comma-separated (default: all).
    #[arg(long = "demos", value_name = "LIST", value_delimiter = ',')]
    select: Option<Vec<usize>>,
    /// Goal in world units, comma-separated (default: mean end point of the demonstrations).
    #[arg(
        long,
        value_name = "X,Y[,Z]",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    goal: Option<Vec<f64>>,
    /// Refuse the default goal if an end point lies farther than this fraction of the motion size from
    /// the mean end point.
    #[arg(long, default_value_t = DataOptions::default().max_goal_spread)]
    max_goal_spread: f64,
    /// Fit on at most this many samples (evenly strided per demonstration); evaluation uses all.
    #[arg(long, default_value_t = DataOptions::default().max_train_samples)]
    max_train_samples: usize,
    /// Which model to fit (see the values); the default is the most accurate certified model the data
    /// supports.
    #[arg(long, value_enum, default_value = "auto")]
    model: ModelArg,
    /// --model flow: number of ridge-shear layers of the flow.
    #[arg(long, default_value_t = FlowSettings::default().layers)]
    flow_layers: usize,
    /// --model flow: spline pieces per profile (on the finest of --flow-levels coarse-to-fine levels).
    #[arg(long, default_value_t = FlowSettings::default().segments)]
    flow_segments: usize,
    /// --model flow: coarse-to-fine levels (the splines start with segments / 2^(levels-1) pieces).
    #[arg(long, default_value_t = FlowSettings::default().levels)]
    flow_levels: usize,
    /// --model flow: weight of the splines' slope penalty (larger: a smoother, less detailed flow).
    #[arg(long, default_value_t = FlowSettings::default().shear)]
    flow_shear: f64,
    /// Number of hidden sigmoid units h (--model paper, warp).
    #[arg(long, default_value_t = FitSettings::default().hidden)]
    hidden: usize,
    /// Weight α of the (normalised) velocity error.
    #[arg(long, default_value_t = FitSettings::default().alpha)]
    alpha: f64,
    /// Weight β of the regulariser |W|² + |U|² + |b|².
    #[arg(long, default_value_t = FitSettings::default().beta)]
    beta: f64,
    /// Certified contraction rate λ in 1/s: |z(t)|_M <= exp(-λt)|z(0)|_M.
    #[arg(long, alias = "lambda", default_value_t = FitSettings::default().rate)]
    rate: f64,
    /// Maximum number of certified (sequential convex) steps.
    #[arg(long, default_value_t = FitSettings::default().iterations)]
    iterations: usize,
    /// Maximum Levenberg–Marquardt iterations per restart of the warm start.
    #[arg(long, default_value_t = FitSettings::default().lm_iterations)]
    lm_iterations: usize,
    /// Number of seeded random restarts of the warm start.
    #[arg(long, default_value_t = FitSettings::default().restarts)]
    restarts: usize,
    /// Seed of the restarts (same seed and data: byte-identical model file).
    #[arg(long, default_value_t = FitSettings::default().seed)]
    seed: u64,
    /// Metric of the certificate.
    #[arg(long, value_enum, default_value = "identity")]
    metric: MetricArg,
    /// Number of metric updates with --metric learn.
    #[arg(long, default_value_t = FitSettings::default().metric_rounds)]
    metric_rounds: usize,
    /// Levenberg–Marquardt only: the paper's Experiment 2 baseline, with no certificate.
    #[arg(long)]
    unconstrained: bool,
    /// Print a JSON summary of the fit on stdout instead of the text lines.
    #[arg(long)]
    json: bool,
    /// --model warp: residual layers of the certified warp φ in front of the network (y = φ(z) − φ(0),
    /// y_dot = g(y)).
    #[arg(long, default_value_t = 4)]
    warp_layers: usize,
    /// Hidden tanh units per warp layer.
    #[arg(long, default_value_t = FitSettings::default().warp_hidden)]
    warp_hidden: usize,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    cli.log.init();
    let result = match cli.command {
        Some(Command::Certify { model, json }) => certify(&model, json),
        Some(Command::Info { model, json }) => info(&model, json),
        Some(Command::Eval {
            model,
            demos,
            json,
            grid,
            dtw_stride,
        }) => eval(&model, &demos, json.as_deref(), grid, dtw_stride),
        None => run_fit(cli.fit),
    };
    cli::exit_status(result.map(|()| std::process::ExitCode::SUCCESS))
}

fn run_fit(args: FitArgs) -> Result<()> {
    let (inputs, Some(output)) = (args.inputs, args.output) else {
        bail!("usage: cdsp-learn DEMOS... -o MODEL")
    };
    if inputs.is_empty() {
        bail!("usage: cdsp-learn DEMOS... -o MODEL")
    }
    let run = contract::RunOutputs::hold();
    // The recording must not replace any of the demos files nor the model.
    let not_these: Vec<&Path> = inputs
        .iter()
        .map(PathBuf::as_path)
        .chain([output.as_path()])
        .collect();
    let files = inputs
        .iter()
        .map(|p| formats::read_demonstrations(p).map(|set| (p.clone(), set)))
        .collect::<Result<Vec<_>, _>>()?;
    let layout = viewer_blueprints::Layout::Learn;
    let hashed: Vec<(&Path, &str)> = files
        .iter()
        .map(|(p, set)| (p.as_path(), set.file_sha256.as_deref().unwrap_or_default()))
        .collect();
    let name = viewer_blueprints::RecordingName::of_inputs(layout, &hashed);
    let viewer = args.viewer.open(layout, &name, &not_these)?;
    let (set, demos_inputs) = combine(files, args.max_goal_spread)?;
    let data = DataOptions {
        demos: args.select,
        goal: args.goal,
        max_goal_spread: args.max_goal_spread,
        max_train_samples: args.max_train_samples,
    };
    let (family, warp_layers) = match args.model {
        ModelArg::Auto => (Family::Auto, 0),
        ModelArg::Flow => (Family::Flow, 0),
        ModelArg::Paper => (Family::Network, 0),
        ModelArg::Warp => (Family::Network, args.warp_layers),
    };
    let settings = FitSettings {
        family,
        flow: FlowSettings {
            layers: args.flow_layers,
            segments: args.flow_segments,
            levels: args.flow_levels,
            shear: args.flow_shear,
            ..FlowSettings::default()
        },
        hidden: args.hidden,
        alpha: args.alpha,
        beta: args.beta,
        rate: args.rate,
        iterations: args.iterations,
        lm_iterations: args.lm_iterations,
        restarts: args.restarts,
        seed: args.seed,
        metric: match args.metric {
            MetricArg::Identity => MetricMode::Identity,
            MetricArg::Learn => MetricMode::Learn,
        },
        unconstrained: args.unconstrained,
        metric_rounds: args.metric_rounds,
        warp_layers,
        warp_hidden: args.warp_hidden,
        ..FitSettings::default()
    };
    settings.validate()?;
    tracing::info!(
        demos = set.demos.len(),
        files = inputs.len(),
        "fitting {} ({})",
        match settings.family {
            Family::Auto => "the flow chosen on held-out demonstrations".to_string(),
            Family::Flow => format!("a flow of {} layers", settings.flow.layers),
            Family::Network => format!("the paper's network, h = {}", settings.hidden),
        },
        if settings.unconstrained {
            "unconstrained"
        } else {
            "certified"
        }
    );
    let bar = cli::progress::bar(
        (settings.iterations + 2) as u64,
        "{spinner} [{bar:30}] {pos}/{len} {msg}",
    );
    let mut learned = learn_model(&set, &data, &settings, &mut |r| {
        bar.inc(1);
        bar.set_message(format!(
            "{} objective {:.5} margin {}",
            r.phase,
            r.objective,
            r.constraint_margin
                .map_or("-".into(), |m| format!("{m:.2e}"))
        ));
    })?;
    bar.finish_and_clear();
    learned.model.provenance.inputs = demos_inputs;
    let input_paths: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    write_learned(&output, &learned, &set, &input_paths)?;
    if let Some(viewer) = viewer {
        learn::viewer::log_model(
            viewer.stream(),
            &learned.model,
            &learned.training.demos,
            &learned.progress,
        )?;
        viewer.finish()?;
        tracing::info!("sent the Rerun recording");
    }
    // model.mcap and the .rrd appear together, once both are complete.
    run.commit()?;
    let m = &learned.model;
    if args.json {
        let sha256 = contract::sha256_file(&output)
            .with_context(|| format!("hashing {}", output.display()))?;
        let certificate = m.verify().ok();
        let summary = json!({
            "output": output.display().to_string(),
            "sha256": sha256,
            "inputs": m.provenance.inputs,
            "demos_used": m.provenance.demos_used,
            "samples": m.fit.total_samples,
            "train_samples": m.fit.train_samples,
            "vrmse": m.fit.vrmse,
            "stop": m.fit.stop,
            "family": m.family_name(),
            "selection": m.fit.selection,
            "certified": certificate.is_some(),
            "certificate": certificate.map(|r| json!({ "method": r.method, "rate": r.rate, "margin": r.margin, "proves": r.statements() })),
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!(
        "wrote {}: {} demonstrations, {} samples ({} trained on), vRMSE {:.5}",
        output.display(),
        m.provenance.demos_used.len(),
        m.fit.total_samples,
        m.fit.train_samples,
        m.fit.vrmse
    );
    println!("model: {}; stopped: {}", m.family_name(), m.fit.stop);
    if let Some(sel) = &m.fit.selection {
        print_selection(sel);
    }
    match m.verify() {
        Ok(r) => println!(
            "contracting: {} certificate verified, rate {:.6} 1/s, margin {:.3e}",
            r.method, r.rate, r.margin
        ),
        Err(e) => println!("not certified: {e}"),
    }
    Ok(())
}

fn print_selection(sel: &learn::selection::Selection) {
    let scores: Vec<String> = sel
        .candidates
        .iter()
        .map(|c| match c.held_out_dtwd {
            Some(d) => format!("{} {d:.4}", c.name),
            None => format!("{} (no score)", c.name),
        })
        .collect();
    if sel.held_out.is_empty() {
        println!(
            "chosen: {} (fewer than {} demonstrations: none held out)",
            sel.chosen,
            learn::selection::MIN_DEMOS_TO_CHOOSE
        );
    } else {
        println!(
            "chosen: {} by held-out DTWD on demonstrations {:?}: {}",
            sel.chosen,
            sel.held_out,
            scores.join(", ")
        );
    }
}

/// Model errors name the file themselves.
fn load(path: &Path) -> Result<Model> {
    Ok(Model::load(path)?)
}

fn certify(path: &Path, as_json: bool) -> Result<()> {
    let model = load(path)?;
    let audit = match model.audit() {
        Ok(a) => a,
        Err(e) => {
            if as_json {
                let failed = json!({ "model": path.display().to_string(), "certified": false, "error": e.to_string() });
                println!("{}", serde_json::to_string_pretty(&failed)?);
            }
            return Err(e)
                .with_context(|| format!("{} is not certified as contracting", path.display()));
        }
    };
    let report = &audit.report;
    if as_json {
        let summary = json!({
            "model": path.display().to_string(),
            "certified": true,
            "family": model.family_name(),
            "method": report.method,
            "rate": report.rate,
            "margin": report.margin,
            "metric": report.metric,
            "vertex_margin": audit.vertex_margin,
            "witness_margin": audit.witness_margin,
            "witness_points": audit.witness_points,
            "warp": report.warp,
            "flow": report.flow,
            "proves": report.statements(),
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!(
        "contracting: {} certificate verified from the parameters ({})",
        report.method,
        model.family_name()
    );
    println!("rate:   {} 1/s", report.rate);
    println!("margin: {:.6e} (must be negative)", report.margin);
    println!("metric: {:?}", report.metric);
    if let Some(exact) = audit.vertex_margin {
        println!(
            "vertex check over the 2^{} slope vertices (exact): margin {exact:.6e}",
            model.net.hidden()
        );
    }
    if let Some(b) = &report.warp {
        print_warp_bounds(b);
    }
    if let Some(b) = &report.flow {
        print_flow_bounds(b);
    }
    println!(
        "sampled witness over {} points, |z| from 1e-3 to 1e3: {:.6e}",
        audit.witness_points, audit.witness_margin
    );
    println!("proven:");
    for line in report.statements() {
        println!("  - {line}");
    }
    Ok(())
}

fn print_flow_bounds(b: &model::certificate::FlowBounds) {
    println!(
        "flow: {} ridge shears, slope bounds up to {:.4} (skew up to {:.2e}, each must be <= {})",
        b.layer_slopes.len(),
        b.layer_slopes.iter().copied().fold(0.0, f64::max),
        b.layer_skew.iter().copied().fold(0.0, f64::max),
        certificate::MAX_FLOW_SKEW
    );
    println!(
        "      singular values of the flow's Jacobian in [{:.4e}, {:.4e}] everywhere; metric M_z eigenvalues in [{:.4e}, {:.4e}], condition <= {:.4e}",
        b.jacobian_singular_values[0], b.jacobian_singular_values[1],
        b.metric_eigenvalues[0], b.metric_eigenvalues[1], b.metric_condition
    );
}

fn print_warp_bounds(b: &model::certificate::WarpBounds) {
    println!(
        "warp: {} layers, Lipschitz bounds {:?} (each must be <= {})",
        b.layer_lipschitz.len(),
        b.layer_lipschitz,
        certificate::MAX_LAYER_LIPSCHITZ
    );
    println!(
        "      singular values of the warp's Jacobian in [{:.4e}, {:.4e}] everywhere; metric M_z eigenvalues in [{:.4e}, {:.4e}], condition <= {:.4e}",
        b.jacobian_singular_values[0], b.jacobian_singular_values[1],
        b.metric_eigenvalues[0], b.metric_eigenvalues[1], b.metric_condition
    );
}

fn info(path: &Path, as_json: bool) -> Result<()> {
    let m = load(path)?;
    let sha256 =
        contract::sha256_file(path).with_context(|| format!("hashing {}", path.display()))?;
    let lineage = Lineage::of_model(&m.provenance, &path.display().to_string(), &sha256);
    let certificate = m.verify();
    if as_json {
        let summary = json!({
            "model": path.display().to_string(),
            "sha256": sha256,
            "format_version": m.format_version,
            "dim": m.dim,
            "family": m.family_name(),
            "hidden": m.net.hidden(),
            "warp": m.warp_bounds,
            "flow": m.flow_bounds,
            "selection": m.fit.selection,
            "goal": m.goal,
            "scale": m.scale,
            "certified": certificate.is_ok(),
            "certificate": match &certificate {
                Ok(r) => json!({ "method": r.method, "rate": r.rate, "margin": r.margin, "proves": r.statements() }),
                Err(e) => json!({ "error": e.to_string() }),
            },
            "fit": m.fit,
            "settings": m.settings,
            "data": m.data,
            "provenance": m.provenance,
            "lineage": lineage,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!("model {} (format {})", path.display(), m.format_version);
    println!("family: {}, n = {}", m.family_name(), m.dim);
    match (&m.flow, &m.warp) {
        (Some(_), _) => println!(
            "architecture: f(z) = J_phi(z)^-1 (-K (phi(z) - phi(0))), phi = ridge shears z + V t(a^T z), K = {:?}",
            m.net.k()
        ),
        (None, Some(w)) => println!(
            "architecture: f(z) = J_phi(z)^-1 g(phi(z) - phi(0)), g(y) = -Ky + W^T(sigma(U^T y + b) - sigma(b)), h = {}, phi = {} residual layers z + V^T tanh(A z + c) of {:?} units",
            m.net.hidden(),
            w.layers().len(),
            w.layers().iter().map(|l| l.hidden).collect::<Vec<_>>()
        ),
        (None, None) => println!(
            "architecture: f(z) = -Kz + W^T(sigma(U^T z + b) - sigma(b)), h = {}",
            m.net.hidden()
        ),
    }
    if let Some(b) = &m.warp_bounds {
        print_warp_bounds(b);
    }
    if let Some(b) = &m.flow_bounds {
        print_flow_bounds(b);
    }
    if let Some(sel) = &m.fit.selection {
        print_selection(sel);
    }
    println!("goal: {:?}, scale s = {}", m.goal, m.scale);
    match certificate {
        Ok(r) => {
            println!(
                "contracting: yes ({} certificate, rate {} 1/s, margin {:.3e}); proven:",
                r.method, r.rate, r.margin
            );
            for line in r.statements() {
                println!("  - {line}");
            }
        }
        Err(e) => println!("contracting: not certified ({e})"),
    }
    println!(
        "fit: stop = {}, objective {:.6} (unconstrained {:.6}), {} certified steps",
        m.fit.stop, m.fit.objective, m.fit.unconstrained_objective, m.fit.certified_steps
    );
    println!(
        "     vRMSE {:.6} over {} samples ({} trained on), end-point spread {:.4}",
        m.fit.vrmse, m.fit.total_samples, m.fit.train_samples, m.fit.goal_spread
    );
    println!("settings: {}", serde_json::to_string(&m.settings)?);
    println!(
        "provenance: cdsp {}; demonstrations {:?}",
        m.provenance.tool_version, m.provenance.demos_used
    );
    println!("lineage:\n{lineage}");
    Ok(())
}

fn eval(
    model_path: &Path,
    demos_path: &Path,
    json: Option<&Path>,
    grid: Option<usize>,
    dtw_stride: usize,
) -> Result<()> {
    let model = load(model_path)?;
    let set = formats::read_demonstrations(demos_path)?;
    if set.record.dim != model.dim {
        bail!(
            "the model is {}-D but {} holds {}-D demonstrations",
            model.dim,
            demos_path.display(),
            set.record.dim
        );
    }
    let mut opts = EvalOptions::for_dim(model.dim);
    if let Some(g) = grid {
        opts.grid_per_axis = g;
    }
    opts.dtw_stride = dtw_stride;
    let labels: Vec<usize> = (0..set.demos.len()).collect();
    let e = evaluate(&model, &set.demos, &labels, &opts);
    if json == Some(Path::new("-")) {
        // The same object as `--json FILE` writes, and nothing else on stdout.
        println!("{}", serde_json::to_string_pretty(&e)?);
        return Ok(());
    }
    match model.verify() {
        Ok(r) => println!(
            "model: contracting ({} certificate, rate {} 1/s)",
            r.method, r.rate
        ),
        Err(_) => println!("model: not certified"),
    }
    println!(
        "vRMSE {:.6}  DTWD {:.6}{}",
        e.vrmse,
        e.dtwd,
        e.sea.map_or(String::new(), |s| format!("  SEA {s:.6}"))
    );
    println!("converged from {}/{} grid starts ({:.1} %), tolerance {:.4}, time limit {:.1} s; worst final distance from demo starts {:.6}", e.converged_starts, e.grid_starts, 100.0 * e.convergence, e.tolerance, e.time_limit_s, e.max_final_distance);
    for d in &e.per_demo {
        println!(
            "  demo {}: vRMSE {:.6} DTWD {:.6}{} final distance {:.6}{}",
            d.demo,
            d.vrmse,
            d.dtwd,
            d.sea.map_or(String::new(), |s| format!(" SEA {s:.6}")),
            d.final_distance,
            d.time_to_goal_ratio
                .map_or(String::new(), |r| format!(" time to goal x{r:.2}"))
        );
    }
    if let Some(path) = json {
        let mut out = contract::AtomicOutput::create(path, &[model_path, demos_path])?;
        serde_json::to_writer_pretty(&mut out, &e)?;
        std::io::Write::write_all(&mut out, b"\n")?;
        out.commit()?;
    }
    Ok(())
}
