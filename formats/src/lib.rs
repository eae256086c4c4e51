//! The files between cdsp's stages, below all of them: a [`Demonstration`] and where it came from
//! ([`SourceRef`], [`Format`]), the `demos.mcap` codec ([`write_demos`], [`read_demonstrations`]) with its
//! `cdsp.ingest` record ([`IngestRecord`]: ingest's settings and report, typed, in [`ingest_record`]), the
//! reading of `rollouts.mcap` ([`rollouts_file`]), the one way typed records go to and from MCAP metadata maps
//! of JSON text ([`record`]), and the one way records of several parts are merged ([`merge`]).
//!
//! ```
//! use formats::{point::padded, Demonstration, Format, Point};
//!
//! let demo = Demonstration {
//!     frame_id: "openni_depth_frame".into(),
//!     dim: 3,
//!     stamps_ns: vec![0, 500_000_000],
//!     positions: vec![padded(&[0.4, 0.1, 1.2]), padded(&[0.3, 0.0, 1.0])],
//!     velocities: vec![Point::zeros(); 2],
//! };
//! assert_eq!(demo.duration_s(), 0.5);
//! assert_eq!(demo.coords(1), [0.3, 0.0, 1.0]);
//! assert_eq!(Format::Ros1Bag.to_string(), "ros1-bag");
//! ```

pub mod demonstration;
pub mod demos_file;
pub mod dim;
pub mod ingest_record;
pub mod merge;
pub mod point;
pub mod record;
pub mod rollouts_file;
pub mod source;
pub mod space;
#[cfg(test)]
mod test_support;

pub use demonstration::Demonstration;
pub use demos_file::{
    demos_from, read_demonstrations, write_demo_messages, write_demos, write_ingest_record,
    DemoSet, DemosFileError,
};
pub use dim::{Dim, DimError, MAX_DIM};
pub use ingest_record::{IngestRecord, IngestSettings, IngestSummary};
pub use point::Point;
pub use source::{Format, SourceRef};
pub use space::{Joint, JointUnit, StateSpace};
