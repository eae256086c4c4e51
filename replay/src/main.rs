//! `cdsp-replay`: generate motions from a learned model into MCAP (and a PNG).
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use contract::{topics, McapFile};
use model::integrate::{Method, StopRule};
use model::lineage::{FileRef, Lineage};
use replay::generate::{Plan, Provenance, Request, Settings};
use replay::obstacles::Scene;
use replay::perturb::PerturbSpec;
use replay::robot_sink::{self, RobotSetup};
use replay::starts::{Aabb, StartSpec};
use replay::task::Task;
use replay::{mcap_sink, plot};
use serde::Serialize;
use serde_json::json;
use std::path::{Path, PathBuf};
use tracing::info;

#[derive(Clone, Copy, ValueEnum)]
enum Integrator {
    /// Classic fixed-step Runge-Kutta 4 (step: --step).
    Rk4,
    /// Adaptive Dormand-Prince 5(4) (tolerances: --rtol, --atol; largest step: --step).
    Dopri,
}

/// Replays a learned contracting model: rollouts from chosen starts (optionally towards a new goal,
/// perturbed, around obstacles) or a task of reaching segments, written as a ROS 2 MCAP file with the
/// demonstrations for comparison, and optionally drawn as a PNG.
#[derive(Parser)]
#[command(
    name = "cdsp-replay",
    version,
    about,
    long_about = None,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "`cdsp-replay info ROLLOUTS.mcap` shows what a rollouts file was made from. Exit status: 0 on \
success; 1 when an input is refused (including an uncertified model without --allow-uncertified) or an output \
cannot be written; 2 for invalid options; 130 when interrupted (no output is left behind)."
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,

    /// The model.mcap written by cdsp-learn (it also carries the training demonstrations).
    #[arg(value_name = "MODEL", required = true)]
    model: Option<PathBuf>,

    /// Print a JSON summary on stdout (outputs, model, rollout counts, lineage) instead of the text lines.
    #[arg(long)]
    json: bool,

    /// Output MCAP file (profile ros2): /cdsp/rollouts/<k>/position, /cdsp/obstacles, /cdsp/goals,
    /// /cdsp/demos/<k>/position, /cdsp/replay/events and the cdsp.replay metadata record.
    #[arg(short, long, value_name = "OUT.mcap")]
    output: Option<PathBuf>,

    /// Also draw the result into this PNG (2-D: with the field's streamlines; 3-D: three views).
    #[arg(long, value_name = "OUT.png")]
    plot: Option<PathBuf>,

    /// Where rollouts start: `demos` (each demonstration's start), `random:N` (uniform in the
    /// demonstrations' box grown by --start-margin, seeded by --seed), `grid:NxN[xN]` (over that box),
    /// or a CSV file with one `x,y[,z]` start per line.
    #[arg(long, default_value = "demos", value_name = "SPEC")]
    starts: String,

    /// Seed of random starts and perturbations (the same seed gives byte-identical output).
    #[arg(long, default_value_t = 0)]
    seed: u64,

    /// Reach this goal instead of the model's training goal (comma-separated, e.g. 0.6,0.3,0.1).
    #[arg(long, value_name = "X,Y[,Z]", allow_hyphen_values = true)]
    goal: Option<String>,

    /// A task file (TOML) of reaching segments per arm; replaces --starts and --goal.
    #[arg(long, value_name = "TASK.toml", conflicts_with_all = ["starts", "goal"])]
    task: Option<PathBuf>,

    /// Perturb every rollout after a step: `step=50,max=1.0` translates the state by a random vector
    /// of length uniform in [0, max]; repeat the option for several perturbations.
    #[arg(long, value_name = "step=N,max=M")]
    perturb: Vec<String>,

    /// A scene file (TOML) of obstacles (points, spheres, boxes) and the method avoiding them
    /// (`potential` or `modulation`).
    #[arg(long, value_name = "SCENE.toml")]
    obstacles: Option<PathBuf>,

    /// Integrator.
    #[arg(long, value_enum, default_value = "rk4")]
    integrator: Integrator,

    /// RK4 step, or Dormand-Prince's largest step, in seconds [default: the model's sample period].
    #[arg(long, value_name = "SECONDS")]
    step: Option<f64>,

    /// Dormand-Prince relative tolerance.
    #[arg(long, default_value_t = 1e-6)]
    rtol: f64,

    /// Dormand-Prince absolute tolerance (world units).
    #[arg(long, default_value_t = 1e-8)]
    atol: f64,

    /// A rollout has converged within this distance of its goal (world units)
    /// [default: 1 % of the largest distance of a demonstration start from the goal].
    #[arg(long, value_name = "DISTANCE")]
    tol: Option<f64>,

    /// Longest simulated time per rollout, seconds [default: 5 x the longest demonstration, at least 10 s].
    #[arg(long, value_name = "SECONDS")]
    time_limit: Option<f64>,

    /// Goals must lie in this box: xmin,ymin[,zmin],xmax,ymax[,zmax] (a task file's [workspace] wins).
    #[arg(long, value_name = "MIN..,MAX..", allow_hyphen_values = true)]
    workspace: Option<String>,

    /// Box for random and grid starts (same format as --workspace) instead of the demonstrations' box.
    #[arg(long, value_name = "MIN..,MAX..", allow_hyphen_values = true)]
    start_box: Option<String>,

    /// How far the demonstrations' box is grown on every side for random and grid starts, as a
    /// fraction of its largest side.
    #[arg(long, default_value_t = 0.25)]
    start_margin: f64,

    /// Replay a model whose contraction certificate is missing or does not verify (e.g. one fitted
    /// with --unconstrained); the output is marked uncertified.
    #[arg(long)]
    allow_uncertified: bool,

    /// Drive this robot (known: baxter) with the generated motions: each task segment moves its arm, mapped
    /// into the robot base frame (--frame) and solved by IK; the MCAP output gains /robot/joint_states (all
    /// 14 joints), /tf, /robot_description and /robot/<arm>/{target,gripper}, the cdsp.replay metadata a
    /// per-segment report (worst IK error, peak joint speeds against the URDF limits).
    #[arg(long, value_name = "ROBOT")]
    robot: Option<String>,

    /// Move only this arm (left or right): the other arm's task segments are left out, and rollouts that
    /// name no arm move this one [default: each segment's own arm; armless rollouts move the left arm].
    #[arg(long, value_name = "ARM", requires = "robot")]
    arm: Option<String>,

    /// The robot's URDF (e.g. Rethink's baxter.urdf; meshes are not needed) [default: the bundled Baxter].
    #[arg(long, value_name = "ROBOT.urdf", requires = "robot")]
    urdf: Option<PathBuf>,

    /// Person -> robot transform (TOML: translation, optional scale and [rotation] rpy/quaternion/matrix)
    /// [default: the bundled sample's, sample_logs/robot_from_person.toml].
    #[arg(long, value_name = "FRAME.toml", requires = "robot")]
    frame: Option<PathBuf>,

    /// Arm configurations before the first motion: `neutral`, 7 joint values for the left arm (s0,s1,e0,
    /// e1,w0,w1,w2, rad; the right arm mirrors them) or 14 (left then right). Before the task both arms
    /// move from it to their paths' first points (the approach, at most half the joint speed limits).
    #[arg(
        long,
        value_name = "neutral|Q,..",
        default_value = "neutral",
        allow_hyphen_values = true,
        requires = "robot"
    )]
    initial: String,

    /// Also keep the gripper pointing down (IK with an axis task), not only on the path.
    #[arg(long, requires = "robot")]
    pointing_down: bool,

    /// Publish the robot's motions at the rollouts' own pace even where a joint would exceed its URDF speed
    /// limit (reported as a warning) [default: such a motion is slowed down, as a whole, until its fastest
    /// joint stays within its limit, and everything after it moves later; the report says "slowed xK"].
    #[arg(long, requires = "robot")]
    keep_rollout_timing: bool,

    /// Draw the robot's joint trajectories (with their limits) into this PNG.
    #[arg(long, value_name = "OUT.png", requires = "robot")]
    joints_plot: Option<PathBuf>,

    #[command(flatten)]
    viewer: viewer_blueprints::ViewerArgs,

    #[command(flatten)]
    log: cli::LogArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Show what a rollouts file was made from: its model, and the chain back to the recording
    /// (recording path + sha256 -> demos sha256 -> model sha256 -> the rollouts' sha256).
    Info {
        /// A rollouts.mcap written by cdsp-replay.
        rollouts: PathBuf,
        /// Print it as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
}

