//! The settings a model was fitted with and the records of how the fit went: everything of a fit that
//! `model.mcap` stores (`docs/learning.md`). Fitting itself lives in `cdsp-learn`; these types are here so
//! that a program reading a model needs no solver.
//!
//! [`FitSettings::validate`] checks that the settings mean something; each such error is named here. How
//! large a fit may be (a cost limit of fitting) is `cdsp-learn`'s to say (`learn::fit::check_settings`).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A setting a fit cannot run with.
#[derive(Debug, Error, PartialEq)]
pub enum SettingsError {
    /// A flow setting is out of range (only checked for [`Family::Flow`]).
    #[error("invalid flow settings: {0}")]
    Flow(FlowSettingsError),
    /// A rate, weight or option combination no fit can run with; the text says which.
    #[error("invalid settings: {0}")]
    Invalid(String),
    /// The warp's per-layer Lipschitz bound is not in `(0, max]`.
    #[error("the warp's Lipschitz bound per layer must be in (0, {max}]; got {got}")]
    WarpLipschitz {
        /// The bound asked for.
        got: f64,
        /// The largest bound a fit accepts (below [`crate::certificate::MAX_LAYER_LIPSCHITZ`]).
        max: f64,
    },
    /// The warp's layers have no hidden units.
    #[error("a warp needs at least one hidden unit per layer; got {layers} layers of 0")]
    EmptyWarpLayers {
        /// Warp layers asked for.
        layers: usize,
    },
}

/// Which metric the certificate uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MetricMode {
    /// M = I, as in the paper.
    Identity,
    /// Alternate network steps with an SDP over M (trace-normalised).
    Learn,
}

/// Which model family a fit produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// The flow family with the settings chosen on held-out demonstrations (`learn::selection`): the
    /// default. A fitted model records `flow` and the chosen settings.
    Auto,
    /// A ridge-shear flow φ in front of a linear latent field, fitted end to end on the trajectories
    /// (`cdsp_model::flow`, fitted by `learn::flow_fit`) with the given flow settings.
    Flow,
    /// The paper's network `−Kz + Wᵀ(σ(Uᵀz + b) − σ(b))`, optionally behind a residual warp
    /// (`warp_layers > 0`).
    Network,
}

/// Files written before format 3 hold network models.
fn legacy_family() -> Family {
    Family::Network
}

/// Every setting of a fit (all are stored in the model file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSettings {
    /// The model family.
    #[serde(default = "legacy_family")]
    pub family: Family,
    /// Settings of the flow family.
    #[serde(default)]
    pub flow: FlowSettings,
    /// Number of hidden sigmoid units h of the network.
    pub hidden: usize,
    /// Weight α of the (normalised) velocity error.
    pub alpha: f64,
    /// Weight β of the regulariser `|W|² + |U|² + |b|²`.
    pub beta: f64,
    /// Certified contraction rate λ (1/s).
    pub rate: f64,
    /// Maximum number of certified steps (over all metric rounds).
    pub iterations: usize,
    /// Maximum Levenberg–Marquardt iterations per restart of the warm start.
    pub lm_iterations: usize,
    /// Number of seeded random restarts of the warm start.
    pub restarts: usize,
    /// Seed of the warm start's random restarts.
    pub seed: u64,
    /// Which metric the certificate uses.
    pub metric: MetricMode,
    /// Levenberg–Marquardt only: no certificate.
    pub unconstrained: bool,
    /// Strictness δ of the certificate inside the solver: `sym(−MK) + Σ P_i + λM ⪯ −δI`.
    pub solver_margin: f64,
    /// Number of M-steps with `--metric learn`.
    pub metric_rounds: usize,
    /// Initial trust radius for W, U, b (scaled units).
    pub initial_trust: f64,
    /// Number of residual layers of the warp φ in front of the network (0: no warp, the paper's model).
    #[serde(default)]
    pub warp_layers: usize,
    /// Hidden tanh units per warp layer.
    #[serde(default = "default_warp_hidden")]
    pub warp_hidden: usize,
    /// Bound ρ < 1 on each warp layer's Lipschitz constant, kept by construction during the fit.
    #[serde(default = "default_warp_lipschitz")]
    pub warp_lipschitz: f64,
    /// Maximum Levenberg–Marquardt iterations of the warp fit.
    #[serde(default = "default_warp_iterations")]
    pub warp_iterations: usize,
}

