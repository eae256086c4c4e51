//! The arguments of `cdsp-replay` (their doc comments are its `--help`) and the settings they give.

use clap::{Parser, Subcommand, ValueEnum};
use formats::Demonstration;
use model::Model;
use replay::defaults::{self, Choices};
use replay::generate::{Plan, Settings};
use replay::perturb::PerturbSpec;
use replay::starts::{parse_numbers, Aabb, StartSpec};
use replay::task::Task;
use std::path::PathBuf;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Integrator {
    /// Classic fixed-step Runge-Kutta 4 (step: --step).
    Rk4,
    /// Adaptive Dormand-Prince 5(4) (tolerances: --rtol, --atol; largest step: --step).
    Dopri,
}

/// The robots `--robot` drives.
#[derive(Clone, Copy, ValueEnum)]
pub enum Robot {
    /// Rethink's Baxter: two 7-joint arms (its URDF is bundled).
    Baxter,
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
pub struct Args {
    #[command(subcommand)]
    pub command: Option<Command>,

    /// The model.mcap written by cdsp-learn (it also carries the training demonstrations).
    #[arg(value_name = "MODEL", required = true)]
    pub model: Option<PathBuf>,

    /// Print a JSON summary on stdout (outputs, model, rollout counts, lineage) instead of the text lines.
    #[arg(long)]
    pub json: bool,

    /// Output MCAP file (profile ros2): /cdsp/rollouts/<k>/position, /cdsp/obstacles, /cdsp/goals,
    /// /cdsp/demos/<k>/position, /cdsp/replay/events and the cdsp.replay metadata record.
    #[arg(short, long, value_name = "OUT.mcap")]
    pub output: Option<PathBuf>,

    /// Also draw the result into this PNG (2-D: with the field's streamlines; 3-D: three views).
    #[arg(long, value_name = "OUT.png")]
    pub plot: Option<PathBuf>,

    /// Where rollouts start: `demos` (each demonstration's start), `random:N` (uniform in the
    /// demonstrations' box grown by --start-margin, seeded by --seed), `grid:NxN[xN]` (over that box),
    /// or a CSV file with one `x,y[,z]` start per line.
    #[arg(long, default_value = "demos", value_name = "SPEC")]
    pub starts: StartSpec,

    /// Seed of random starts and perturbations (the same seed gives byte-identical output).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,

    /// Reach this goal instead of the model's training goal (comma-separated, e.g. 0.6,0.3,0.1; a
    /// joint-space model's goal is a configuration, one number per joint in the model's order).
    #[arg(long, value_name = "X,Y[,Z]", allow_hyphen_values = true)]
    pub goal: Option<String>,

