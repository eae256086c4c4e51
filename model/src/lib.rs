//! Running and verifying a learned cdsp model, without fitting it: what a replay, a robot controller or a
//! binding needs. A [`Model`] (read from `model.mcap` by [`Model::load`]) evaluates `ẋ = f(x)` and its
//! Jacobian towards any goal; [`Model::verify`] recomputes its contraction certificate from the
//! parameters (`docs/learning.md`), and [`integrate`] rolls any [`VectorField`] out with the integrators
//! `cdsp-replay` uses. Fitting (Levenberg–Marquardt, the SDP steps, Clarabel) lives in `cdsp-learn`.
//!
//! ```
//! use model::field::LinearField;
//! use model::integrate::{integrate, Method, StopRule, Unguarded};
//!
//! // ẋ = −2 (x − goal): contracting at rate 2 in the identity metric.
//! let field = LinearField::isotropic(2, 2.0, &[0.0, 0.0]);
//! let stop = StopRule { goal_tolerance: 1e-3, time_limit_s: 10.0 };
//! let path = integrate(
//!     &field,
//!     &Unguarded,
//!     &Method::Rk4 { step_s: 0.01 },
//!     &stop,
//!     &[1.0, -0.5],
//!     &[0.0, 0.0],
//!     &[],
//! );
//! assert_eq!(path.end, model::integrate::EndReason::Converged);
//! // A learned model is used the same way: `Model::load(path)?` and then
//! // `Towards::new(&model, model.goal())` is the `VectorField` to integrate.
//! ```

/// `$obj.$method::<N>(args)` with `N` the runtime state dimension `$n` (2 to [`MAX_DIM`]; larger values
/// take the [`MAX_DIM`] arm, which callers rule out on construction): a fixed size lets the compiler
/// unroll the small loops of one evaluation and keep its arrays in registers.
macro_rules! with_dim {
    ($n:expr, $obj:expr, $method:ident ( $($arg:expr),* $(,)? )) => {
        match $n {
            2 => $obj.$method::<2>($($arg),*),
            3 => $obj.$method::<3>($($arg),*),
            4 => $obj.$method::<4>($($arg),*),
            5 => $obj.$method::<5>($($arg),*),
            6 => $obj.$method::<6>($($arg),*),
            7 => $obj.$method::<7>($($arg),*),
            _ => $obj.$method::<8>($($arg),*),
        }
    };
}
// `with_dim!` lists every dimension up to MAX_DIM.
const _: () = assert!(formats::MAX_DIM == 8);

pub mod certificate;
pub mod field;
pub mod file;
pub mod flow;
pub mod integrate;
pub mod lineage;
pub mod loaded;
pub mod net;
pub mod progress;
pub mod settings;
pub mod spline;
#[cfg(test)]
mod test_support;
pub mod warp;

pub use certificate::{Certificate, CertificateError, CertificateMethod, CertificateReport};
pub use field::{GoalField, Towards, VectorField};
pub use file::{Audit, FitStats, LearnRecord, Model, ModelError, ModelFile, Provenance};
pub use flow::ShearFlow;
pub use formats::{Dim, MAX_DIM};
pub use loaded::{load, Certification, LoadError, LoadedModel, ModelLineage, Verified};
pub use net::ContractingNet;
pub use settings::{FitSettings, Phase, SettingsError};
pub use warp::Warp;