// Defaults of the warp settings, also used when reading a version 1 model file (which has none).
fn default_warp_hidden() -> usize {
    8
}
fn default_warp_lipschitz() -> f64 {
    0.9
}
fn default_warp_iterations() -> usize {
    100
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            family: Family::Auto,
            flow: FlowSettings::default(),
            hidden: 6,
            alpha: 1.0,
            beta: 1e-4,
            rate: 0.1,
            iterations: 40,
            lm_iterations: 200,
            restarts: 4,
            seed: 0,
            metric: MetricMode::Identity,
            unconstrained: false,
            solver_margin: 1e-6,
            metric_rounds: 3,
            initial_trust: 0.05,
            warp_layers: 0,
            warp_hidden: default_warp_hidden(),
            warp_lipschitz: default_warp_lipschitz(),
            warp_iterations: default_warp_iterations(),
        }
    }
}

/// Why the certified iterations stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum StopReason {
    /// The relative decrease of the objective fell below 1e-5 (or the model predicted none).
    Converged,
    /// The certified steps reached [`FitSettings::iterations`].
    MaxIterations,
    /// The trust region shrank below 1e-6 without an acceptable step.
    NoProgress,
    /// A step subproblem failed in the solver; the model is the last certified iterate.
    SolverFailure {
        /// The solver's message.
        detail: String,
    },
    /// `--unconstrained`: Levenberg–Marquardt only.
    Unconstrained,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Converged => write!(f, "converged"),
            StopReason::MaxIterations => write!(f, "maximum number of iterations reached"),
            StopReason::NoProgress => write!(f, "no progress (trust region collapsed)"),
            StopReason::SolverFailure { detail } => {
                write!(f, "solver failure in a step subproblem: {detail}")
            }
            StopReason::Unconstrained => write!(f, "unconstrained fit (no certificate)"),
        }
    }
}

/// The part of a fit a progress record belongs to. Stored (in the progress channel and in JSON) as its name:
/// `lm`, `feasible`, `step`, `metric`, `warp`, `flow`, `flow_shooting_<start>`, `flow_<segments>_<start>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The unconstrained Levenberg–Marquardt warm start of the paper's network.
    Lm,
    /// The first certified network.
    Feasible,
    /// A certified step of the network.
    Step,
    /// A step of the metric (`--metric learn`).
    Metric,
    /// The warp's fit in front of the network.
    Warp,
    /// The flow family's fit as a whole (its last record).
    Flow,
    /// The multiple-shooting start of the flow fit from one of its starts.
    FlowShooting {
        /// Which start of the coarsest level.
        start: usize,
    },
    /// A level of the flow fit.
    FlowLevel {
        /// Spline pieces on the level.
        segments: usize,
        /// Which start of the coarsest level.
        start: usize,
    },
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Lm => f.write_str("lm"),
            Phase::Feasible => f.write_str("feasible"),
            Phase::Step => f.write_str("step"),
            Phase::Metric => f.write_str("metric"),
            Phase::Warp => f.write_str("warp"),
            Phase::Flow => f.write_str("flow"),
            Phase::FlowShooting { start } => write!(f, "flow_shooting_{start}"),
            Phase::FlowLevel { segments, start } => write!(f, "flow_{segments}_{start}"),
        }
    }
}

impl std::str::FromStr for Phase {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let number = |n: &str| n.parse::<usize>().ok();
        let phase = match s {
            "lm" => Some(Phase::Lm),
            "feasible" => Some(Phase::Feasible),
            "step" => Some(Phase::Step),
            "metric" => Some(Phase::Metric),
            "warp" => Some(Phase::Warp),
            "flow" => Some(Phase::Flow),
            _ => match s.strip_prefix("flow_shooting_") {
                Some(start) => number(start).map(|start| Phase::FlowShooting { start }),
                None => s
                    .strip_prefix("flow_")
                    .and_then(|rest| rest.split_once('_'))
                    .and_then(|(segments, start)| {
                        Some(Phase::FlowLevel {
                            segments: number(segments)?,
                            start: number(start)?,
                        })
                    }),
            },
        };
        phase.ok_or_else(|| format!("{s:?} is not a phase of a fit"))
    }
}

impl Serialize for Phase {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Phase {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        String::deserialize(deserializer)?
            .parse()
            .map_err(serde::de::Error::custom)
    }
}