/// A model's lineage followed by the rollouts made from it (`lineage` keys plus `rollouts`).
#[derive(Serialize)]
struct RolloutLineage {
    #[serde(flatten)]
    model: Lineage,
    rollouts: Option<FileRef>,
}

impl std::fmt::Display for RolloutLineage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.model)?;
        match &self.rollouts {
            Some(r) => write!(f, "\n-> rollouts  {r}"),
            None => Ok(()),
        }
    }
}

/// `cdsp-replay info`: the `cdsp.replay` record of a rollouts file, with the model's provenance it carries.
fn info(path: &Path, as_json: bool) -> Result<()> {
    let file = McapFile::open(path)?;
    let record = file.metadata(topics::METADATA_REPLAY, "cdsp-replay")?;
    let field = |key: &str| -> Result<serde_json::Value> {
        let text = record
            .get(key)
            .ok_or_else(|| anyhow!("{}: the cdsp.replay record has no {key:?}", path.display()))?;
        serde_json::from_str(text)
            .with_context(|| format!("{}: cdsp.replay {key:?} is not JSON", path.display()))
    };
    let model_path: Option<String> = serde_json::from_value(field("model_path")?)?;
    let model_sha256: Option<String> = serde_json::from_value(field("model_sha256")?)?;
    let provenance: model::file::Provenance = serde_json::from_value(
        field("lineage")?["model_provenance"].clone(),
    )
    .with_context(|| {
        format!(
            "{}: cdsp.replay lineage has no readable model provenance",
            path.display()
        )
    })?;
    let sha256 =
        contract::sha256_file(path).with_context(|| format!("hashing {}", path.display()))?;
    let lineage = RolloutLineage {
        model: Lineage::of_model(
            &provenance,
            model_path.as_deref().unwrap_or("-"),
            model_sha256.as_deref().unwrap_or("-"),
        ),
        rollouts: Some(FileRef {
            path: Some(path.display().to_string()),
            sha256,
        }),
    };
    let summary = field("summary")?;
    let certified: bool = serde_json::from_value(field("certified")?)?;
    if as_json {
        let out = json!({
            "rollouts": path.display().to_string(),
            "certified": certified,
            "summary": summary,
            "settings": field("settings")?,
            "lineage": lineage,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let count = |key: &str| summary[key].as_u64().unwrap_or(0);
        println!(
            "rollouts {}: {}/{} converged, {} stuck, {} diverged, {} penetrating{}",
            path.display(),
            count("converged"),
            count("rollouts"),
            count("stuck"),
            count("diverged"),
            count("penetrating"),
            if certified {
                ""
            } else {
                " (model not certified)"
            }
        );
        println!("lineage:\n{lineage}");
    }
    Ok(())
}

fn numbers(s: &str, what: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .with_context(|| format!("{what}: {x:?} is not a number"))
        })
        .collect::<Result<_>>()?;
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        bail!("{what}: {x} is not a finite number");
    }
    Ok(v)
}

