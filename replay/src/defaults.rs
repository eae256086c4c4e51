//! What replay takes from the model when the user leaves it open (`docs/replay.md`): the integrator's step
//! (the demonstrations' sampling period), the goal tolerance (1 % of the largest distance of a
//! demonstration's start from the goal) and the time limit (5 × the longest demonstration, at least 10 s),
//! and the checks that whatever was chosen can be integrated.

use formats::Demonstration;
use model::integrate::{Method, StopRule};
use model::Model;
use thiserror::Error;

/// The integrator, without its step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Classic fourth-order Runge–Kutta at a fixed step (the default).
    Rk4,
    /// Adaptive Dormand–Prince 5(4); the step becomes its largest step.
    DormandPrince {
        /// Relative error tolerance per step.
        rtol: f64,
        /// Absolute error tolerance per step, in the model's units.
        atol: f64,
    },
}

/// What the user chose; `None` leaves it to the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choices {
    /// Which integrator runs the field.
    pub integrator: Integrator,
    /// Integration step (RK4) or largest step (Dormand–Prince), in seconds; default the model's sample
    /// period.
    pub step_s: Option<f64>,
    /// Distance from the goal at which a rollout counts as arrived, in the model's units; default 1 % of
    /// the largest distance of a demonstration's start from the goal.
    pub goal_tolerance: Option<f64>,
    /// Longest a rollout may run, in seconds; default 5 × the longest demonstration, at least 10 s.
    pub time_limit_s: Option<f64>,
}

/// A choice (given or taken from the model) that cannot be integrated with.
#[derive(Debug, Error, PartialEq)]
pub enum ChoiceError {
    /// The tolerance, time limit or step is zero, negative or not finite.
    #[error("{what} must be a positive number, got {value}")]
    NotPositive {
        /// The option it came from (`--tol`, `--time-limit`, `--step`).
        what: &'static str,
        /// The value found.
        value: f64,
    },
}

/// How to integrate and when to stop, for `model` and its demonstrations.
pub fn integration(
    model: &Model,
    demos: &[Demonstration],
    choices: &Choices,
) -> Result<(Method, StopRule), ChoiceError> {
    let goal = model.goal();
    let start_extent = demos
        .iter()
        .filter_map(|d| d.start())
        .map(|s| {
            (0..goal.len())
                .map(|i| (s[i] - goal[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    let tol = choices.goal_tolerance.unwrap_or(if start_extent > 0.0 {
        0.01 * start_extent
    } else {
        1e-3
    });
    let longest = demos.iter().map(|d| d.duration_s()).fold(0.0, f64::max);
    let time_limit_s = choices.time_limit_s.unwrap_or((5.0 * longest).max(10.0));
    let step_s = choices.step_s.unwrap_or_else(|| model.sample_period_s());
    for (value, what) in [
        (tol, "--tol"),
        (time_limit_s, "--time-limit"),
        (step_s, "--step (or the model's sample period)"),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(ChoiceError::NotPositive { what, value });
        }
    }
    let method = match choices.integrator {
        Integrator::Rk4 => Method::Rk4 { step_s },
        Integrator::DormandPrince { rtol, atol } => Method::DormandPrince {
            rtol,
            atol,
            max_step_s: step_s,
        },
    };
    let stop = StopRule {
        goal_tolerance: tol,
        time_limit_s,
    };
    Ok((method, stop))
}