/// One record of the training-progress channel (`crate::progress`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressRecord {
    /// The part of the fit the record belongs to.
    pub phase: Phase,
    /// The phase's own iteration number.
    pub iteration: usize,
    /// The value the phase minimises at this iterate.
    pub objective: f64,
    /// Training velocity RMSE in scaled units (1/s).
    pub data_error: f64,
    /// Verified certificate margin (negative = certified); absent for unconstrained iterates.
    pub constraint_margin: Option<f64>,
    /// Largest change of a network parameter in this step.
    pub step_size: f64,
    /// Trust-region radius; absent where the phase has none.
    pub trust_radius: Option<f64>,
    /// Whether the step was kept.
    pub accepted: bool,
}

impl FitSettings {
    /// Checks that the settings describe a fit: a positive rate, usable weights, a family they apply to.
    /// (`learn::fit::check_settings` adds the limits of what a fit can afford.)
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.rate > 0.0 && self.rate.is_finite()) {
            return Err(SettingsError::Invalid(format!(
                "the rate must be positive and finite, got {}",
                self.rate
            )));
        }
        if !(self.alpha > 0.0
            && self.alpha.is_finite()
            && self.beta >= 0.0
            && self.beta.is_finite())
        {
            return Err(SettingsError::Invalid(format!(
                "alpha must be positive and beta non-negative, got {} and {}",
                self.alpha, self.beta
            )));
        }
        if self.unconstrained && self.family != Family::Network {
            return Err(SettingsError::Invalid(
                "an unconstrained fit exists only for the network family".into(),
            ));
        }
        if self.warp_layers > 0 {
            let max = crate::certificate::MAX_LAYER_LIPSCHITZ - 0.009;
            if !(self.warp_lipschitz > 0.0 && self.warp_lipschitz <= max) {
                return Err(SettingsError::WarpLipschitz {
                    got: self.warp_lipschitz,
                    max,
                });
            }
            if self.warp_hidden == 0 {
                return Err(SettingsError::EmptyWarpLayers {
                    layers: self.warp_layers,
                });
            }
        }
        if self.family == Family::Flow {
            self.flow.validate().map_err(SettingsError::Flow)?;
        }
        Ok(())
    }
}

/// Settings of the flow fit (stored in the model file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlowSettings {
    /// Number of ridge-shear layers.
    pub layers: usize,
    /// Spline pieces per profile on the finest level.
    pub segments: usize,
    /// Coarse-to-fine levels: the coarsest has `segments / 2^(levels − 1)` pieces.
    pub levels: usize,
    /// The knot grid covers `[−radius, radius]` along each ridge direction (scaled units: the data lies in
    /// the unit ball).
    pub radius: f64,
    /// β: weight of the splines' curvature `∫ t''²`.
    pub smoothing: f64,
    /// β₁: weight of the splines' slope `∫ t'²`, which keeps the shears, and so the field's Jacobian,
    /// moderate where the data does not ask for more.
    pub shear: f64,
    /// Maximum Levenberg–Marquardt iterations per level.
    pub iterations: usize,
    /// k₀ as a multiple of `ln(50)/T` (T: median demonstration duration).
    pub rate_floor: f64,
    /// Samples per Gauss–Newton matrix (the objective always uses all).
    pub gn_samples: usize,
    /// Horizon of the multiple-shooting start as a fraction of the median duration (0: none).
    pub shooting: f64,
    /// Levenberg–Marquardt iterations of the multiple-shooting start.
    pub shooting_iterations: usize,
    /// A level stops once an iteration gains less than this fraction of the objective.
    pub tolerance: f64,
    /// Fit a clock per demonstration: the rollout from its start at time `τ = e^σ max(0, t − shift)` is
    /// compared with the demonstration at time t. The shift lets a demonstration that starts from rest
    /// (which a contracting field cannot: it moves at once) be met without a steep flow at its start, the
    /// rate lets demonstrations of one shape that were drawn at different paces share one field.
    pub clocks: bool,
    /// Weight of the shifts' penalty `Σ shift²/T²`.
    pub shift_penalty: f64,
    /// Weight of the rates' penalty `Σ σ²`.
    pub pace_penalty: f64,
    /// Starts of the coarsest level, each with the ridge directions turned by another half radian; the
    /// one with the lowest objective is refined (a start can fall into a poor minimum on curly shapes).
    pub starts: usize,
}