    /// A joint-space model of a Baxter arm: reach the configuration whose gripper is at this point of the
    /// robot base frame (metres), solved once by IK from the model's training goal.
    #[arg(
        long,
        value_name = "X,Y,Z",
        allow_hyphen_values = true,
        conflicts_with = "goal"
    )]
    pub goal_xyz: Option<String>,

    /// A task file (TOML) of reaching segments per arm; replaces --starts and --goal.
    #[arg(long, value_name = "TASK.toml", conflicts_with_all = ["starts", "goal", "goal_xyz"])]
    pub task: Option<PathBuf>,

    /// Perturb every rollout after a step: `step=50,max=1.0` translates the state by a random vector
    /// of length uniform in [0, max]; repeat the option for several perturbations.
    #[arg(long, value_name = "step=N,max=M")]
    pub perturb: Vec<PerturbSpec>,

    /// A scene file (TOML) of obstacles (points, spheres, boxes) and the method avoiding them
    /// (`potential` or `modulation`); Cartesian models only.
    #[arg(long, value_name = "SCENE.toml")]
    pub obstacles: Option<PathBuf>,

    /// Integrator.
    #[arg(long, value_enum, default_value = "rk4")]
    pub integrator: Integrator,

    /// RK4 step, or Dormand-Prince's largest step, in seconds [default: the model's sample period].
    #[arg(long, value_name = "SECONDS")]
    pub step: Option<f64>,

    /// --integrator dopri: relative tolerance.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,

    /// --integrator dopri: absolute tolerance (world units).
    #[arg(long, default_value_t = 1e-8)]
    pub atol: f64,

    /// A rollout has converged within this distance of its goal (world units)
    /// [default: 1 % of the largest distance of a demonstration start from the goal].
    #[arg(long, value_name = "DISTANCE")]
    pub tol: Option<f64>,

    /// Longest simulated time per rollout, seconds [default: 5 x the longest demonstration, at least 10 s].
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,

    /// Goals must lie in this box: xmin,ymin[,zmin],xmax,ymax[,zmax] (a task file's [workspace] wins).
    #[arg(long, value_name = "MIN..,MAX..", allow_hyphen_values = true)]
    pub workspace: Option<String>,

    /// Box for random and grid starts (same format as --workspace) instead of the demonstrations' box.
    #[arg(long, value_name = "MIN..,MAX..", allow_hyphen_values = true)]
    pub start_box: Option<String>,

    /// How far the demonstrations' box is grown on every side for random and grid starts, as a
    /// fraction of its largest side.
    #[arg(long, default_value_t = 0.25)]
    pub start_margin: f64,

    /// Replay a model whose contraction certificate is missing or does not verify (e.g. one fitted
    /// with --unconstrained); the output is marked uncertified.
    #[arg(long)]
    pub allow_uncertified: bool,

    /// Drive this robot with the generated motions: each task segment moves its arm, mapped
    /// into the robot base frame (--frame) and solved by IK; the MCAP output gains /robot/joint_states (all
    /// 14 joints), /tf, /robot_description and /robot/<arm>/{target,gripper}, the cdsp.replay metadata a
    /// per-segment report (worst IK error, peak joint speeds against the URDF limits).
    #[arg(long, value_enum, value_name = "ROBOT")]
    pub robot: Option<Robot>,

    /// Move only this arm (left or right): the other arm's task segments are left out, and rollouts that
    /// name no arm move this one [default: each segment's own arm; armless rollouts move the left arm].
    #[arg(long, value_name = "ARM", requires = "robot")]
    pub arm: Option<String>,

    /// The robot's URDF (e.g. Rethink's baxter.urdf; meshes are not needed) [default: the bundled Baxter].
    #[arg(long, value_name = "ROBOT.urdf", requires = "robot")]
    pub urdf: Option<PathBuf>,

    /// Person -> robot transform (TOML: translation, optional scale and [rotation] rpy/quaternion/matrix)
    /// [default: the bundled sample's, sample_logs/robot_from_person.toml].
    #[arg(long, value_name = "FRAME.toml", requires = "robot")]
    pub frame: Option<PathBuf>,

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
    pub initial: String,

    /// Also keep the gripper pointing down (IK with an axis task), not only on the path.
    #[arg(long, requires = "robot")]
    pub pointing_down: bool,

    /// Integrate and publish at the field's own pace even where a joint would exceed its URDF speed limit
    /// (reported as a warning) [default: a joint-space model's rollouts slow down wherever a joint would
    /// exceed its limit (the same path, reached later); a robot motion made by IK that would is slowed down
    /// as a whole until its fastest joint stays within its limit, and everything after it moves later; the
    /// report says "slowed xK"].
    #[arg(long)]
    pub keep_rollout_timing: bool,

    /// Draw the robot's joint trajectories (with their limits) into this PNG.
    #[arg(long, value_name = "OUT.png", requires = "robot")]
    pub joints_plot: Option<PathBuf>,

    #[command(flatten)]
    pub viewer: viewer_blueprints::ViewerArgs,

    #[command(flatten)]
    pub log: cli::LogArgs,
}

