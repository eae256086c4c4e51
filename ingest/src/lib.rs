//! cdsp's first stage: recordings (Kinect skeletons in ROS bags, skeleton exports, LASA `.mat` files)
//! become [`Demonstration`]s of one joint, written as `demos.mcap` in the channel contract.
//!
//! Data flows `sources` (file → [`Recording`]) → pipeline (cleaning, segmentation, smoothing,
//! differentiation → [`Demonstration`]s) → [`demos_file`] (the MCAP contract).

pub mod demonstration;
pub mod demos_file;
pub mod pipeline;
pub mod recording;
pub mod sources;
#[cfg(feature = "viewer")]
pub mod viewer;

pub use demonstration::Demonstration;
pub use demos_file::{
    read_demonstrations, write_demos, write_skeleton, DemoSet, DemosFileError, IngestRecord,
    SourceRef,
};
pub use pipeline::{run as run_pipeline, Outcome, PipelineError, Report, Settings, Smoothing};
pub use recording::{Format, NaturalSegmentation, Recording, Track, TrackSample};