impl Default for FlowSettings {
    /// The detailed planar flow ([`FlowSettings::detailed`] for n = 2).
    fn default() -> Self {
        FlowSettings {
            layers: 12,
            segments: 32,
            levels: 3,
            radius: 1.3,
            smoothing: 2e-6,
            shear: 1e-3,
            iterations: 60,
            rate_floor: 1.3,
            gn_samples: 500,
            shooting: 0.1,
            shooting_iterations: 30,
            tolerance: 1e-5,
            clocks: true,
            shift_penalty: 1e-3,
            pace_penalty: 3e-2,
            starts: 3,
        }
    }
}

/// A flow setting a fit cannot run with.
#[derive(Debug, Error, PartialEq)]
pub enum FlowSettingsError {
    /// No layers, or more than a flow can hold.
    #[error("a flow needs 1..={max} layers; got {got}")]
    Layers {
        /// Layers asked for.
        got: usize,
        /// The largest number ([`crate::flow::MAX_LAYERS`]).
        max: usize,
    },
    /// `segments` does not halve `levels − 1` times into whole pieces, at least 2 on the coarsest level.
    #[error("{segments} spline pieces cannot be halved {halvings} times into whole pieces (at least 2 on the coarsest level)")]
    Segments {
        /// Pieces on the finest level.
        segments: usize,
        /// Halvings to the coarsest level (`levels − 1`).
        halvings: usize,
    },
    /// `radius` or `rate_floor` is not positive and finite.
    #[error("flow setting {name} must be positive and finite; got {value}")]
    NotPositive {
        /// The setting's name, e.g. `radius`.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A penalty weight or fraction (`smoothing`, `shear`, `shooting`, `tolerance`, `shift_penalty`,
    /// `pace_penalty`) is negative, NaN or infinite.
    #[error("flow setting {name} must be zero or positive and finite; got {value}")]
    Negative {
        /// The setting's name, e.g. `shear`.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

impl FlowSettings {
    /// The more detailed of the two flows `--model auto` chooses between, for n-D data: 12 layers of
    /// 32 pieces in 2-D, 8 layers of 16 in 3-D (two profiles per layer: about the same parameter count and
    /// fit time).
    pub fn detailed(n: usize) -> FlowSettings {
        match n {
            2 => FlowSettings::default(),
            _ => FlowSettings {
                layers: 8,
                segments: 16,
                levels: 2,
                shear: 3e-3,
                ..FlowSettings::default()
            },
        }
    }

    /// The smoother of the two: fewer layers and pieces, and ten times the shear penalty.
    pub fn smooth(n: usize) -> FlowSettings {
        FlowSettings {
            layers: if n == 2 { 8 } else { 6 },
            segments: 16,
            levels: 2,
            shear: 1e-2,
            ..FlowSettings::default()
        }
    }

    /// Checks the settings before a fit.
    pub fn validate(&self) -> Result<(), FlowSettingsError> {
        if self.layers == 0 || self.layers > crate::flow::MAX_LAYERS {
            return Err(FlowSettingsError::Layers {
                got: self.layers,
                max: crate::flow::MAX_LAYERS,
            });
        }
        let halvings = self.levels.max(1) - 1;
        let coarse = self.segments >> halvings;
        if coarse < 2 || coarse << halvings != self.segments {
            return Err(FlowSettingsError::Segments {
                segments: self.segments,
                halvings,
            });
        }
        for (name, value) in [("radius", self.radius), ("rate_floor", self.rate_floor)] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(FlowSettingsError::NotPositive { name, value });
            }
        }
        for (name, value) in [
            ("smoothing", self.smoothing),
            ("shear", self.shear),
            ("shooting", self.shooting),
            ("tolerance", self.tolerance),
            ("shift_penalty", self.shift_penalty),
            ("pace_penalty", self.pace_penalty),
        ] {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(FlowSettingsError::Negative { name, value });
            }
        }
        Ok(())
    }

    /// Spline pieces on each level, coarsest first.
    pub fn level_segments(&self) -> Vec<usize> {
        let halvings = self.levels.max(1) - 1;
        (0..=halvings).rev().map(|h| self.segments >> h).collect()
    }
}

/// How the training set is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataOptions {
    /// Indices of the demonstrations to use (all when `None`).
    pub demos: Option<Vec<usize>>,
    /// The goal in world units; default: the mean of the demonstrations' end points.
    pub goal: Option<Vec<f64>>,
    /// Refuse the default goal when an end point is farther than this fraction of the motion size
    /// (largest distance of a start from the goal) from the mean end point.
    pub max_goal_spread: f64,
    /// Fit on at most this many samples (evenly strided within each demonstration, ends kept); every
    /// sample is still used for evaluation.
    pub max_train_samples: usize,
}