fn parse_box(s: &str, dim: usize, what: &str) -> Result<Aabb> {
    let v = numbers(s, what)?;
    if v.len() != 2 * dim {
        bail!(
            "{what} needs {} numbers for a {dim}-D model (min then max), got {}",
            2 * dim,
            v.len()
        );
    }
    let mut b = Aabb {
        min: [0.0; 3],
        max: [0.0; 3],
    };
    b.min[..dim].copy_from_slice(&v[..dim]);
    b.max[..dim].copy_from_slice(&v[dim..]);
    if (0..dim).any(|i| b.min[i] >= b.max[i]) {
        bail!(
            "{what}: every max must exceed its min ({:?} .. {:?})",
            &b.min[..dim],
            &b.max[..dim]
        );
    }
    Ok(b)
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    args.log.init();
    cli::exit_status(run(args).map(|()| std::process::ExitCode::SUCCESS))
}

fn run(args: Args) -> Result<()> {
    if let Some(Command::Info { rollouts, json }) = &args.command {
        return info(rollouts, *json);
    }
    let model_path = args
        .model
        .clone()
        .ok_or_else(|| anyhow!("usage: cdsp-replay MODEL -o OUT.mcap (see --help)"))?;
    let outputs = contract::RunOutputs::hold();
    if args.output.is_none()
        && args.plot.is_none()
        && args.joints_plot.is_none()
        && args.viewer.target().is_none()
    {
        bail!("nothing to write: give -o OUT.mcap, --plot OUT.png, --joints-plot OUT.png and/or --rrd/--spawn/--connect");
    }
    let robot_setup = args
        .robot
        .as_deref()
        .map(|name| {
            RobotSetup::load(
                name,
                args.arm.as_deref(),
                args.urdf.as_deref(),
                args.frame.as_deref(),
                &args.initial,
                args.pointing_down,
                if args.keep_rollout_timing {
                    robot_sink::Timing::AsGenerated
                } else {
                    robot_sink::Timing::WithinLimits
                },
            )
        })
        .transpose()?;
    let loaded = model::load(&model_path, args.allow_uncertified)?;
    let inputs: Vec<&Path> = [
        Some(model_path.as_path()),
        args.task.as_deref(),
        args.obstacles.as_deref(),
        args.urdf.as_deref(),
        args.frame.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    // The recording must not replace an input nor another output of this run.
    let not_these: Vec<&Path> = inputs
        .iter()
        .copied()
        .chain(args.output.as_deref())
        .chain(args.plot.as_deref())
        .chain(args.joints_plot.as_deref())
        .collect();
    let layout = if robot_setup.is_some() {
        viewer_blueprints::Layout::Baxter
    } else {
        viewer_blueprints::Layout::Replay
    };
    let name = viewer_blueprints::RecordingName::of_inputs(
        layout,
        &[(model_path.as_path(), loaded.sha256.as_str())],
    );
    let viewer = args.viewer.open(layout, &name, &not_these)?;
    let dim = loaded.model.dim();
    if !loaded.certification.is_certified() {
        tracing::warn!(
            "model is not certified; rollouts may not converge (output marked uncertified)"
        );
    }
    let demos = loaded.demos.demos.clone();
    let goal = loaded.model.goal().to_vec();
    let start_extent = demos
        .iter()
        .filter_map(|d| d.start())
        .map(|s| {
            (0..dim)
                .map(|i| (s[i] - goal[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    let tol = args.tol.unwrap_or(if start_extent > 0.0 {
        0.01 * start_extent
    } else {
        1e-3
    });
    let longest = demos.iter().map(|d| d.duration_s()).fold(0.0, f64::max);
    let time_limit_s = args.time_limit.unwrap_or((5.0 * longest).max(10.0));
    let step_s = args.step.unwrap_or_else(|| loaded.model.sample_period_s());
    for (v, what) in [
        (tol, "--tol"),
        (time_limit_s, "--time-limit"),
        (step_s, "--step (or the model's sample period)"),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{what} must be a positive number, got {v}");
        }
    }
    let method = match args.integrator {
        Integrator::Rk4 => Method::Rk4 { step_s },
        Integrator::Dopri => Method::DormandPrince {
            rtol: args.rtol,
            atol: args.atol,
            max_step_s: step_s,
        },
    };
    let plan = match &args.task {
        Some(path) => Plan::Task {
            task: Task::load(path, dim)?,
        },
        None => Plan::Starts {
            starts: args.starts.parse::<StartSpec>()?,
            goal: args
                .goal
                .as_deref()
                .map(|g| numbers(g, "--goal"))
                .transpose()?,
        },
    };
    let perturbations = args
        .perturb
        .iter()
        .map(|p| p.parse::<PerturbSpec>())
        .collect::<Result<Vec<_>, _>>()?;
    let scene = args.obstacles.as_deref().map(Scene::load).transpose()?;
    let settings = Settings {
        plan,
        method,
        stop: StopRule {
            goal_tolerance: tol,
            time_limit_s,
        },
        seed: args.seed,
        perturbations,
        workspace: args
            .workspace
            .as_deref()
            .map(|w| parse_box(w, dim, "--workspace"))
            .transpose()?,
        start_box: args
            .start_box
            .as_deref()
            .map(|w| parse_box(w, dim, "--start-box"))
            .transpose()?,
        start_margin: args.start_margin,
    };
    let frame_id = demos
        .first()
        .map(|d| d.frame_id.clone())
        .unwrap_or_else(|| loaded.demos.record.frame_id.clone());
    let request = Request {
        field: &loaded.model,
        demos,
        frame_id,
        scene,
        settings,
        provenance: Provenance {
            model_path: Some(model_path.display().to_string()),
            model_sha256: Some(loaded.sha256.clone()),
            certification: loaded.certification.clone(),
            lineage: Some(loaded.lineage.clone()),
        },
    };
    let bar = cli::progress::spinner("{spinner} {pos} rollouts ({per_sec})");
    let replay = request.generate(&|| bar.inc(1))?;
    bar.finish_and_clear();
    info!("{}", replay.summary.line());
    let robot_run = robot_setup
        .map(|setup| robot_sink::solve(&replay, &setup))
        .transpose()?;
    if let Some(run) = &robot_run {
        info!(
            "robot: {:.2} s approach from the initial configuration to the paths' first points, then the task",
            run.approach.duration_s
        );
    }
    for m in robot_run.iter().flat_map(|r| &r.motions) {
        info!("{}", m.line());
        for s in m.path.report.too_fast() {
            tracing::warn!(
                "{}: joint {} peaks at {:.2} rad/s, beyond its {:.2} rad/s limit",
                m.label,
                s.joint,
                s.peak,
                s.limit
            );
        }
        if !m.reach.outside_box.is_empty() {
            tracing::warn!(
                "{}: {} of {} points lie outside the {} arm's comfortable working box",
                m.label,
                m.reach.outside_box.len(),
                m.reach.points,
                m.side
            );
        }
    }
    if let Some(out) = &args.output {
        match &robot_run {
            Some(run) => robot_sink::save(&replay, run, out, &inputs)?,
            None => mcap_sink::save(&replay, out, &inputs)?,
        }
    }
    if let (Some(png), Some(run)) = (&args.joints_plot, &robot_run) {
        robot_sink::plot::save(run, png, &inputs)?;
    }
    if let Some(png) = &args.plot {
        plot::save(&replay, Some(&loaded.model), png, &inputs)?;
    }
    if let Some(viewer) = viewer {
        replay::viewer::log_replay(viewer.stream(), &replay)?;
        if let Some(run) = &robot_run {
            robot_sink::viewer::log_robot(viewer.stream(), run)?;
        }
        viewer.finish()?;
        info!("sent the Rerun recording");
    }
    // The rollouts, pictures and .rrd appear together, once every one is complete.
    outputs.commit()?;
    for out in [&args.output, &args.joints_plot, &args.plot]
        .into_iter()
        .flatten()
    {
        info!("wrote {}", out.display());
    }

    let lineage = RolloutLineage {
        model: Lineage::of_model(
            &loaded.model.provenance,
            &model_path.display().to_string(),
            &loaded.sha256,
        ),
        rollouts: args
            .output
            .as_ref()
            .map(|out| {
                contract::sha256_file(out)
                    .with_context(|| format!("hashing {}", out.display()))
                    .map(|sha256| FileRef {
                        path: Some(out.display().to_string()),
                        sha256,
                    })
            })
            .transpose()?,
    };
    if args.json {
        let path = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
        let summary = json!({
            "outputs": { "mcap": path(&args.output), "plot": path(&args.plot), "joints_plot": path(&args.joints_plot) },
            "model": {
                "path": model_path.display().to_string(),
                "sha256": loaded.sha256,
                "certified": loaded.certification.is_certified(),
            },
            "summary": replay.summary,
            "lineage": lineage,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("{}", replay.summary.line());
        println!("lineage:\n{lineage}");
    }
    Ok(())
}
