//! NTU RGB+D `.skeleton` text files (Kinect for Windows v2 skeletons of the NTU data sets).
//!
//! Layout, whitespace-separated, one record per line:
//! ```text
//! <frame count>
//! per frame:  <body count>
//!   per body: <body id> <clipped edges> <hand left conf> <hand left state> <hand right conf>
//!             <hand right state> <restricted> <lean x> <lean y> <tracking state>      (10 values)
//!             <joint count = 25>
//!             per joint: x y z depthX depthY colorX colorY orientW orientX orientY orientZ trackingState
//! ```
//! Positions are Kinect camera space in metres. The files carry no time stamps: frame `i` is stamped
//! `i / 30 s` (the Kinect v2 rate) from zero. A frame without a body leaves a gap in that body's track.

use super::joints::{SkeletonTracks, KINECT_V2};
use super::kinect_csv::FRAME;
use super::SourceError;
use crate::recording::{Format, Recording, TopicInfo};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::Path;

/// Kinect v2 skeleton rate; NTU frames are consecutive sensor frames.
pub const FRAME_RATE_HZ: u64 = 30;

const BODY_INFO_VALUES: usize = 10;
const JOINT_VALUES: usize = 12;

/// Lines of the file with their numbers, skipping blank lines.
struct Lines<R> {
    inner: std::io::Lines<R>,
    line: usize,
}

impl<R: BufRead> Lines<R> {
    /// The next non-blank line split into tokens; `what` names the record for messages.
    fn next(&mut self, what: &str) -> Result<(usize, Vec<String>), String> {
        loop {
            self.line += 1;
            match self.inner.next() {
                None => {
                    return Err(format!(
                        "file ends at line {} where {what} was expected",
                        self.line
                    ))
                }
                Some(Err(e)) => return Err(format!("line {}: {e}", self.line)),
                Some(Ok(text)) if text.trim().is_empty() => continue,
                Some(Ok(text)) => {
                    return Ok((
                        self.line,
                        text.split_whitespace().map(str::to_string).collect(),
                    ))
                }
            }
        }
    }

    /// A line holding exactly one non-negative count.
    fn count(&mut self, what: &str) -> Result<(usize, usize), String> {
        let (line, tokens) = self.next(what)?;
        match tokens.as_slice() {
            [n] => n
                .parse()
                .map(|n| (line, n))
                .map_err(|_| format!("line {line}: {what} `{n}` is not a count")),
            _ => Err(format!(
                "line {line}: expected {what} alone on the line, found {} values",
                tokens.len()
            )),
        }
    }

    /// Whether anything but blank lines remains.
    fn rest_is_blank(&mut self) -> Result<bool, String> {
        for text in self.inner.by_ref() {
            self.line += 1;
            if !text
                .map_err(|e| format!("line {}: {e}", self.line))?
                .trim()
                .is_empty()
            {
                return Ok(false);
            }
        }
        Ok(true)
    }
}

/// Reads an NTU RGB+D `.skeleton` file: one track per body and joint, stamped at [`FRAME_RATE_HZ`].
pub fn read(path: &Path) -> Result<Recording, SourceError> {
    let file = std::fs::File::open(path).map_err(|source| SourceError::Io {
        path: path.into(),
        source,
    })?;
    parse(std::io::BufReader::new(file)).map_err(|detail| SourceError::Corrupt {
        path: path.into(),
        detail,
    })
}

fn parse(reader: impl BufRead) -> Result<Recording, String> {
    let mut lines = Lines {
        inner: reader.lines(),
        line: 0,
    };
    let (_, frames) = lines.count("the frame count")?;
    let mut tracks = SkeletonTracks::new(&KINECT_V2, FRAME);
    let mut bodies_seen = 0u64;
    for frame in 0..frames {
        let stamp_ns = (frame as u64).saturating_mul(1_000_000_000) / FRAME_RATE_HZ;
        let (_, bodies) = lines.count(&format!("the body count of frame {}", frame + 1))?;
        for b in 0..bodies {
            let what = format!("body {} of frame {}", b + 1, frame + 1);
            let (line, info) = lines.next(&format!("the body info of {what}"))?;
            if info.len() != BODY_INFO_VALUES {
                return Err(format!(
                    "line {line}: body info of {what} has {} values, expected {BODY_INFO_VALUES}",
                    info.len()
                ));
            }
            let body_id = info[0].clone();
            let (line, joints) = lines.count(&format!("the joint count of {what}"))?;
            if joints != KINECT_V2.len() {
                return Err(format!("line {line}: {what} has {joints} joints; NTU RGB+D skeletons have the 25 Kinect v2 joints"));
            }
            for j in 0..joints {
                let joint = KINECT_V2.canonical(j).expect("joint count checked");
                let (line, v) = lines.next(&format!("joint {} of {what}", j + 1))?;
                if v.len() != JOINT_VALUES {
                    return Err(format!(
                        "line {line}: joint {} ({}) of {what} has {} values, expected {JOINT_VALUES} (x y z depthX depthY colorX colorY orientation W X Y Z trackingState)",
                        j + 1,
                        KINECT_V2.source_name(j).unwrap_or_default(),
                        v.len()
                    ));
                }
                let number = |k: usize| {
                    v[k].parse::<f64>().map_err(|_| {
                        format!("line {line}, value {}: `{}` is not a number", k + 1, v[k])
                    })
                };
                let position = Vector3::new(number(0)?, number(1)?, number(2)?);
                let state = &v[JOINT_VALUES - 1];
                let tracked = match state.as_str() {
                    "0" => false,
                    "1" | "2" => true,
                    _ => return Err(format!("line {line}, value {JOINT_VALUES}: tracking state `{state}` is not 0, 1 or 2")),
                };
                tracks.push(Some(&body_id), joint, stamp_ns, position, tracked);
            }
            bodies_seen += 1;
        }
    }
    if !lines.rest_is_blank()? {
        return Err(format!(
            "line {}: data after the {frames} frames the file announces",
            lines.line
        ));
    }
    let topics = BTreeMap::from([(
        "frames".to_string(),
        TopicInfo {
            type_name: format!("NTU RGB+D skeleton frames ({bodies_seen} body records)"),
            messages: frames as u64,
            joints: Vec::new(),
        },
    )]);
    Ok(tracks.finish(Format::NtuSkeleton, topics))
}
