//! Where a recording came from: its [`Format`] and the [`SourceRef`] every later file carries.

use serde::{Deserialize, Serialize};

/// The file formats cdsp reads (written into every output's provenance by these names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Format {
    #[serde(rename = "ros1-bag")]
    Ros1Bag,
    #[serde(rename = "rosbag2-mcap")]
    Rosbag2Mcap,
    #[serde(rename = "rosbag2-sqlite3")]
    Rosbag2Sqlite3,
    #[serde(rename = "kinect-v2-csv")]
    KinectV2Csv,
    #[serde(rename = "ntu-skeleton")]
    NtuSkeleton,
    #[serde(rename = "azure-kinect-json")]
    AzureKinectJson,
    #[serde(rename = "lasa-mat")]
    LasaMat,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Ros1Bag => "ros1-bag",
            Format::Rosbag2Mcap => "rosbag2-mcap",
            Format::Rosbag2Sqlite3 => "rosbag2-sqlite3",
            Format::KinectV2Csv => "kinect-v2-csv",
            Format::NtuSkeleton => "ntu-skeleton",
            Format::AzureKinectJson => "azure-kinect-json",
            Format::LasaMat => "lasa-mat",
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
    pub path: String,
    pub sha256: String,
    /// Detected format.
    pub format: Format,
}
