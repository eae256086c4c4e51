//! `cdsp-replay`: generate motions from a learned model into MCAP (and a PNG, Baxter joint states, Rerun).
//! Parsing arguments is here (`args`); the work and what is printed are the library's.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

mod args;

use anyhow::{Context, Result};
use args::{Args, Command};
use formats::{Joint, JointUnit, StateSpace};
use replay::generate::{FieldSource, Plan, Replay, Request};
use replay::limits::{Limits, LimitsReport};
use replay::obstacles::Scene;
use replay::record::{RolloutsInfo, RunSummary};
use replay::robot_sink::timing::SLOWED_PEAK_SHARE;
use replay::robot_sink::{self, RobotRun, RobotSetup};
use replay::{mcap_sink, plot};
use std::path::Path;
use tracing::info;

fn main() -> std::process::ExitCode {
    cli::remove_outputs_on_interrupt();
    let args: Args = cli::parse();
    args.log.init();
    cli::exit_status(run(args).map(|()| std::process::ExitCode::SUCCESS))
}

fn robot_setup(args: &Args) -> Result<Option<RobotSetup>> {
    let Some(args::Robot::Baxter) = args.robot else {
        return Ok(None);
    };
    let timing = if args.keep_rollout_timing {
        robot_sink::Timing::AsGenerated
    } else {
        robot_sink::Timing::WithinLimits
    };
    let (arm, urdf, frame) = (
        args.arm.as_deref(),
        args.urdf.as_deref(),
        args.frame.as_deref(),
    );
    let setup = RobotSetup::load(arm, urdf, frame, &args.initial, args.pointing_down, timing)?;
    Ok(Some(setup))
}

fn run(args: Args) -> Result<()> {
    if let Some(Command::Info { rollouts, json }) = &args.command {
        let info = RolloutsInfo::read(rollouts)?;
        return cli::print(*json, &serde_json::to_value(&info)?, &info);
    }
    let model_path = (args.model.clone())
        .ok_or_else(|| cli::usage("give the model: cdsp-replay MODEL -o OUT.mcap (see --help)"))?;
    let outputs = contract::RunOutputs::hold();
    let robot_setup = robot_setup(&args)?;
    let loaded = model::load(&model_path, args.allow_uncertified).map_err(|e| match e {
        e @ model::LoadError::Uncertified { .. } => cli::with_hint(
            e,
            "pass --allow-uncertified to replay it anyway (the output is then marked uncertified)",
        ),
        other => other.into(),
    })?;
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
    let not_these: Vec<&Path> = (inputs.iter().copied())
        .chain(args.output.as_deref())
        .chain(args.plot.as_deref())
        .chain(args.joints_plot.as_deref())
        .collect();
    let space = state_space(&loaded);
    let layout = match robot_setup {
        Some(_) => viewer_blueprints::Layout::Baxter,
        None if !space.is_cartesian() => viewer_blueprints::Layout::JointReplay,
        None => viewer_blueprints::Layout::Replay,
    };
    let name = viewer_blueprints::RecordingName::of_inputs(
        layout,
        &[(model_path.as_path(), loaded.sha256.as_str())],
    );
    let viewer = args.viewer.open(layout, &name, &not_these)?;
    if !loaded.certification.is_certified() {
        tracing::warn!(
            "model is not certified; rollouts may not converge (output marked uncertified)"
        );
    }
    let demos = loaded.demos.demos.clone();
    let joint_names = space.joint_names();
    if !space.is_cartesian() && args.obstacles.is_some() {
        return Err(cli::usage(format!(
            "--obstacles: a scene's obstacles are Cartesian (points, spheres and boxes in metres), but the model is \
             in joint space ({}); replay it without --obstacles",
            joint_names.join(", ")
        )));
    }
    if space.is_cartesian() && args.goal_xyz.is_some() {
        return Err(cli::usage(
            "--goal-xyz solves a Cartesian goal into a configuration of a joint-space model, but this model is \
             Cartesian: give the goal with --goal",
        ));
    }
    // Joint limits and a Cartesian goal's IK need a robot: the one of --robot, else the bundled Baxter.
    let urdf = (robot_setup.as_ref())
        .map(|s| s.urdf.clone())
        .unwrap_or_else(robot::baxter::bundled_urdf);
    let mut settings = args.settings(&loaded.model, &demos)?;
    let limits = joint_limits(&space, &urdf, robot_setup.is_some())?;
    if let (Some(limits), false) = (&limits, args.keep_rollout_timing) {
        settings.speed_limits = Some(limits.speeds(SLOWED_PEAK_SHARE));
    }
    if let (Some(xyz), Plan::Starts { goal, .. }) = (&args.goal_xyz, &mut settings.plan) {
        let p = replay::starts::parse_numbers(xyz, "--goal-xyz")?;
        let [x, y, z] = p[..] else {
            return Err(cli::usage(format!(
                "--goal-xyz needs 3 numbers (x,y,z in metres, robot base frame), got {}",
                p.len()
            )));
        };
        let target = nalgebra::Point3::new(x, y, z);
        let q = robot_sink::joints::goal_configuration(
            &joint_names,
            &urdf,
            &target,
            loaded.model.goal(),
        )?;
        info!("--goal-xyz {x},{y},{z}: goal configuration {q:.4?}");
        *goal = Some(q);
    }
    let frame_id = (demos.first())
        .map(|d| d.frame_id.clone())
        .unwrap_or_else(|| loaded.demos.record.frame_id.clone());
    let request = Request {
        field: &loaded.model,
        demos,
        frame_id,
        space: space.clone(),
        scene: args.obstacles.as_deref().map(Scene::load).transpose()?,
        settings,
        source: FieldSource {
            model_path: Some(model_path.display().to_string()),
            model_sha256: Some(loaded.sha256.clone()),
            certification: loaded.certification.clone(),
            lineage: Some(loaded.lineage.clone()),
        },
    };
    let bar = cli::progress::spinner("{spinner} {pos} rollouts ({per_sec})");
    let mut replay = request.generate(&|| bar.inc(1))?;
    bar.finish_and_clear();
    info!("{}", replay.summary.line());
    replay.limits = limits.as_ref().map(|l| assessed(l, &replay.rollouts));
    let robot_run = (robot_setup.map(|setup| robot_sink::solve(&replay, &setup))).transpose()?;
    if let Some(run) = &robot_run {
        log_robot(run);
    }
    write(&args, &replay, robot_run.as_ref(), &loaded.model, &inputs)?;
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
    let rollouts_sha256 = (args.output.as_ref())
        .map(|out| contract::sha256_file(out).with_context(|| format!("hashing {}", out.display())))
        .transpose()?;
    let summary = RunSummary {
        mcap: args.output.as_deref(),
        plot: args.plot.as_deref(),
        joints_plot: args.joints_plot.as_deref(),
        model_path: &model_path,
        model: &loaded,
        replay: &replay,
        rollouts_sha256,
    };
    cli::print(args.json, &summary.json(), &summary)
}

