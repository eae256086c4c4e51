//! The LASA handwriting data set: one MAT-file per shape holding `demos`, a 1x7 cell of structs with
//! `pos` (2xN positions), `t` (1xN times in seconds), `vel`, `acc` and `dt`.
//!
//! Each demo becomes one [`Track`] (`episode` = its index in the cell, joint `pen`, frame `lasa`), with
//! `dim = 2` and [`NaturalSegmentation::OnePerEpisode`]. LASA's own `vel`/`acc` are not used: the pipeline
//! differentiates every source the same way. Positions stay in the data set's units (millimetres on the
//! tablet); the target of every shape is the origin.

use super::matfile::{self, MatArray, MatValue};
use super::SourceError;
use crate::recording::{Format, NaturalSegmentation, Recording, TopicInfo, Track, TrackSample};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::path::Path;

/// The joint name given to the pen tip.
pub const JOINT: &str = "pen";
/// The frame of LASA positions (the tablet plane).
pub const FRAME: &str = "lasa";

/// Reads a LASA MAT-file: one track (episode) per demo in `demos`.
pub fn read(path: &Path) -> Result<Recording, SourceError> {
    let bytes = std::fs::read(path).map_err(|source| SourceError::Io {
        path: path.into(),
        source,
    })?;
    let corrupt = |detail: String| SourceError::Corrupt {
        path: path.into(),
        detail,
    };
    let variables = matfile::parse(&bytes).map_err(|e| corrupt(e.to_string()))?;
    let demos = find_demos(&variables).ok_or_else(|| {
        let names: Vec<String> = variables
            .iter()
            .map(|v| format!("{} ({})", v.name, v.describe()))
            .collect();
        corrupt(format!(
            "no variable `demos` (LASA layout); variables in the file: {}",
            names.join(", ")
        ))
    })?;
    let MatValue::Cell(cells) = &demos.value else {
        return Err(corrupt(format!(
            "`demos` is {}, expected a cell of structs with `pos` and `t`",
            demos.describe()
        )));
    };
    let tracks = cells
        .iter()
        .enumerate()
        .map(|(episode, demo)| {
            demo_track(episode, demo).map_err(|e| corrupt(format!("demos{{{}}}: {e}", episode + 1)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let topics = BTreeMap::from([(
        "demos".to_string(),
        TopicInfo {
            type_name: demos.describe(),
            messages: tracks.len() as u64,
            joints: Vec::new(),
        },
    )]);
    Ok(Recording {
        format: Format::LasaMat,
        dim: 2,
        tracks,
        segmentation: NaturalSegmentation::OnePerEpisode,
        topics,
        bones: Vec::new(),
    })
}

/// `demos` as a top-level variable (the data set's files), or as a field of a top-level struct.
fn find_demos(variables: &[MatArray]) -> Option<&MatArray> {
    variables
        .iter()
        .find(|v| v.name == "demos")
        .or_else(|| variables.iter().find_map(|v| v.field(0, "demos")))
}

fn demo_track(episode: usize, demo: &MatArray) -> Result<Track, String> {
    let numeric = |name: &str| -> Result<(&[usize], &[f64]), String> {
        let field = demo
            .field(0, name)
            .ok_or_else(|| format!("no field `{name}` (the demo is {})", demo.describe()))?;
        match &field.value {
            MatValue::Numeric { real, .. } => Ok((&field.dims, real)),
            _ => Err(format!(
                "`{name}` is {}, expected numeric",
                field.describe()
            )),
        }
    };
    let (pos_dims, pos) = numeric("pos")?;
    let (_, t) = numeric("t")?;
    if pos_dims.len() != 2 || pos_dims[0] != 2 {
        return Err(format!("`pos` is {pos_dims:?}, expected 2xN"));
    }
    let n = pos_dims[1];
    if t.len() != n {
        return Err(format!(
            "`t` has {} values but `pos` has {n} columns",
            t.len()
        ));
    }
    let samples = t
        .iter()
        .zip(pos.chunks_exact(2))
        .enumerate()
        .map(|(i, (&t, p))| {
            if !(t.is_finite() && t >= 0.0 && t * 1e9 < u64::MAX as f64) {
                return Err(format!(
                    "`t`({}) = {t} is not a time in seconds >= 0",
                    i + 1
                ));
            }
            // Non-finite positions are kept as untracked samples so the pipeline reports the gap.
            let position =
                (p[0].is_finite() && p[1].is_finite()).then(|| Vector3::new(p[0], p[1], 0.0));
            Ok(TrackSample {
                stamp_ns: (t * 1e9).round() as u64,
                position,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Track {
        joint: JOINT.into(),
        user: None,
        frame_id: FRAME.into(),
        episode,
        samples,
    })
}
