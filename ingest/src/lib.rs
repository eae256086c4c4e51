//! cdsp's first stage: recordings (Kinect skeletons in ROS bags, skeleton exports, LASA `.mat` files)
//! become [`Demonstration`]s of one joint, written as `demos.mcap` in the channel contract.
//!
//! Data flows `sources` (file → [`Recording`]) → pipeline (cleaning, segmentation, smoothing,
//! differentiation → [`Demonstration`]s) → `formats::demos_file` (the MCAP contract). [`job`] runs a recording
//! through them as `cdsp-ingest` does (hashing it meanwhile) and makes the record of the demos file it gives;
//! [`batch`] finds the recordings of a batch; what the tool prints is [`summary`]'s and [`listing`]'s.

pub mod arrays;
pub mod batch;
pub mod job;
pub mod listing;
pub mod options;
pub mod pipeline;
pub mod recording;
pub mod skeleton_file;
pub mod sources;
pub mod summary;
#[cfg(feature = "viewer")]
pub mod viewer;

// What ingest produces is defined by the formats below the stages; re-exported for ingest's users.
pub use formats::{
    read_demonstrations, write_demo_messages, write_demos, write_ingest_record, DemoSet,
    Demonstration, DemosFileError, Format, IngestRecord, SourceRef,
};
pub use pipeline::{run as run_pipeline, Outcome, PipelineError, Report, Settings, Smoothing};
pub use recording::{
    JointRecording, NaturalSegmentation, Recording, SampleStore, Track, TrackSample,
};
pub use skeleton_file::write_skeleton;
