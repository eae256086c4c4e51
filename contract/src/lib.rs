//! The contract between cdsp's stages: which ROS 2 messages go on which MCAP topics, how they are
//! encoded (CDR), how outputs are written (atomically, deterministically) and how files are hashed (the
//! SHA-256 every provenance names a file by).
//!
//! The channel layout is documented in `docs/contract.md`; every tool writes through [`Ros2McapWriter`]
//! so that all of cdsp's files are valid rosbag2 MCAP files.

pub mod cdr;
pub mod error_text;
pub mod hash;
pub mod mcap_out;
pub mod msgs;
pub mod output;
pub mod reader;
pub mod topics;
pub mod writer;

pub use cdr::{CdrError, CdrReader, CdrWriter};
pub use error_text::error_text;
pub use hash::{sha256_file, sha256_hex};
pub use msgs::RosMessage;
pub use output::{AtomicOutput, OutputError, RunOutputs};
pub use reader::{Damage, McapFile, ReadError};
pub use writer::{Ros2McapWriter, WriterError};

/// The version of cdsp that wrote a file; recorded in every metadata record.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");
