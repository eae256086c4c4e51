//! Fitting certified contracting vector fields to demonstrations (`docs/learning.md`).
//!
//! Two certified families, both defined (with their certificates) in `cdsp-model`: the default flow
//! (`model::ShearFlow`: a linear contracting field seen through a global diffeomorphism, fitted end to end by
//! `flow_fit`) and the paper's network (`model::ContractingNet`, optionally behind a `model::Warp`), fitted
//! with Levenberg–Marquardt (`lm`) and sequential semidefinite programs (`scp`, `sdp`) solved by Clarabel;
//! those fitting modules are the crate's own.
//! [`learn_model`] runs a whole fit: which samples ([`training`]), the fit of either family ([`mod@fit`]), the
//! statistics and the provenance; [`write_learned`] writes `model.mcap`.
//!
//! ```
//! use formats::{DemoSet, Demonstration, IngestRecord};
//! use learn::{learn_model, Cancel, Family, FitSettings};
//!
//! // Three straight reaches to the origin, sampled at 100 Hz, x(t) = x₀ e^{−t}.
//! let demo = |y: f64| {
//!     let times: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
//!     Demonstration {
//!         frame_id: "world".into(),
//!         dim: 2,
//!         stamps_ns: times.iter().map(|t| (t * 1e9).round() as u64).collect(),
//!         positions: times.iter().map(|t| formats::point::padded(&[1.0, y]) * (-t).exp()).collect(),
//!         velocities: times.iter().map(|t| -formats::point::padded(&[1.0, y]) * (-t).exp()).collect(),
//!     }
//! };
//! let set = DemoSet {
//!     demos: vec![demo(0.2), demo(0.0), demo(-0.2)],
//!     // Demonstrations made here, not ingested: a placeholder record (a demos file read with
//!     // `formats::read_demonstrations` carries the record of the recording it was made from).
//!     record: testkit::placeholder_ingest_record("right_hand", "world", 2),
//!     file_sha256: None,
//! };
//! // The paper's network (fast to fit); `FitSettings::default()` is the certified flow chosen on held-out data.
//! let settings = FitSettings { family: Family::Network, ..FitSettings::default() };
//! let learned = learn_model(&set, &Default::default(), &settings, Cancel::never(), &mut |_| {}).unwrap();
//! let report = learned.model.verify().expect("a fitted model carries a certificate that verifies");
//! assert!(report.rate > 0.0);
//! ```

// Links the system OpenBLAS that Clarabel's PSD cone calls through LAPACK.
#[cfg(feature = "sdp")]
extern crate openblas_src;

pub mod cancel;
pub mod fit;
mod flow_fit;
pub mod inputs;
mod lm;
#[cfg(feature = "sdp")]
mod metric;
pub mod metrics;
#[cfg(feature = "sdp")]
mod network_fit;
#[cfg(feature = "sdp")]
mod objective;
pub mod options;
pub mod pipeline;
pub mod report;
#[cfg(feature = "sdp")]
mod scp;
#[cfg(feature = "sdp")]
mod sdp;
mod selection;
pub mod training;
#[cfg(feature = "sdp")]
mod warm_start;
#[cfg(feature = "sdp")]
mod warp_fit;

pub use cancel::Cancel;
pub use fit::{fit, Family, FitError, FitOutcome, FitSettings, MetricMode, StopReason};
pub use pipeline::{learn_model, write_learned, LearnError, Learned};
// The model a fit produces, and everything to run and verify it, is `cdsp-model`'s.
pub use model::{
    Certificate, CertificateError, CertificateMethod, CertificateReport, ContractingNet, Model,
    ModelError, ShearFlow, Warp,
};
