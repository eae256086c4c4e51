//! The training curves: objective, data error and certificate margin per progress record.

use model::settings::ProgressRecord;
use re_sdk::{log::TimeColumn, RecordingStream, RecordingStreamResult};
use re_sdk_types::archetypes::{Scalars, SeriesLines};
use viewer_blueprints::entities::{self, timelines};

/// One row per progress record; the `iteration` timeline counts records (phases restart their own
/// iteration numbers, the record says which phase it belongs to). Margins exist only for
/// certified iterates, so that series has gaps.
pub fn log_progress(
    rec: &RecordingStream,
    progress: &[ProgressRecord],
) -> RecordingStreamResult<()> {
    if progress.is_empty() {
        return Ok(());
    }
    let all = TimeColumn::new_sequence(timelines::ITERATION, 0..progress.len() as i64);
    rec.send_columns(
        entities::OBJECTIVE,
        [all.clone()],
        Scalars::new(progress.iter().map(|p| p.objective)).columns_of_unit_batches()?,
    )?;
    rec.send_columns(
        entities::DATA_ERROR,
        [all],
        Scalars::new(progress.iter().map(|p| p.data_error)).columns_of_unit_batches()?,
    )?;
    let margins: Vec<(i64, f64)> = progress
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.constraint_margin.map(|m| (i as i64, m)))
        .collect();
    if !margins.is_empty() {
        rec.send_columns(
            entities::MARGIN,
            [TimeColumn::new_sequence(
                timelines::ITERATION,
                margins.iter().map(|m| m.0),
            )],
            Scalars::new(margins.iter().map(|m| m.1)).columns_of_unit_batches()?,
        )?;
    }
    for (path, name) in [
        (entities::OBJECTIVE, "objective"),
        (entities::DATA_ERROR, "velocity RMSE (scaled, 1/s)"),
        (entities::MARGIN, "certificate margin (< 0: certified)"),
    ] {
        rec.log_static(path, &SeriesLines::new().with_names([name]))?;
    }
    Ok(())
}
