//! The one generation step every sink consumes: a [`Request`] (field, starts or task, goal,
//! perturbations, obstacles, integrator) becomes a [`Replay`] (rollouts with stamps and events,
//! per-rollout reports and the summary).

use crate::limits::LimitsReport;
use crate::obstacles::{Avoiding, Scene};
use crate::perturb::{kicks_for, PerturbSpec};
use crate::report::{assess, RolloutReport, Summary};
use crate::speed::SpeedLimited;
use crate::starts::{self, Aabb, StartSpec, StartsError};
use crate::task::{Arm, Task};
use formats::{Demonstration, StateSpace};
use model::field::{GoalField, Towards, VectorField, MAX_DIM};
use model::integrate::{integrate, Method, StepGuard, StopRule, Unguarded};
use model::Certification;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A request that cannot be generated; nothing is generated then.
#[derive(Debug, Error)]
pub enum GenerateError {
    /// The starts could not be made (bad CSV, grid, box or a non-finite point).
    #[error(transparent)]
    Starts(#[from] StartsError),
    /// Starts from the demonstrations, or a box around them, were asked for but there are none.
    #[error("{what} needs demonstrations, but the model carries none; give --starts as a CSV file or a box (--start-box)")]
    NoDemos {
        /// The option that needed them (`--starts demos`, `--starts random`, ...).
        what: String,
    },
    /// A goal lies outside the workspace box.
    #[error("goal {goal:?} of {what} is outside the workspace {min:?} .. {max:?}")]
    GoalOutsideWorkspace {
        /// Whose goal (`the run`, or a task segment with its line).
        what: String,
        /// The goal.
        goal: Vec<f64>,
        /// The workspace's lower corner.
        min: Vec<f64>,
        /// The workspace's upper corner.
        max: Vec<f64>,
    },
    /// A start lies inside an obstacle of the scene.
    #[error("start {index} {start:?} is inside obstacle {obstacle} (scene line {line}); move the start or the obstacle")]
    StartInsideObstacle {
        /// Index of the start (or of the task segment).
        index: usize,
        /// The start.
        start: Vec<f64>,
        /// The obstacle's name.
        obstacle: String,
        /// The scene file line of the obstacle.
        line: usize,
    },
    /// A goal lies inside an obstacle of the scene.
    #[error("goal {goal:?} of {what} is inside obstacle {obstacle} (scene line {line}); no motion can reach it")]
    GoalInsideObstacle {
        /// Whose goal (`the run`, or a task segment with its line).
        what: String,
        /// The goal.
        goal: Vec<f64>,
        /// The obstacle's name.
        obstacle: String,
        /// The scene file line of the obstacle.
        line: usize,
    },
    /// A goal has a different number of coordinates than the model.
    #[error("{what} has {got} coordinates but the model is {dim}-D")]
    Dimension {
        /// Which point (`--goal`, `the model's goal`).
        what: String,
        /// Its number of coordinates.
        got: usize,
        /// The model's dimension.
        dim: usize,
    },
}

/// What to generate: rollouts from a set of starts towards one goal, or a task's segments.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Plan {
    /// One rollout from each start, all towards one goal.
    Starts {
        /// Where the rollouts start.
        starts: StartSpec,
        /// The goal; `None` is the model's training goal.
        goal: Option<Vec<f64>>,
    },
    /// A task's segments, one after another on one clock.
    Task {
        /// The parsed task file (boxed: its padded states make it much larger than the other plan).
        task: Box<Task>,
    },
}

/// Every setting of a run (recorded verbatim in the output metadata).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Settings {
    /// What to generate.
    pub plan: Plan,
    /// The integrator and its step.
    pub method: Method,
    /// When a rollout ends (a task segment may set its own time limit).
    pub stop: StopRule,
    /// Seed of the random starts and of each rollout's perturbation stream.
    pub seed: u64,
    /// The perturbations applied to every rollout.
    pub perturbations: Vec<PerturbSpec>,
    /// Goals must lie inside this box (from the task file or the command line).
    pub workspace: Option<Aabb>,
    /// The box for random and grid starts; by default the demonstrations' box grown by `start_margin`.
    pub start_box: Option<Aabb>,
    /// How far the demonstrations' box is grown on every side, as a fraction of its largest side.
    pub start_margin: f64,
    /// The fastest each coordinate may move (model units per second): rollouts are slowed where the field
    /// would exceed one ([`SpeedLimited`]); `None` integrates the field's own pace.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_limits: Option<Vec<f64>>,
}

