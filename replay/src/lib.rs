//! Motion generation from learned contracting models: rollouts, perturbations, goals, tasks and obstacles.
//!
//! Everything is generated into one [`Replay`] value (rollouts with stamps, events, obstacles, the
//! summary) by [`Request::generate`], and written out by sinks that only read it: MCAP
//! ([`mcap_sink`]), PNG ([`plot`]) and Baxter joint states ([`robot_sink`]) here, Rerun elsewhere.

pub mod defaults;
pub mod generate;
pub mod limits;
pub mod mcap_sink;
pub mod obstacles;
pub mod perturb;
pub mod plot;
pub mod record;
pub mod report;
pub mod robot_sink;
pub mod speed;
pub mod starts;
pub mod state_serde;
pub mod task;
#[cfg(feature = "viewer")]
pub mod viewer;

// The fields and integrators replay runs are `cdsp-model`'s (a controller runs them without replay).
pub use generate::{Event, FieldSource, GenerateError, Plan, Replay, Request, Rollout, Settings};
pub use model::field::{GoalField, LinearField, Towards, VectorField};
pub use model::Certification;
