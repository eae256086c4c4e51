//! `cdsp-learn`: fit a certified contracting vector field to demonstrations, and check, inspect and
//! evaluate model files. Parsing arguments is here (`args`); the work and what is printed are the library's.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

mod args;

use anyhow::{bail, Context, Result};
use args::{Cli, Command, FitArgs};
use contract::McapFile;
use learn::inputs::combine;
use learn::metrics::{evaluate, EvalOptions};
use learn::report::{CertifyReport, EvalReport, FitReport, ModelInfo};
use learn::{learn_model, write_learned, Family, Model};
use std::path::{Path, PathBuf};

fn main() -> std::process::ExitCode {
    cli::remove_outputs_on_interrupt();
    let cli: Cli = cli::parse();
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
    // clap requires both without a subcommand.
    let (inputs, Some(output)) = (&args.inputs, &args.output) else {
        return Err(cli::usage("usage: cdsp-learn DEMOS... -o MODEL"));
    };
    let settings = args.options.settings();
    // The settings come from the command line alone: one that cannot be fitted is a usage error.
    learn::fit::check_settings(&settings).map_err(cli::usage)?;
    let run = contract::RunOutputs::hold();
    // The recording must not replace any of the demos files nor the model.
    let input_paths: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let not_these: Vec<&Path> = input_paths
        .iter()
        .copied()
        .chain([output.as_path()])
        .collect();
    let files = inputs
        .iter()
        .map(|p| formats::read_demonstrations(p).map(|set| (p.clone(), set)))
        .collect::<Result<Vec<_>, _>>()?;
    let layout = viewer_blueprints::Layout::Learn;
    let hashed: Vec<(&Path, &str)> = (files.iter())
        .map(|(p, set)| (p.as_path(), set.file_sha256.as_deref().unwrap_or_default()))
        .collect();
    let name = viewer_blueprints::RecordingName::of_inputs(layout, &hashed);
    let viewer = args.viewer.open(layout, &name, &not_these)?;
    let (set, demos_inputs) = combine(files, args.options.max_goal_spread)?;
    tracing::info!(
        demos = set.demos.len(),
        files = inputs.len(),
        "fitting {} ({})",
        match settings.family {
            Family::Auto => "the default flow (--model auto)".to_string(),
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
    let mut learned = learn_model(
        &set,
        &args.options.data(),
        &settings,
        learn::Cancel::never(),
        &mut |r| {
            bar.inc(1);
            let margin = r
                .constraint_margin
                .map_or("-".into(), |m| format!("{m:.2e}"));
            bar.set_message(format!(
                "{} objective {:.5} margin {margin}",
                r.phase, r.objective
            ));
        },
    )?;
    bar.finish_and_clear();
    learned.model.provenance.inputs = demos_inputs;
    write_learned(output, &learned, &set, &input_paths)?;
    if let Some(viewer) = viewer {
        let (m, t) = (&learned.model, &learned.training);
        model_viewer::log_model(viewer.stream(), m, &t.demos, &learned.progress)?;
        viewer.finish()?;
        tracing::info!("sent the Rerun recording");
    }
    // model.mcap and the .rrd appear together, once both are complete.
    run.commit()?;
    let sha256 =
        contract::sha256_file(output).with_context(|| format!("hashing {}", output.display()))?;
    let report = FitReport {
        output,
        sha256: &sha256,
        model: &learned.model,
    };
    cli::print(args.json, &report.json(), &report)
}

fn certify(path: &Path, as_json: bool) -> Result<()> {
    let model = Model::load(path)?;
    let audit = match model.audit() {
        Ok(audit) => audit,
        Err(e) => {
            if as_json {
                cli::print(true, &CertifyReport::failed_json(path, &e), &"")?;
            }
            return Err(e)
                .with_context(|| format!("{} is not certified as contracting", path.display()));
        }
    };
    let report = CertifyReport {
        path,
        model: &model,
        audit,
    };
    cli::print(as_json, &report.json(), &report)
}

fn info(path: &Path, as_json: bool) -> Result<()> {
    let file = McapFile::open(path)?;
    let model = Model::from_file(&file)?;
    let sha256 = file.sha256();
    let info = ModelInfo {
        path,
        sha256: &sha256,
        model: &model,
    };
    cli::print(as_json, &info.json(), &info)
}

fn eval(
    model_path: &Path,
    demos_path: &Path,
    json: Option<&Path>,
    grid: Option<usize>,
    dtw_stride: usize,
) -> Result<()> {
    let model = Model::load(model_path)?;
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
    opts.grid_per_axis = grid.unwrap_or(opts.grid_per_axis);
    opts.dtw_stride = dtw_stride;
    let labels: Vec<usize> = (0..set.demos.len()).collect();
    let e = evaluate(&model, &set.demos, &labels, &opts);
    // `--json` alone (`-`): the same object as `--json FILE` writes, and nothing else on stdout.
    let to_stdout = json == Some(Path::new("-"));
    let report = EvalReport {
        model: &model,
        evaluation: &e,
    };
    cli::print(to_stdout, &serde_json::to_value(&e)?, &report)?;
    if let Some(path) = json.filter(|_| !to_stdout) {
        let mut out = contract::AtomicOutput::create(path, &[model_path, demos_path])?;
        serde_json::to_writer_pretty(&mut out, &e)?;
        std::io::Write::write_all(&mut out, b"\n")?;
        out.commit()?;
    }
    Ok(())
}
