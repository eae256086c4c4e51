//! Azure Kinect body tracking JSON, as written by the SDK's `offline_processor` sample:
//! `{"joint_names": [32 names], "frames": [{"timestamp_usec", "bodies": [{"body_id",
//! "joint_positions": [[x, y, z] x 32] (millimetres), "joint_orientations": [[w, x, y, z] x 32]}]}]}`.
//!
//! The file is deserialized straight into the few fields cdsp uses (orientations and any other keys are
//! skipped without building a document tree). Positions are converted to metres; stamps are the device
//! `timestamp_usec`. Joint names map through [`super::joints::AZURE_KINECT`] (both `SPINE_NAVEL` and the
//! older `SPINE_NAVAL`); without `joint_names` the SDK's joint order is assumed.

use super::joints::{self, SkeletonTracks, AZURE_KINECT};
use super::SourceError;
use crate::recording::{Format, Recording, TopicInfo};
use nalgebra::Vector3;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The depth camera frame of the Azure Kinect: x right, y down, z forward (out of the camera), metres.
pub const FRAME: &str = "azure_kinect_depth";

#[derive(Deserialize)]
struct File {
    joint_names: Option<Vec<String>>,
    frames: Option<Vec<Frame>>,
}

#[derive(Deserialize)]
struct Frame {
    timestamp_usec: u64,
    #[serde(default)]
    bodies: Vec<Body>,
}

#[derive(Deserialize)]
struct Body {
    body_id: BodyId,
    joint_positions: Vec<[f64; 3]>,
}

/// The SDK writes integer ids; accept strings too.
#[derive(Deserialize)]
#[serde(untagged)]
enum BodyId {
    Number(u64),
    Text(String),
}

impl BodyId {
    fn label(&self) -> String {
        match self {
            BodyId::Number(n) => n.to_string(),
            BodyId::Text(s) => s.clone(),
        }
    }
}

/// Reads an Azure Kinect body tracking JSON file: one track per body and joint, in [`FRAME`].
pub fn read(path: &Path) -> Result<Recording, SourceError> {
    let corrupt = |detail: String| SourceError::Corrupt {
        path: path.into(),
        detail,
    };
    let file = std::fs::File::open(path).map_err(|source| SourceError::Io {
        path: path.into(),
        source,
    })?;
    let parsed: File = serde_json::from_reader(std::io::BufReader::new(file))
        .map_err(|e| corrupt(format!("not Azure Kinect body tracking JSON: {e}")))?;
    let frames = parsed.frames.ok_or_else(|| {
        corrupt("no `frames` array (Azure Kinect offline_processor JSON has `joint_names` and `frames`)".into())
    })?;
    let names: Vec<&'static str> = match &parsed.joint_names {
        Some(names) => names
            .iter()
            .map(|n| {
                AZURE_KINECT
                    .index_of(n)
                    .and_then(|i| AZURE_KINECT.canonical(i))
                    .or_else(|| joints::canonical_name(n))
                    .ok_or_else(|| {
                        let known: Vec<&str> = AZURE_KINECT.source_names().collect();
                        corrupt(format!(
                            "unknown joint name `{n}` in `joint_names`; Azure Kinect joints are {}",
                            known.join(", ")
                        ))
                    })
            })
            .collect::<Result<_, _>>()?,
        None => {
            tracing::warn!(
                "{}: no `joint_names`; assuming the Azure Kinect SDK's order of 32 joints",
                path.display()
            );
            (0..AZURE_KINECT.len())
                .filter_map(|i| AZURE_KINECT.canonical(i))
                .collect()
        }
    };
    let mut tracks = SkeletonTracks::new(&AZURE_KINECT, FRAME);
    let mut bodies = 0u64;
    for (f, frame) in frames.iter().enumerate() {
        let stamp_ns = frame.timestamp_usec.checked_mul(1000).ok_or_else(|| {
            corrupt(format!(
                "frames[{f}]: timestamp_usec {} is out of range",
                frame.timestamp_usec
            ))
        })?;
        for (b, body) in frame.bodies.iter().enumerate() {
            if body.joint_positions.len() != names.len() {
                return Err(corrupt(format!(
                    "frames[{f}].bodies[{b}]: {} joint positions for {} joint names",
                    body.joint_positions.len(),
                    names.len()
                )));
            }
            let id = body.body_id.label();
            for (&joint, p) in names.iter().zip(&body.joint_positions) {
                tracks.push(Some(&id), joint, stamp_ns, Vector3::from(*p) / 1000.0, true);
            }
            bodies += 1;
        }
    }
    let topics = BTreeMap::from([(
        "frames".to_string(),
        TopicInfo {
            type_name: format!("Azure Kinect body frames ({bodies} body records)"),
            messages: frames.len() as u64,
            joints: Vec::new(),
        },
    )]);
    Ok(tracks.finish(Format::AzureKinectJson, topics))
}
