//! Certified contracting neural vector fields learned from demonstrations (`docs/learning.md`).
//!
//! Two certified families: [`flow::ShearFlow`] (the default: a linear contracting field seen through a
//! global diffeomorphism, fitted by [`flow_fit`]) and the paper's [`ContractingNet`] (optionally behind a
//! [`warp::Warp`]), fitted with Levenberg–Marquardt and sequential semidefinite programs solved by
//! Clarabel. [`certificate`] proves (and independently re-checks) that a model is contracting, [`mod@fit`]
//! runs a fit of either family, and [`Model`] is what `model.mcap` stores and `replay` evaluates.

// Links the system OpenBLAS that Clarabel's PSD cone calls through LAPACK.
extern crate openblas_src;

pub mod certificate;
pub mod fit;
pub mod flow;
pub mod flow_fit;
pub mod inputs;
pub mod lineage;
pub mod lm;
pub mod metric;
pub mod metrics;
pub mod model;
pub mod net;
pub mod objective;
pub mod pipeline;
pub mod progress;
pub mod rollout;
pub mod scp;
pub mod sdp;
pub mod selection;
pub mod spline;
#[cfg(test)]
mod test_support;
pub mod training;
#[cfg(feature = "viewer")]
pub mod viewer;
pub mod warp;
pub mod warp_fit;

pub use certificate::{Certificate, CertificateError, CertificateMethod, CertificateReport};
pub use fit::{fit, FitSettings, MetricMode, StopReason};
pub use flow::ShearFlow;
pub use model::{Model, ModelError};
pub use net::ContractingNet;
pub use warp::Warp;