#[derive(Subcommand)]
pub enum Command {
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

impl cli::CheckedArgs for Args {
    /// Options that have no effect with the others are refused, naming what they belong to.
    fn check(&self, given: &cli::Given) -> Result<(), String> {
        if self.command.is_some() {
            // clap refuses the run's options beside a subcommand.
            return Ok(());
        }
        let integrator = match self.integrator {
            Integrator::Rk4 => "--integrator rk4",
            Integrator::Dopri => "--integrator dopri",
        };
        let dopri = self.integrator == Integrator::Dopri;
        given.only_for(&["rtol", "atol"], dopri, "--integrator dopri", integrator)?;
        let starts = match (&self.task, &self.starts) {
            (Some(_), _) => "--task",
            (None, StartSpec::Demos) => "--starts demos",
            (None, StartSpec::Random { .. }) => "--starts random",
            (None, StartSpec::Grid { .. }) => "--starts grid",
            (None, StartSpec::File { .. } | StartSpec::Points { .. }) => "--starts from a file",
        };
        let in_a_box = matches!(starts, "--starts random" | "--starts grid");
        let to = "--starts random:N or grid:NxN[xN]";
        given.only_for(&["start_box", "start_margin"], in_a_box, to, starts)?;
        let seeded = starts == "--starts random" || !self.perturb.is_empty();
        let to = "--starts random:N or --perturb";
        let here = format!("{starts} without --perturb");
        given.only_for(&["seed"], seeded, to, &here)?;
        self.check_values()?;
        let outputs = [&self.output, &self.plot, &self.joints_plot];
        if outputs.iter().all(|o| o.is_none()) && self.viewer.target().is_none() {
            return Err(
                "nothing to write: give -o OUT.mcap, --plot OUT.png, --joints-plot OUT.png and/or \
                 --rrd/--spawn/--connect"
                    .into(),
            );
        }
        Ok(())
    }
}

impl Args {
    /// Numbers that cannot mean anything are usage errors, found before the model is read.
    fn check_values(&self) -> Result<(), String> {
        let positive = [
            ("--step", self.step),
            ("--rtol", Some(self.rtol)),
            ("--atol", Some(self.atol)),
            ("--tol", self.tol),
            ("--time-limit", self.time_limit),
        ];
        for (name, value) in positive {
            match value {
                Some(v) if !(v.is_finite() && v > 0.0) => {
                    return Err(format!("{name} must be a positive number, got {v}"))
                }
                _ => {}
            }
        }
        if let Some(goal) = &self.goal {
            parse_numbers(goal, "--goal").map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// The settings of the run; what is left open comes from the model (`replay::defaults`).
    pub fn settings(&self, model: &Model, demos: &[Demonstration]) -> anyhow::Result<Settings> {
        let dim = model.dim();
        let choices = Choices {
            integrator: match self.integrator {
                Integrator::Rk4 => defaults::Integrator::Rk4,
                Integrator::Dopri => defaults::Integrator::DormandPrince {
                    rtol: self.rtol,
                    atol: self.atol,
                },
            },
            step_s: self.step,
            goal_tolerance: self.tol,
            time_limit_s: self.time_limit,
        };
        let (method, stop) = defaults::integration(model, demos, &choices)?;
        let plan = match &self.task {
            Some(path) => Plan::Task {
                task: Box::new(Task::load(path, dim)?),
            },
            None => Plan::Starts {
                starts: self.starts.clone(),
                goal: (self.goal.as_deref())
                    .map(|g| parse_numbers(g, "--goal"))
                    .transpose()?,
            },
        };
        let boxed =
            |b: &Option<String>, what| b.as_deref().map(|s| Aabb::parse(s, dim, what)).transpose();
        Ok(Settings {
            plan,
            method,
            stop,
            seed: self.seed,
            perturbations: self.perturb.clone(),
            workspace: boxed(&self.workspace, "--workspace")?,
            start_box: boxed(&self.start_box, "--start-box")?,
            start_margin: self.start_margin,
            speed_limits: None,
        })
    }
}

#[cfg(test)]
mod tests;
