//! The `/cdsp/learn/progress` channel of model.mcap: one `cdsp_msgs/msg/TrainingProgress` message per
//! [`ProgressRecord`] (a ROS 2 message, so that rosbag2 readers decode the whole file), its log time the
//! record's position (progress has no wall-clock time; the bytes stay deterministic).

use crate::file::ModelError;
use crate::settings::ProgressRecord;
use contract::msgs::cdsp::TrainingProgress;
use contract::{topics, McapFile, Ros2McapWriter, WriterError};
use std::io::{Seek, Write};

/// The schema name of the channel in models written before it was a ROS message (JSON records).
const JSON_SCHEMA: &str = "cdsp/TrainingProgress";

fn message(r: &ProgressRecord) -> TrainingProgress {
    // Every field named, so that a field added to the record cannot be left out of the message silently.
    let ProgressRecord {
        phase,
        iteration,
        objective,
        data_error,
        constraint_margin,
        step_size,
        trust_radius,
        accepted,
    } = r;
    TrainingProgress {
        phase: phase.to_string(),
        iteration: u32::try_from(*iteration).unwrap_or(u32::MAX),
        objective: *objective,
        data_error: *data_error,
        constraint_margin: constraint_margin.unwrap_or(f64::NAN),
        step_size: *step_size,
        trust_radius: trust_radius.unwrap_or(f64::NAN),
        accepted: *accepted,
    }
}

fn record(m: TrainingProgress) -> Result<ProgressRecord, String> {
    let present = |x: f64| (!x.is_nan()).then_some(x);
    Ok(ProgressRecord {
        phase: m.phase.parse()?,
        iteration: m.iteration as usize,
        objective: m.objective,
        data_error: m.data_error,
        constraint_margin: present(m.constraint_margin),
        step_size: m.step_size,
        trust_radius: present(m.trust_radius),
        accepted: m.accepted,
    })
}

/// Writes the records in order.
pub fn write<W: Write + Seek>(
    w: &mut Ros2McapWriter<W>,
    progress: &[ProgressRecord],
) -> Result<(), WriterError> {
    for (k, r) in progress.iter().enumerate() {
        w.write(topics::TRAINING_PROGRESS, k as u64, &message(r))?;
    }
    Ok(())
}

/// The records of a model file, in order (also from models whose channel still holds JSON).
pub fn read(file: &McapFile) -> Result<Vec<ProgressRecord>, ModelError> {
    let json = file
        .topics()
        .get(topics::TRAINING_PROGRESS)
        .is_some_and(|schema| schema == JSON_SCHEMA);
    let mut records = Vec::new();
    let mut bad_json = None;
    let mut bad_phase = None;
    file.for_each_message(|topic, _, data| {
        if topic != topics::TRAINING_PROGRESS {
            return Ok(());
        }
        if !json {
            match record(file.decode::<TrainingProgress>(topic, data)?) {
                Ok(r) => records.push(r),
                Err(e) => {
                    bad_phase.get_or_insert(e);
                }
            }
        } else {
            match serde_json::from_slice(data) {
                Ok(r) => records.push(r),
                Err(e) => {
                    bad_json.get_or_insert(e);
                }
            }
        }
        Ok(())
    })?;
    if let Some(detail) = bad_phase {
        return Err(ModelError::Progress {
            path: file.path().into(),
            detail,
        });
    }
    match bad_json {
        None => Ok(records),
        Some(e) => Err(ModelError::Json {
            path: file.path().into(),
            name: topics::TRAINING_PROGRESS.into(),
            detail: e.to_string(),
        }),
    }
}
