//! Where a recording came from: its [`Format`] and the [`SourceRef`] every later file carries.

use serde::{Deserialize, Serialize};

/// The file formats cdsp reads (written into every output's provenance by these names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Format {
    /// A ROS 1 bag (`.bag`, format 2.0).
    #[serde(rename = "ros1-bag")]
    Ros1Bag,
    /// A rosbag2 recording in MCAP storage.
    #[serde(rename = "rosbag2-mcap")]
    Rosbag2Mcap,
    /// A rosbag2 recording in sqlite3 storage (`.db3`).
    #[serde(rename = "rosbag2-sqlite3")]
    Rosbag2Sqlite3,
    /// cdsp's CSV layout for Kinect v2 skeletons (docs/formats.md).
    #[serde(rename = "kinect-v2-csv")]
    KinectV2Csv,
    /// An NTU RGB+D `.skeleton` text file.
    #[serde(rename = "ntu-skeleton")]
    NtuSkeleton,
    /// The JSON the Azure Kinect Body Tracking SDK's `offline_processor` writes.
    #[serde(rename = "azure-kinect-json")]
    AzureKinectJson,
    /// A LASA handwriting data set `.mat` file (2-D).
    #[serde(rename = "lasa-mat")]
    LasaMat,
    /// Arrays of times and positions handed over in memory (the Python package's
    /// `Demonstration.from_arrays`), velocities by the pipeline's differences; not a file.
    #[serde(rename = "arrays")]
    Arrays,
    /// The same with velocities given beside the positions, used as given.
    #[serde(rename = "arrays-with-velocities")]
    ArraysWithVelocities,
}

impl Format {
    /// The name written into provenance and shown to users, e.g. `ros1-bag`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Ros1Bag => "ros1-bag",
            Format::Rosbag2Mcap => "rosbag2-mcap",
            Format::Rosbag2Sqlite3 => "rosbag2-sqlite3",
            Format::KinectV2Csv => "kinect-v2-csv",
            Format::NtuSkeleton => "ntu-skeleton",
            Format::AzureKinectJson => "azure-kinect-json",
            Format::LasaMat => "lasa-mat",
            Format::Arrays => "arrays",
            Format::ArraysWithVelocities => "arrays-with-velocities",
        }
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where a recording came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceRef {
    /// The recording's path as given to `cdsp-ingest`.
    pub path: String,
    /// SHA-256 of the input file (of its storage file for a rosbag2 directory), lower-case hex.
    pub sha256: String,
    /// Detected format.
    pub format: Format,
}