impl Default for DataOptions {
    fn default() -> Self {
        DataOptions {
            demos: None,
            goal: None,
            max_goal_spread: 0.1,
            max_train_samples: 600,
        }
    }
}

/// The two flows `--model auto` chooses between ([`FlowSettings::detailed`], [`FlowSettings::smooth`]),
/// and the one it fits without a choice in joint space (n ≥ 4), stored by name (`detailed`, `smooth`,
/// `joint_space`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlowCandidate {
    /// The more detailed flow.
    Detailed,
    /// The smoother flow.
    Smooth,
    /// From 4-D on: the detailed flow from one start, its Gauss–Newton matrices on 250 samples, without a
    /// held-out choice (each fit costs about n² times a planar one), and a thirtieth of its shear penalty:
    /// the ridge profiles of a joint-space path must bend more sharply for the arm's tip to follow its path,
    /// and the 3-D penalty left the LASA-made joint paths' tips up to 1.57× farther from their paths than a
    /// Cartesian model's (1e-4: 1.21×; `corpus/benches/joint.rs`).
    JointSpace,
}

impl FlowCandidate {
    /// The candidate's flow settings for n-D data.
    pub fn settings(self, n: usize) -> FlowSettings {
        match self {
            FlowCandidate::Detailed => FlowSettings::detailed(n),
            FlowCandidate::Smooth => FlowSettings::smooth(n),
            FlowCandidate::JointSpace => FlowSettings {
                starts: 1,
                gn_samples: 250,
                shear: 1e-4,
                ..FlowSettings::detailed(n)
            },
        }
    }
}

impl std::fmt::Display for FlowCandidate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FlowCandidate::Detailed => "detailed",
            FlowCandidate::Smooth => "smooth",
            FlowCandidate::JointSpace => "joint-space",
        })
    }
}

/// One candidate's held-out result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateScore {
    /// Which candidate.
    pub name: FlowCandidate,
    /// Its flow settings.
    pub settings: FlowSettings,
    /// Mean held-out DTW distance, world units (`None`: its rollouts failed at the data's rate).
    pub held_out_dtwd: Option<f64>,
}

/// How `--model auto` chose (stored in the model file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Indices (among the used demonstrations) held out for the choice; empty without a choice.
    pub held_out: Vec<usize>,
    /// Every candidate, with its held-out score.
    pub candidates: Vec<CandidateScore>,
    /// The chosen candidate.
    pub chosen: FlowCandidate,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_are_stored_by_their_names() {
        for (phase, name) in [
            (Phase::Lm, "lm"),
            (Phase::Feasible, "feasible"),
            (Phase::Step, "step"),
            (Phase::Metric, "metric"),
            (Phase::Warp, "warp"),
            (Phase::Flow, "flow"),
            (Phase::FlowShooting { start: 2 }, "flow_shooting_2"),
            (
                Phase::FlowLevel {
                    segments: 16,
                    start: 0,
                },
                "flow_16_0",
            ),
        ] {
            assert_eq!(phase.to_string(), name);
            assert_eq!(name.parse::<Phase>(), Ok(phase));
            let json = serde_json::to_string(&phase).unwrap();
            assert_eq!(serde_json::from_str::<Phase>(&json).unwrap(), phase);
        }
        for bad in ["", "lbfgs", "flow_x_1", "flow_16", "flow_shooting_"] {
            assert!(bad.parse::<Phase>().is_err(), "{bad}");
        }
    }

    #[test]
    fn flow_weights_must_be_non_negative_and_finite() {
        assert_eq!(FlowSettings::default().validate(), Ok(()));
        let zero = FlowSettings {
            smoothing: 0.0,
            shear: 0.0,
            ..FlowSettings::default()
        };
        assert_eq!(zero.validate(), Ok(()));
        for bad in [-1e-3, f64::NAN, f64::INFINITY] {
            for s in [
                FlowSettings {
                    shear: bad,
                    ..FlowSettings::default()
                },
                FlowSettings {
                    smoothing: bad,
                    ..FlowSettings::default()
                },
            ] {
                let err = s.validate().unwrap_err();
                assert!(matches!(err, FlowSettingsError::Negative { .. }), "{err}");
            }
        }
        let radius = FlowSettings {
            radius: 0.0,
            ..FlowSettings::default()
        };
        assert!(matches!(
            radius.validate(),
            Err(FlowSettingsError::NotPositive { name: "radius", .. })
        ));
    }
}
