//! Motion generation from learned contracting models: rollouts, perturbations, goals, tasks and obstacles.
//!
//! Everything is generated into one [`Replay`] value (rollouts with stamps, events, obstacles, the
//! summary) by [`Request::generate`], and written out by sinks that only read it: MCAP
//! ([`mcap_sink`]), PNG ([`plot`]) and Baxter joint states ([`robot_sink`]) here, Rerun elsewhere.

pub mod field;
pub mod generate;
pub mod integrate;
pub mod mcap_sink;
pub mod model;
pub mod obstacles;
pub mod perturb;
pub mod plot;
pub mod report;
pub mod robot_sink;
pub mod starts;
pub mod task;
#[cfg(feature = "viewer")]
pub mod viewer;

pub use field::{GoalField, LinearField, Towards, VectorField};
pub use generate::{
    Certification, Event, GenerateError, Plan, Provenance, Replay, Request, Rollout, Settings,
};
