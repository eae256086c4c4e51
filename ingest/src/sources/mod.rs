//! Source readers: each turns one kind of file into a [`Recording`]. The format is detected from the
//! file's magic bytes first and its extension second.

pub mod azure_json;
pub mod joint_state;
pub mod joints;
pub mod kinect_csv;
pub mod lasa_mat;
pub mod matfile;
pub mod ntu_skeleton;
pub mod ros1;
pub mod ros_topics;
pub mod rosbag2;
pub mod tf;

use crate::recording::{JointRecording, Recording, SampleStore};
/// The formats cdsp reads: what [`detect`] finds is what the readers write into the provenance.
pub use formats::Format;
use joint_state::JointStateRequest;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Options that select what to read from a file.
#[derive(Debug, Clone, Default)]
pub struct SourceOptions {
    /// Read this topic (PointStamped / PoseStamped / TransformStamped / TFMessage) instead of `/tf`.
    pub topic: Option<String>,
    /// Only the samples of this joint are needed (the joint the pipeline learns from). A ROS 1 bag's
    /// skeleton is then read without decoding the other openni joints' samples: each of their tracks keeps
    /// only its earliest sample, so that the recording still names every joint and person and starts when
    /// it did (what the pipeline needs of them). If the bag turns out to hold a single other joint, which
    /// the pipeline would choose instead, it is read again in full. `None`: every sample.
    pub only_joint: Option<String>,
    /// Read these joints of this `sensor_msgs/JointState` topic ([`open_joint_states`]) instead of a
    /// skeleton or point topic.
    pub joint_state: Option<JointStateRequest>,
    /// Also read the joint names of every `sensor_msgs/JointState` topic (`--list` shows them), and list a
    /// bag without `/tf` rather than refuse it.
    pub joint_names: bool,
}

/// Why a file could not be read into a [`Recording`].
#[derive(Debug, Error)]
pub enum SourceError {
    /// The file (or directory) could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// Neither the first bytes nor the extension name a format cdsp reads (or a rosbag2 directory holds
    /// no storage file).
    #[error("{path}: unrecognised file format (expected a ROS 1 bag, a rosbag2 MCAP or .db3, a Kinect CSV/JSON/.skeleton export or a LASA .mat)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The file is of a known format but its content is broken or inconsistent; the detail says where.
    #[error("{path}: {detail}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// A rosbag2 MCAP file's record framing is damaged (found before the `mcap` crate reads it).
    #[error("{path}: MCAP: {source}")]
    DamagedMcap {
        /// The storage file.
        path: PathBuf,
        /// What is out of bounds.
        source: contract::Damage,
    },
    /// The topic asked for (`--topic`) is not in the bag.
    #[error("{path}: no topic {topic}; topics in the file: {available}")]
    NoSuchTopic {
        /// The bag.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// The topics the bag has, for the message.
        available: String,
    },
    /// The file is valid but uses something cdsp does not read (a split bag, a MAT-file version, a
    /// topic chosen in a file without topics, ...).
    #[error("{path}: {detail}")]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is not supported.
        detail: String,
    },
}

/// Detects the format from the first bytes and the extension.
pub fn detect(path: &Path) -> Result<Format, SourceError> {
    use std::io::Read;
    let io = |source| SourceError::Io {
        path: path.into(),
        source,
    };
    let target = if path.is_dir() {
        find_rosbag2_storage(path)?
    } else {
        path.to_path_buf()
    };
    let mut head = [0u8; 128];
    let mut file = std::fs::File::open(&target).map_err(io)?;
    let n = file.read(&mut head).map_err(io)?;
    let head = &head[..n];
    let ext = target
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let format = if head.starts_with(b"#ROSBAG V2.0\n") {
        Format::Ros1Bag
    } else if head.starts_with(b"\x89MCAP0\r\n") {
        Format::Rosbag2Mcap
    } else if head.starts_with(b"SQLite format 3\0") {
        Format::Rosbag2Sqlite3
    } else if head.starts_with(b"MATLAB 5.0 MAT-file") {
        Format::LasaMat
    } else {
        match ext.as_str() {
            "csv" => Format::KinectV2Csv,
            "json" => Format::AzureKinectJson,
            "skeleton" => Format::NtuSkeleton,
            // MAT-files without a level-5 text header (7.3, level 4) go to the MAT reader, which says why it refuses them.
            "mat" => Format::LasaMat,
            _ => return Err(SourceError::UnknownFormat { path: path.into() }),
        }
    };
    Ok(format)
}