/// Something that happened during a rollout, at a sample index.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    /// The state was translated by `delta`; `sample` is the first sample after the jump.
    Perturbation {
        /// The first sample after the jump.
        sample: usize,
        /// Time of that sample, relative to the rollout's start (seconds).
        time_s: f64,
        /// The translation, in the model's units.
        delta: Vec<f64>,
    },
    /// The arm held still at the goal from the sample before `sample` until `sample`.
    Dwell {
        /// The sample at the end of the dwell.
        sample: usize,
        /// When the dwell began, relative to the rollout's start (seconds).
        from_s: f64,
        /// When it ended, relative to the rollout's start (seconds).
        to_s: f64,
    },
}

/// One generated motion.
#[derive(Debug, Clone, Serialize)]
pub struct Rollout {
    /// `start 3`, or a task segment's name.
    pub label: String,
    /// The arm of a task segment; `None` for rollouts from starts.
    pub arm: Option<Arm>,
    /// The first position (only the first `dim` coordinates count).
    #[serde(with = "crate::state_serde")]
    pub start: [f64; MAX_DIM],
    /// The goal it was run towards (only the first `dim` coordinates count).
    #[serde(with = "crate::state_serde")]
    pub goal: [f64; MAX_DIM],
    /// Start time on the run's clock (task segments follow each other).
    pub t0_s: f64,
    /// Sample times relative to `t0_s`.
    pub times_s: Vec<f64>,
    /// The position at each sample time.
    #[serde(with = "crate::state_serde::list")]
    pub positions: Vec<[f64; MAX_DIM]>,
    /// The velocity the integrated field gives at each sample (a joint-space rollout's joint velocities; the
    /// field's, not a finite difference, so the goal's sample has exactly 0).
    #[serde(skip)]
    pub velocities: Vec<[f64; MAX_DIM]>,
    /// Perturbations and dwells, in sample order.
    pub events: Vec<Event>,
    /// How the rollout ended and how close it came to obstacles.
    pub report: RolloutReport,
}

impl Rollout {
    /// Absolute stamp of sample `i` in nanoseconds (rounded).
    pub fn stamp_ns(&self, i: usize) -> u64 {
        ((self.t0_s + self.times_s[i]) * 1e9).round().max(0.0) as u64
    }
}

/// Where the field came from: the model file, whether its certificate verified, and the model's own lineage
/// (the model's provenance, `model::Provenance`, is part of it).
#[derive(Debug, Clone, Serialize)]
pub struct FieldSource {
    /// The model file, if the field came from one.
    pub model_path: Option<String>,
    /// SHA-256 of the model file's bytes (hex), if it came from one.
    pub model_sha256: Option<String>,
    /// Whether the model's certificate was verified, and its details or why it failed.
    pub certification: Certification,
    /// The model's own records (`cdsp.learn`, and the `cdsp.ingest` record of its demonstrations).
    pub lineage: Option<model::ModelLineage>,
}

/// The generated result; sinks (MCAP, PNG, Rerun, robot joint states) only read it.
#[derive(Debug, Clone, Serialize)]
pub struct Replay {
    /// The model's dimension (2 to 8).
    pub dim: usize,
    /// The coordinate frame of every position (the demonstrations').
    pub frame_id: String,
    /// What the coordinates are: Cartesian positions, or the named joints of a joint-space model.
    #[serde(skip)]
    pub space: StateSpace,
    /// The settings it was generated with.
    pub settings: Settings,
    /// Where the field came from.
    pub source: FieldSource,
    /// The model's training demonstrations, written beside the rollouts for comparison.
    #[serde(skip)]
    pub demos: Vec<Demonstration>,
    /// The obstacles the rollouts avoided, if any.
    pub scene: Option<Scene>,
    /// The generated motions, in start (or segment) order.
    pub rollouts: Vec<Rollout>,
    /// Counts and extremes over all rollouts' reports.
    pub summary: Summary,
    /// A joint-space replay's rollouts against the robot's joint limits (`None` when no robot's limits apply:
    /// Cartesian models, or joints of no known robot).
    pub limits: Option<LimitsReport>,
}

impl Replay {
    /// The distinct goals of the rollouts, in first-use order.
    pub fn goals(&self) -> Vec<[f64; MAX_DIM]> {
        let mut goals: Vec<[f64; MAX_DIM]> = Vec::new();
        for r in &self.rollouts {
            if !goals.contains(&r.goal) {
                goals.push(r.goal);
            }
        }
        goals
    }
}

/// Everything needed to generate a [`Replay`].
pub struct Request<'a> {
    /// The field that is integrated, steered towards each rollout's goal.
    pub field: &'a dyn GoalField,
    /// The model's demonstrations (starts for `--starts demos`, the default start box).
    pub demos: Vec<Demonstration>,
    /// The coordinate frame of the positions.
    pub frame_id: String,
    /// What the coordinates are (the model's demonstrations' space).
    pub space: StateSpace,
    /// Obstacles to avoid, if any.
    pub scene: Option<Scene>,
    /// Every setting of the run.
    pub settings: Settings,
    /// Where the field came from.
    pub source: FieldSource,
}

