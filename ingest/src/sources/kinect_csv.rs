//! Kinect for Windows v2 skeleton exports as CSV: one row per (frame, body), a header naming the columns.
//!
//! Accepted layout (documented in `docs/formats.md`), columns in any order, names case-insensitive:
//! - exactly one time column: `timestamp`/`time`/`t`/`time_s` (seconds), `time_usec`/`timestamp_usec`/
//!   `time_us` (microseconds) or `time_ns`/`timestamp_ns` (nanoseconds);
//! - optionally one body column: `body`, `body_id`, `user`, `user_id`, `tracking_id` or `skeleton`;
//! - per joint `<Joint>_X`, `<Joint>_Y`, `<Joint>_Z` (metres, Kinect camera space) and optionally
//!   `<Joint>_State` (0/1/2 or `NotTracked`/`Inferred`/`Tracked`), with `_` or `.` before the suffix and
//!   `<Joint>` a Kinect v2 name (`HandRight`) or a canonical one (`right_hand`);
//! - other columns are ignored (also `<Name>_X` where `<Name>` is no joint, with a warning); lines
//!   starting with `#` are comments.
//!
//! Empty X/Y/Z cells, tracking state 0, an all-zero or non-finite (`NaN`) position give an untracked sample.

use super::joints::{self, SkeletonTracks, KINECT_V2};
use super::SourceError;
use crate::recording::{Format, Recording, TopicInfo};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::path::Path;

/// Kinect v2 camera space: origin at the depth sensor, x to the sensor's left, y up, z out of the sensor.
pub const FRAME: &str = "kinect_v2_camera";

/// How the time column counts.
#[derive(Debug, Clone, Copy)]
enum TimeUnit {
    Seconds,
    Micros,
    Nanos,
}

const TIME_COLUMNS: &[(&str, TimeUnit)] = &[
    ("timestamp", TimeUnit::Seconds),
    ("time", TimeUnit::Seconds),
    ("t", TimeUnit::Seconds),
    ("time_s", TimeUnit::Seconds),
    ("timestamp_s", TimeUnit::Seconds),
    ("time_usec", TimeUnit::Micros),
    ("timestamp_usec", TimeUnit::Micros),
    ("time_us", TimeUnit::Micros),
    ("time_ns", TimeUnit::Nanos),
    ("timestamp_ns", TimeUnit::Nanos),
];
const BODY_COLUMNS: &[&str] = &[
    "body",
    "body_id",
    "user",
    "user_id",
    "tracking_id",
    "skeleton",
];

/// Column indices of one joint.
struct JointColumns {
    joint: &'static str,
    xyz: [Option<usize>; 3],
    state: Option<usize>,
}

/// What the header says about the columns.
struct Layout {
    time: (usize, TimeUnit),
    body: Option<usize>,
    joints: Vec<JointColumns>,
}

