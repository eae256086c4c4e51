//! A fit's options by name, with their defaults: what `cdsp-learn` takes on its command line
//! (`--flow-layers 12`) and `cdsp.fit` as keywords (`flow_layers=12`), made into the [`FitSettings`] and
//! [`DataOptions`] of a fit in one place. Options of another model than the one chosen are refused
//! ([`FitOptions::misplaced`]), so that a setting is never silently ignored.

use crate::fit::{Family, FitSettings, MetricMode};
use crate::training::DataOptions;
use model::settings::FlowSettings;

/// Which model to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ModelChoice {
    /// The certified flow, its detail chosen on held-out demonstrations (needs 3 or more; with fewer, the
    /// smooth flow).
    #[default]
    Auto,
    /// The certified flow with the --flow-* settings as given.
    Flow,
    /// The paper's network (Ravichandar & Dani 2015) with a sound certificate: --hidden, --rate, --metric.
    Paper,
    /// The paper's network behind a certified residual warp (--warp-layers, default 4, --warp-hidden).
    Warp,
}

impl ModelChoice {
    /// Every choice, in the order `--help` lists them.
    pub const ALL: [ModelChoice; 4] = [
        ModelChoice::Auto,
        ModelChoice::Flow,
        ModelChoice::Paper,
        ModelChoice::Warp,
    ];

    /// The choice's name (`auto`, `flow`, `paper`, `warp`).
    pub fn name(self) -> &'static str {
        self.names()[0]
    }

    /// The choice's name as a one-element list (a [`Choice`]'s values).
    fn names(self) -> &'static [&'static str] {
        match self {
            ModelChoice::Auto => &["auto"],
            ModelChoice::Flow => &["flow"],
            ModelChoice::Paper => &["paper"],
            ModelChoice::Warp => &["warp"],
        }
    }
}

/// The metric of the network's certificate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum MetricChoice {
    /// M = I (the paper's choice).
    #[default]
    Identity,
    /// Learn M by alternating SDPs over the metric with the network steps.
    Learn,
}

/// Every option of a fit. The doc comments are `cdsp-learn`'s `--help`; the defaults are the CLI's.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct FitOptions {
    /// Indices of the demonstrations to fit on, comma-separated (default: all).
    #[cfg_attr(
        feature = "cli",
        arg(long = "demos", value_name = "LIST", value_delimiter = ',')
    )]
    pub select: Option<Vec<usize>>,
    /// Goal in world units, comma-separated (default: mean end point of the demonstrations).
    #[cfg_attr(
        feature = "cli",
        arg(
            long,
            value_name = "X,Y[,Z]",
            value_delimiter = ',',
            allow_negative_numbers = true
        )
    )]
    pub goal: Option<Vec<f64>>,
    /// Refuse the default goal if an end point lies farther than this fraction of the motion size from
    /// the mean end point.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = DataOptions::default().max_goal_spread))]
    pub max_goal_spread: f64,
    /// Fit on at most this many samples (evenly strided per demonstration); evaluation uses all.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = DataOptions::default().max_train_samples))]
    pub max_train_samples: usize,
    /// Which model to fit (see the values); the default is the most accurate certified model the data
    /// supports. The options marked with a model apply to it only: with another, they are refused.
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value = "auto"))]
    pub model: ModelChoice,
    /// --model flow: number of ridge-shear layers of the flow.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FlowSettings::default().layers))]
    pub flow_layers: usize,
    /// --model flow: spline pieces per profile (on the finest of --flow-levels coarse-to-fine levels).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FlowSettings::default().segments))]
    pub flow_segments: usize,
    /// --model flow: coarse-to-fine levels (the splines start with segments / 2^(levels-1) pieces).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FlowSettings::default().levels))]
    pub flow_levels: usize,
    /// --model flow: weight of the splines' slope penalty (larger: a smoother, less detailed flow).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FlowSettings::default().shear))]
    pub flow_shear: f64,
    /// --model paper, warp: number of hidden sigmoid units h.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().hidden))]
    pub hidden: usize,
    /// --model paper, warp: weight α of the (normalised) velocity error.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().alpha))]
    pub alpha: f64,
    /// --model paper, warp: weight β of the regulariser |W|² + |U|² + |b|².
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().beta))]
    pub beta: f64,
    /// --model paper, warp: certified contraction rate λ in 1/s: |z(t)|_M <= exp(-λt)|z(0)|_M (the flow
    /// certifies the rate its fit gives).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().rate))]
    pub rate: f64,
    /// --model paper, warp: maximum number of certified (sequential convex) steps.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().iterations))]
    pub iterations: usize,
    /// --model paper, warp: maximum Levenberg–Marquardt iterations per restart of the warm start.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().lm_iterations))]
    pub lm_iterations: usize,
    /// --model paper, warp: number of seeded random restarts of the warm start.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().restarts))]
    pub restarts: usize,
    /// Seed of the network's random restarts (same seed and data: byte-identical model file). Any model
    /// records it, but the flow's fit (auto, flow) has no random start: for it the seed changes nothing.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().seed))]
    pub seed: u64,
    /// --model paper, warp: metric of the certificate.
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value = "identity"))]
    pub metric: MetricChoice,
    /// --metric learn: number of metric updates.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().metric_rounds))]
    pub metric_rounds: usize,
    /// --model paper, warp: Levenberg–Marquardt only, the paper's Experiment 2 baseline, with no
    /// certificate.
    #[cfg_attr(feature = "cli", arg(long))]
    pub unconstrained: bool,
    /// --model warp: residual layers of the certified warp φ in front of the network (y = φ(z) − φ(0),
    /// y_dot = g(y)).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = DEFAULT_WARP_LAYERS))]
    pub warp_layers: usize,
    /// --model warp: hidden tanh units per warp layer.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FitSettings::default().warp_hidden))]
    pub warp_hidden: usize,
}

