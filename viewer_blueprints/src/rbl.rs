//! Blueprint files (`.rbl`): a layout's blueprint store on its own, which the viewer applies to
//! recordings of the same application (`rerun run.rrd viewer_blueprints/replay.rbl`).

use crate::layouts::Layout;
use crate::viewer::{RrdFileSink, ViewerError};
use re_sdk::blueprint::BlueprintActivation;
use re_sdk::log::LogMsg;
use std::path::Path;

/// Writes `layout` as an `.rbl` file at `path` (atomically).
///
/// The bytes differ between runs even though the application id is fixed: Rerun's blueprint API
/// draws random view, container and blueprint-store ids, and row ids carry the time they were made.
/// What a layout *means* is compared instead (see the `blueprint_files` test).
pub fn write_rbl(layout: Layout, path: &Path) -> Result<(), ViewerError> {
    // The blueprint store's messages and its activation command, without any recording.
    let (messages, command) = layout.messages(BlueprintActivation {
        make_active: true,
        make_default: true,
    })?;
    let sink = RrdFileSink::create(path, &[])?;
    for msg in &messages {
        sink.append(msg);
    }
    sink.append(&LogMsg::BlueprintActivationCommand(command));
    sink.finish()
}