/// Reads a Kinect v2 skeleton CSV export: one track per body and joint, in [`FRAME`].
pub fn read(path: &Path) -> Result<Recording, SourceError> {
    let corrupt = |detail: String| SourceError::Corrupt {
        path: path.into(),
        detail,
    };
    let file = std::fs::File::open(path).map_err(|source| SourceError::Io {
        path: path.into(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(std::io::BufReader::new(file));
    let headers = reader
        .headers()
        .map_err(|e| corrupt(format!("CSV header: {e}")))?
        .clone();
    let layout = layout(&headers).map_err(corrupt)?;
    let name = |c: usize| headers.get(c).unwrap_or_default().to_string();

    let mut tracks = SkeletonTracks::new(&KINECT_V2, FRAME);
    let mut rows = 0u64;
    for record in reader.records() {
        let record = record.map_err(|e| corrupt(format!("CSV: {e}")))?;
        let line = record.position().map_or(0, |p| p.line());
        let at = |c: usize, problem: String| {
            corrupt(format!(
                "line {line}, column {} (`{}`): {problem}",
                c + 1,
                name(c)
            ))
        };
        let cell = |c: usize| record.get(c).unwrap_or_default();

        let (tc, unit) = layout.time;
        let stamp_ns = parse_time(cell(tc), unit).map_err(|p| at(tc, p))?;
        let body = match layout.body {
            Some(bc) if cell(bc).is_empty() => return Err(at(bc, "empty body id".into())),
            Some(bc) => Some(cell(bc)),
            None => None,
        };
        for j in &layout.joints {
            let cells = j
                .xyz
                .map(|c| c.map(|c| (c, cell(c))).expect("layout checked all three"));
            let empty = cells.iter().filter(|(_, s)| s.is_empty()).count();
            let tracked = match j.state {
                Some(sc) => parse_state(cell(sc)).map_err(|p| at(sc, p))?,
                None => true,
            };
            let position = match empty {
                3 => None,
                0 => {
                    let mut v = [0.0; 3];
                    for (k, &(c, s)) in cells.iter().enumerate() {
                        v[k] = s
                            .parse::<f64>()
                            .map_err(|_| at(c, format!("`{s}` is not a number")))?;
                    }
                    Some(Vector3::from(v))
                }
                _ => {
                    let (c, _) = cells
                        .iter()
                        .find(|(_, s)| s.is_empty())
                        .expect("one is empty");
                    return Err(at(
                        *c,
                        format!("empty while other coordinates of {} are given", j.joint),
                    ));
                }
            };
            tracks.push(
                body,
                j.joint,
                stamp_ns,
                position.unwrap_or_else(Vector3::zeros),
                tracked && position.is_some(),
            );
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(corrupt("no data rows after the header".into()));
    }
    let topics = BTreeMap::from([(
        "rows".to_string(),
        TopicInfo {
            type_name: format!("Kinect v2 CSV, {} joints", layout.joints.len()),
            messages: rows,
            joints: Vec::new(),
        },
    )]);
    Ok(tracks.finish(Format::KinectV2Csv, topics))
}

/// Every column the header names, before checking that they make one layout.
struct Found {
    time: Vec<(usize, TimeUnit)>,
    body: Vec<usize>,
    joints: Vec<JointColumns>,
}

/// The layout the header describes: exactly one time column, at most one body column, and X, Y, Z for
/// every joint named.
fn layout(headers: &csv::StringRecord) -> Result<Layout, String> {
    let columns = || {
        headers
            .iter()
            .map(|h| format!("`{h}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let Found { time, body, joints } = find_columns(headers)?;
    let time = match time.as_slice() {
        [t] => *t,
        [] => {
            let names: Vec<&str> = TIME_COLUMNS.iter().map(|(n, _)| *n).collect();
            return Err(format!(
                "no time column (one of {}); columns: {}",
                names.join(", "),
                columns()
            ));
        }
        _ => {
            return Err(format!(
                "{} time columns; keep one. Columns: {}",
                time.len(),
                columns()
            ))
        }
    };
    if body.len() > 1 {
        return Err(format!(
            "{} body columns; keep one. Columns: {}",
            body.len(),
            columns()
        ));
    }
    if joints.is_empty() {
        let known: Vec<&str> = KINECT_V2.source_names().collect();
        return Err(format!(
            "no joint columns (`<Joint>_X`, `<Joint>_Y`, `<Joint>_Z` with a Kinect v2 joint name: {}); columns: {}",
            known.join(", "),
            columns()
        ));
    }
    for j in &joints {
        let missing: Vec<&str> = ["X", "Y", "Z"]
            .iter()
            .zip(j.xyz)
            .filter(|(_, c)| c.is_none())
            .map(|(a, _)| *a)
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "joint {} has no {} column(s); columns: {}",
                j.joint,
                missing.join("/"),
                columns()
            ));
        }
    }
    Ok(Layout {
        time,
        body: body.first().copied(),
        joints,
    })
}

/// Sorts the columns into time, body and joint coordinates (`<Joint>_X`/`_Y`/`_Z`/`_State`, or with a
/// dot); other columns are ignored. Only a coordinate given twice is an error here.
fn find_columns(headers: &csv::StringRecord) -> Result<Found, String> {
    let mut found = Found {
        time: Vec::new(),
        body: Vec::new(),
        joints: Vec::new(),
    };
    for (c, header) in headers.iter().enumerate() {
        let lower = header.to_ascii_lowercase();
        if let Some(&(_, unit)) = TIME_COLUMNS.iter().find(|(n, _)| *n == lower) {
            found.time.push((c, unit));
            continue;
        }
        if BODY_COLUMNS.contains(&lower.as_str()) {
            found.body.push(c);
            continue;
        }
        let Some(split) = lower.rfind(['_', '.']) else {
            continue;
        };
        let slot = match &lower[split + 1..] {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            "state" => None,
            _ => continue,
        };
        let base = &header[..split];
        let Some(joint) = joints::canonical_name(base) else {
            // Exports carry other per-axis values too (body lean, floor plane): not a joint, not an error.
            tracing::warn!(
                "column {} (`{header}`): `{base}` is not a Kinect v2 joint; column ignored",
                c + 1
            );
            continue;
        };
        add_joint_column(&mut found.joints, joint, slot, c).map_err(|()| {
            format!(
                "column {} (`{header}`): a second column for the same coordinate of {joint}",
                c + 1
            )
        })?;
    }
    Ok(found)
}

/// Column `c` as coordinate `slot` (0-2; `None`: the tracking state) of `joint`; `Err` if that
/// coordinate already has a column.
fn add_joint_column(
    joints: &mut Vec<JointColumns>,
    joint: &'static str,
    slot: Option<usize>,
    c: usize,
) -> Result<(), ()> {
    let i = match joints.iter().position(|j| j.joint == joint) {
        Some(i) => i,
        None => {
            joints.push(JointColumns {
                joint,
                xyz: [None; 3],
                state: None,
            });
            joints.len() - 1
        }
    };
    let target = match slot {
        Some(k) => &mut joints[i].xyz[k],
        None => &mut joints[i].state,
    };
    if target.is_some() {
        return Err(());
    }
    *target = Some(c);
    Ok(())
}

fn parse_time(s: &str, unit: TimeUnit) -> Result<u64, String> {
    let bad = || {
        format!(
            "`{s}` is not a time ({})",
            match unit {
                TimeUnit::Seconds => "seconds >= 0",
                TimeUnit::Micros => "whole microseconds >= 0",
                TimeUnit::Nanos => "whole nanoseconds >= 0",
            }
        )
    };
    match unit {
        TimeUnit::Seconds => {
            let t: f64 = s.parse().map_err(|_| bad())?;
            if !(t.is_finite() && t >= 0.0 && t * 1e9 < u64::MAX as f64) {
                return Err(bad());
            }
            Ok((t * 1e9).round() as u64)
        }
        TimeUnit::Micros => s
            .parse::<u64>()
            .ok()
            .and_then(|us| us.checked_mul(1000))
            .ok_or_else(bad),
        TimeUnit::Nanos => s.parse::<u64>().map_err(|_| bad()),
    }
}

/// Kinect v2 `TrackingState`: 0 not tracked, 1 inferred, 2 tracked. Returns whether the joint counts.
fn parse_state(s: &str) -> Result<bool, String> {
    match s.to_ascii_lowercase().as_str() {
        "" | "1" | "2" | "inferred" | "tracked" => Ok(true),
        "0" | "nottracked" | "not_tracked" => Ok(false),
        _ => Err(format!(
            "`{s}` is not a tracking state (0/1/2 or NotTracked/Inferred/Tracked)"
        )),
    }
}