/// The warp's residual layers with `--model warp` (the other models have none).
pub const DEFAULT_WARP_LAYERS: usize = 4;

impl Default for FitOptions {
    fn default() -> Self {
        let (data, fit, flow) = (
            DataOptions::default(),
            FitSettings::default(),
            FlowSettings::default(),
        );
        FitOptions {
            select: data.demos,
            goal: data.goal,
            max_goal_spread: data.max_goal_spread,
            max_train_samples: data.max_train_samples,
            model: ModelChoice::Auto,
            flow_layers: flow.layers,
            flow_segments: flow.segments,
            flow_levels: flow.levels,
            flow_shear: flow.shear,
            hidden: fit.hidden,
            alpha: fit.alpha,
            beta: fit.beta,
            rate: fit.rate,
            iterations: fit.iterations,
            lm_iterations: fit.lm_iterations,
            restarts: fit.restarts,
            seed: fit.seed,
            metric: MetricChoice::Identity,
            metric_rounds: fit.metric_rounds,
            unconstrained: fit.unconstrained,
            warp_layers: DEFAULT_WARP_LAYERS,
            warp_hidden: fit.warp_hidden,
        }
    }
}

/// The options that belong to one model (or to the learned metric), by field name.
const FLOW_OPTIONS: [&str; 4] = ["flow_layers", "flow_segments", "flow_levels", "flow_shear"];
// `seed` is every model's: the flow's fit has no random start, but a seed asked for is recorded, not refused.
const NETWORK_OPTIONS: [&str; 9] = [
    "hidden",
    "alpha",
    "beta",
    "rate",
    "iterations",
    "lm_iterations",
    "restarts",
    "metric",
    "unconstrained",
];
const WARP_OPTIONS: [&str; 2] = ["warp_layers", "warp_hidden"];

/// A setting as the options name it: `key` (`model`, `metric`) with one of `values`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Choice {
    /// The option: `model` or `metric`.
    pub key: &'static str,
    /// Its values (one for a choice made, one or more for what an option applies to).
    pub values: &'static [&'static str],
}

/// An option given for another choice than the one made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Misplaced {
    /// The option given, as a field name of [`FitOptions`] (`flow_layers`).
    pub option: &'static str,
    /// What it applies to (`model` `flow`).
    pub applies_to: Choice,
    /// What was chosen instead (`model` `auto`).
    pub chosen: Choice,
}

impl FitOptions {
    /// Every option's name (the fields of [`FitOptions`]), as `cdsp.fit` takes them as keywords.
    pub const NAMES: [&'static str; 22] = [
        "select",
        "goal",
        "max_goal_spread",
        "max_train_samples",
        "model",
        "flow_layers",
        "flow_segments",
        "flow_levels",
        "flow_shear",
        "hidden",
        "alpha",
        "beta",
        "rate",
        "iterations",
        "lm_iterations",
        "restarts",
        "seed",
        "metric",
        "metric_rounds",
        "unconstrained",
        "warp_layers",
        "warp_hidden",
    ];

    /// The first option `given` (by field name) that does not apply to the model (or metric) chosen.
    pub fn misplaced(&self, given: &dyn Fn(&str) -> bool) -> Option<Misplaced> {
        let network = matches!(self.model, ModelChoice::Paper | ModelChoice::Warp);
        let learned = network && self.metric == MetricChoice::Learn;
        let model = Choice {
            key: "model",
            values: self.model.names(),
        };
        let to_model = |values| Choice {
            key: "model",
            values,
        };
        let metric = match network {
            true => Choice {
                key: "metric",
                values: &["identity"],
            },
            false => model,
        };
        let checks: [(&[&'static str], bool, Choice, Choice); 4] = [
            (
                &FLOW_OPTIONS,
                self.model == ModelChoice::Flow,
                to_model(&["flow"]),
                model,
            ),
            (
                &NETWORK_OPTIONS,
                network,
                to_model(&["paper", "warp"]),
                model,
            ),
            (
                &WARP_OPTIONS,
                self.model == ModelChoice::Warp,
                to_model(&["warp"]),
                model,
            ),
            (
                &["metric_rounds"],
                learned,
                Choice {
                    key: "metric",
                    values: &["learn"],
                },
                metric,
            ),
        ];
        checks
            .into_iter()
            .find_map(|(ids, applies, applies_to, chosen)| {
                let option = ids.iter().find(|id| !applies && given(id))?;
                Some(Misplaced {
                    option,
                    applies_to,
                    chosen,
                })
            })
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
            ModelChoice::Auto => (Family::Auto, 0),
            ModelChoice::Flow => (Family::Flow, 0),
            ModelChoice::Paper => (Family::Network, 0),
            ModelChoice::Warp => (Family::Network, self.warp_layers),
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
                MetricChoice::Identity => MetricMode::Identity,
                MetricChoice::Learn => MetricMode::Learn,
            },
            unconstrained: self.unconstrained,
            metric_rounds: self.metric_rounds,
            warp_layers,
            warp_hidden: self.warp_hidden,
            ..FitSettings::default()
        }
    }
}