/// What the model's coordinates are: its demonstrations' space; a model of more than 3 coordinates whose record
/// names no joints is in joint space all the same, its joints named by position (`joint_0`, ...).
fn state_space(loaded: &model::LoadedModel) -> StateSpace {
    let space = loaded.demos.record.space.clone();
    let dim = loaded.model.dim();
    if space.is_cartesian() && dim > 3 {
        let joints = (0..dim)
            .map(|i| Joint {
                name: format!("joint_{i}"),
                unit: JointUnit::Radian,
            })
            .collect();
        return StateSpace::Joints { joints };
    }
    space
}

/// The robot's limits of a joint-space model's joints (`None` for a Cartesian model). Joints the robot does
/// not have are an error with `--robot`, and otherwise leave the rollouts unlimited and unchecked (a model of
/// another robot).
fn joint_limits(space: &StateSpace, urdf: &robot::Urdf, robot: bool) -> Result<Option<Limits>> {
    use robot::baxter::{arm_chain, Side};
    if space.is_cartesian() {
        return Ok(None);
    }
    let chains = [arm_chain(urdf, Side::Left)?, arm_chain(urdf, Side::Right)?];
    match Limits::of(space, &chains) {
        Ok(limits) => Ok(Some(limits)),
        Err(e) if robot => Err(e.into()),
        Err(e) => {
            info!("joint limits not checked: {e}");
            Ok(None)
        }
    }
}

/// The rollouts against the joint limits, logged (a warning when some rollout leaves them).
fn assessed(limits: &Limits, rollouts: &[replay::Rollout]) -> LimitsReport {
    let report = limits.assess(rollouts);
    if report.within() == report.rollouts {
        info!("{}", report.line());
    } else {
        tracing::warn!("{}", report.line());
    }
    report
}

/// The files of the run, under their temporary names until the run's outputs are committed.
fn write(
    args: &Args,
    replay: &Replay,
    robot_run: Option<&RobotRun>,
    model: &model::Model,
    inputs: &[&Path],
) -> Result<()> {
    if let Some(out) = &args.output {
        match robot_run {
            Some(run) => robot_sink::save(replay, run, out, inputs)?,
            None => mcap_sink::save(replay, out, inputs)?,
        }
    }
    if let (Some(png), Some(run)) = (&args.joints_plot, robot_run) {
        robot_sink::plot::save(run, png, inputs)?;
    }
    if let Some(png) = &args.plot {
        plot::save(replay, Some(model), png, inputs)?;
    }
    Ok(())
}

/// What the robot run did, and where it strains the robot.
fn log_robot(run: &RobotRun) {
    info!(
        "robot: {:.2} s approach from the initial configuration to the paths' first points, then the task",
        run.approach.duration_s
    );
    for m in &run.motions {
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
}