/// The file whose bytes a recording is (what its SHA-256 is taken of): the path itself, or a rosbag2
/// directory's storage file.
pub fn content_file(path: &Path) -> Result<PathBuf, SourceError> {
    if path.is_dir() {
        find_rosbag2_storage(path)
    } else {
        Ok(path.to_path_buf())
    }
}

/// A rosbag2 bag is a directory with `metadata.yaml` and one storage file; accept the directory.
/// Finds that storage file (`.mcap` or `.db3`); none is [`SourceError::UnknownFormat`], several are
/// [`SourceError::Unsupported`] (split bags).
pub fn find_rosbag2_storage(dir: &Path) -> Result<PathBuf, SourceError> {
    let entries = std::fs::read_dir(dir).map_err(|source| SourceError::Io {
        path: dir.into(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("mcap" | "db3")))
        .collect();
    files.sort();
    match files.len() {
        1 => Ok(files.remove(0)),
        0 => Err(SourceError::UnknownFormat { path: dir.into() }),
        _ => Err(SourceError::Unsupported { path: dir.into(), detail: format!("rosbag2 directory with {} storage files; split bags are not read yet, pass one file", files.len()) }),
    }
}

/// Reads the joint states `options` ask for ([`SourceOptions::joint_state`]) from a ROS bag.
pub fn open_joint_states(
    path: &Path,
    options: &SourceOptions,
) -> Result<JointRecording, SourceError> {
    match detect(path)? {
        Format::Ros1Bag => ros1::open_joint_states(path, options),
        Format::Rosbag2Mcap => rosbag2::open_mcap_joint_states(path, options),
        Format::Rosbag2Sqlite3 => rosbag2::open_sqlite_joint_states(path, options),
        format => Err(SourceError::Unsupported {
            path: path.into(),
            detail: format!(
                "joint states (sensor_msgs/JointState) are read from ROS bags; this is a {format:?} file"
            ),
        }),
    }
}

/// Reads a whole file into a [`Recording`].
pub fn open(path: &Path, options: &SourceOptions) -> Result<Recording, SourceError> {
    open_into(path, options)
}

/// Reads a whole file into a [`Recording`] whose samples are in `S`: bags put them there as they are
/// read; the other formats, small enough to read at once, are read into a `Vec` first.
pub fn open_into<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
) -> Result<Recording<S>, SourceError> {
    let format = detect(path)?;
    // Skeleton exports and .mat files have no topics; a topic given for one is a mistake, not a no-op.
    let is_bag = matches!(
        format,
        Format::Ros1Bag | Format::Rosbag2Mcap | Format::Rosbag2Sqlite3
    );
    if let (Some(topic), false) = (&options.topic, is_bag) {
        return Err(SourceError::Unsupported {
            path: path.into(),
            detail: format!(
                "a topic ({topic}) can only be chosen in ROS bags; this is a {format:?} file"
            ),
        });
    }
    match format {
        Format::KinectV2Csv => kinect_csv::read(path).map(Recording::into_store),
        Format::AzureKinectJson => azure_json::read(path).map(Recording::into_store),
        Format::NtuSkeleton => ntu_skeleton::read(path).map(Recording::into_store),
        Format::LasaMat => lasa_mat::read(path).map(Recording::into_store),
        Format::Ros1Bag => ros1::open(path, options),
        Format::Rosbag2Mcap => rosbag2::open_mcap(path, options),
        Format::Rosbag2Sqlite3 => rosbag2::open_sqlite(path, options),
        // `detect` finds files only; arrays are handed over in memory (`ingest::arrays`).
        Format::Arrays | Format::ArraysWithVelocities => {
            Err(SourceError::UnknownFormat { path: path.into() })
        }
    }
}