fn to_point(v: &[f64], dim: usize, what: &str) -> Result<[f64; MAX_DIM], GenerateError> {
    if v.len() != dim {
        return Err(GenerateError::Dimension {
            what: what.into(),
            got: v.len(),
            dim,
        });
    }
    let mut p = [0.0; MAX_DIM];
    p[..dim].copy_from_slice(v);
    Ok(p)
}

/// The velocity `field` gives at each of `positions`.
fn velocities(field: &dyn VectorField, positions: &[[f64; MAX_DIM]]) -> Vec<[f64; MAX_DIM]> {
    let dim = field.dim();
    (positions.iter())
        .map(|x| {
            let mut v = [0.0; MAX_DIM];
            field.eval(&x[..dim], &mut v[..dim]);
            v
        })
        .collect()
}

struct Job {
    label: String,
    arm: Option<Arm>,
    start: [f64; MAX_DIM],
    goal: [f64; MAX_DIM],
    time_limit_s: f64,
}

impl Request<'_> {
    fn check_goal(
        &self,
        goal: &[f64; MAX_DIM],
        what: &str,
        workspace: Option<&Aabb>,
    ) -> Result<(), GenerateError> {
        let dim = self.field.dim();
        if let Some(w) = workspace {
            if !w.contains(&goal[..dim]) {
                return Err(GenerateError::GoalOutsideWorkspace {
                    what: what.into(),
                    goal: goal[..dim].to_vec(),
                    min: w.min[..dim].to_vec(),
                    max: w.max[..dim].to_vec(),
                });
            }
        }
        if let Some(o) = self.scene.as_ref().and_then(|s| s.containing(&goal[..dim])) {
            return Err(GenerateError::GoalInsideObstacle {
                what: what.into(),
                goal: goal[..dim].to_vec(),
                obstacle: o.name.clone(),
                line: o.line,
            });
        }
        Ok(())
    }

    fn check_start(&self, index: usize, start: &[f64; MAX_DIM]) -> Result<(), GenerateError> {
        let dim = self.field.dim();
        starts::check_finite(std::slice::from_ref(start), dim).map_err(|e| match e {
            StartsError::NotFinite { point, .. } => StartsError::NotFinite { index, point },
            other => other,
        })?;
        if let Some(o) = self
            .scene
            .as_ref()
            .and_then(|s| s.containing(&start[..dim]))
        {
            return Err(GenerateError::StartInsideObstacle {
                index,
                start: start[..dim].to_vec(),
                obstacle: o.name.clone(),
                line: o.line,
            });
        }
        Ok(())
    }

    fn start_box(&self, goal: &[f64; MAX_DIM], what: &str) -> Result<Aabb, GenerateError> {
        if let Some(b) = self.settings.start_box {
            return Ok(b);
        }
        let mut points: Vec<[f64; MAX_DIM]> = self
            .demos
            .iter()
            .flat_map(|d| d.positions.iter().map(|p| (*p).into()))
            .collect();
        if points.is_empty() {
            return Err(GenerateError::NoDemos { what: what.into() });
        }
        points.push(*goal);
        Ok(
            Aabb::around(&points, self.field.dim(), self.settings.start_margin)
                .expect("points are not empty"),
        )
    }

    fn run_one(&self, k: usize, job: &Job) -> Rollout {
        let dim = self.field.dim();
        let towards = Towards::new(self.field, &job.goal[..dim]);
        let kicks = kicks_for(&self.settings.perturbations, dim, self.settings.seed, k);
        let stop = StopRule {
            time_limit_s: job.time_limit_s,
            ..self.settings.stop
        };
        let avoiding = (self.scene.as_ref()).map(|scene| Avoiding::new(&towards, scene));
        let (field, guard): (&dyn VectorField, &dyn StepGuard) = match &avoiding {
            Some(avoiding) => (avoiding, avoiding),
            None => (&towards, &Unguarded),
        };
        let limited = (self.settings.speed_limits.as_deref()).map(|l| SpeedLimited::new(field, l));
        let field = limited.as_ref().map_or(field, |l| l as &dyn VectorField);
        let path = integrate(
            field,
            guard,
            &self.settings.method,
            &stop,
            &job.start,
            &job.goal,
            &kicks,
        );
        let obstacles = self
            .scene
            .as_ref()
            .map(|s| s.obstacles.as_slice())
            .unwrap_or(&[]);
        let report = assess(
            &path.times_s,
            &path.positions,
            path.end,
            &job.goal,
            stop.goal_tolerance,
            obstacles,
        );
        let velocities = velocities(field, &path.positions);
        let events = path
            .kicks
            .iter()
            .map(|(sample, kick)| Event::Perturbation {
                sample: *sample,
                time_s: path.times_s[*sample],
                delta: kick.delta[..dim].to_vec(),
            })
            .collect();
        Rollout {
            label: job.label.clone(),
            arm: job.arm,
            start: job.start,
            goal: job.goal,
            t0_s: 0.0,
            times_s: path.times_s,
            positions: path.positions,
            velocities,
            events,
            report,
        }
    }

    /// Generates every rollout; `progress` is called once per finished rollout (from worker threads).
    pub fn generate(self, progress: &(dyn Fn() + Sync)) -> Result<Replay, GenerateError> {
        let dim = self.field.dim();
        let default_time_limit = self.settings.stop.time_limit_s;
        let rollouts = match &self.settings.plan {
            Plan::Starts { starts: spec, goal } => {
                let goal = match goal {
                    Some(g) => to_point(g, dim, "--goal")?,
                    None => to_point(self.field.training_goal(), dim, "the model's goal")?,
                };
                self.check_goal(&goal, "the run", self.settings.workspace.as_ref())?;
                let points = match spec {
                    StartSpec::Demos => {
                        if self.demos.is_empty() {
                            return Err(GenerateError::NoDemos {
                                what: "--starts demos".into(),
                            });
                        }
                        self.demos
                            .iter()
                            .filter_map(|d| d.start())
                            .map(|p| p.into())
                            .collect()
                    }
                    StartSpec::Random { count } => starts::random(
                        &self.start_box(&goal, "--starts random")?,
                        dim,
                        *count,
                        self.settings.seed,
                    ),
                    StartSpec::Grid { counts } => {
                        starts::grid(&self.start_box(&goal, "--starts grid")?, dim, counts)?
                    }
                    StartSpec::File { path } => starts::from_csv(path, dim)?,
                    StartSpec::Points { points } if points.is_empty() => {
                        return Err(StartsError::Empty("no start points were given".into()).into())
                    }
                    StartSpec::Points { points } => points.clone(),
                };
                for (k, p) in points.iter().enumerate() {
                    self.check_start(k, p)?;
                }
                let jobs: Vec<Job> = points
                    .iter()
                    .enumerate()
                    .map(|(k, p)| Job {
                        label: format!("start {k}"),
                        arm: None,
                        start: *p,
                        goal,
                        time_limit_s: default_time_limit,
                    })
                    .collect();
                jobs.par_iter()
                    .enumerate()
                    .map(|(k, job)| {
                        let r = self.run_one(k, job);
                        progress();
                        r
                    })
                    .collect()
            }
            Plan::Task { task } => self.run_task(task, progress)?,
        };
        let summary = Summary::of(rollouts.iter().map(|r| &r.report));
        Ok(Replay {
            dim,
            frame_id: self.frame_id,
            space: self.space,
            summary,
            limits: None,
            rollouts,
            demos: self.demos,
            scene: self.scene,
            settings: self.settings,
            source: self.source,
        })
    }

    /// Segments run one after another on one clock; each arm continues from where it stopped.
    fn run_task(
        &self,
        task: &Task,
        progress: &(dyn Fn() + Sync),
    ) -> Result<Vec<Rollout>, GenerateError> {
        let workspace = task.workspace.as_ref().or(self.settings.workspace.as_ref());
        for s in &task.segments {
            self.check_goal(
                &s.goal,
                &format!("segment {} (line {})", s.name, s.line),
                workspace,
            )?;
        }
        let mut last_end: [Option<[f64; MAX_DIM]>; 2] =
            [task.home(Arm::Left), task.home(Arm::Right)];
        let mut clock = 0.0;
        let mut out = Vec::with_capacity(task.segments.len());
        for (k, s) in task.segments.iter().enumerate() {
            let start = s
                .start
                .or(last_end[s.arm as usize])
                .expect("task parsing ensures every arm has a start");
            self.check_start(k, &start)?;
            let job = Job {
                label: s.name.clone(),
                arm: Some(s.arm),
                start,
                goal: s.goal,
                time_limit_s: s.time_limit_s.unwrap_or(self.settings.stop.time_limit_s),
            };
            let mut r = self.run_one(k, &job);
            r.t0_s = clock;
            let end_t = *r.times_s.last().expect("a path has its start sample");
            let end_x = *r.positions.last().expect("a path has its start sample");
            if s.dwell_s > 0.0 {
                r.times_s.push(end_t + s.dwell_s);
                r.positions.push(end_x);
                r.velocities.push([0.0; MAX_DIM]);
                r.events.push(Event::Dwell {
                    sample: r.positions.len() - 1,
                    from_s: end_t,
                    to_s: end_t + s.dwell_s,
                });
            }
            clock += end_t + s.dwell_s;
            last_end[s.arm as usize] = Some(end_x);
            progress();
            out.push(r);
        }
        Ok(out)
    }
}
