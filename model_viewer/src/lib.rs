//! A learned model in Rerun, as `cdsp-learn --rrd` logs a fit and the viewer's importer (`rerun model.mcap`)
//! shows a model file: the training curves per progress record on the `iteration` timeline ([`progress`]),
//! the demonstrations, the vector field as arrows on a grid around them and the goal ([`field`]), and the
//! certificate as `Model::verify` finds it ([`certificate`]). It depends on `cdsp-model`, not on the fitting:
//! drawing a model links no solver. Entity paths come from `viewer_blueprints::entities`, the layout that
//! shows them is `viewer_blueprints::Layout::Learn`.

pub mod certificate;
pub mod field;
pub mod progress;

pub use certificate::log_certificate;
pub use field::{log_field, Velocity, FIELD_GRID_2D, FIELD_GRID_3D};
pub use progress::log_progress;

use formats::Demonstration;
use model::settings::ProgressRecord;
use model::Model;
use re_sdk::{RecordingStream, RecordingStreamResult};
use viewer_blueprints::logging::{log_demonstrations, log_world_frame};

/// Everything about one fit: training curves, demonstrations, the field and its certificate.
pub fn log_model(
    rec: &RecordingStream,
    model: &Model,
    demos: &[Demonstration],
    progress: &[ProgressRecord],
) -> RecordingStreamResult<()> {
    log_world_frame(rec)?;
    log_progress(rec, progress)?;
    let origin = demos
        .iter()
        .filter_map(|d| d.stamps_ns.first())
        .copied()
        .min()
        .unwrap_or(0);
    log_demonstrations(rec, demos, origin)?;
    log_field(
        rec,
        model.dim(),
        model.goal(),
        &|x, out| model.velocity(x, model.goal(), out),
        demos,
    )?;
    log_certificate(
        rec,
        &model.net,
        model.certificate.as_ref().map(|_| model.verify()),
    )
}
