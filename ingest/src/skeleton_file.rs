//! The raw skeleton beside the demonstrations in `demos.mcap` (`docs/contract.md`, `/tf`).

use crate::recording::Track;
use contract::msgs::{Header, TfMessage, TransformStamped};
use contract::{topics, Ros2McapWriter, WriterError};
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// Writes the raw (unsmoothed) skeleton the demonstrations were cut from on `/tf`, so that a viewer shows
/// the person beside them: one `TFMessage` per source stamp with every joint tracked at that stamp, parent
/// the track's frame, child `<joint>_<user>` (or `<joint>` without users), identity rotation (sources give
/// positions only). Untracked samples are left out, as a tracker would not publish them.
pub fn write_skeleton<W: Write + Seek>(
    writer: &mut Ros2McapWriter<W>,
    tracks: &[&Track],
) -> Result<(), WriterError> {
    let mut by_stamp: BTreeMap<u64, Vec<TransformStamped>> = BTreeMap::new();
    for track in tracks {
        let child = match &track.user {
            Some(u) => format!("{}_{u}", track.joint),
            None => track.joint.clone(),
        };
        for s in &track.samples {
            if let Some(p) = s.position.filter(|p| p.iter().all(|c| c.is_finite())) {
                by_stamp
                    .entry(s.stamp_ns)
                    .or_default()
                    .push(TransformStamped {
                        header: Header::new(s.stamp_ns, &track.frame_id),
                        child_frame_id: child.clone(),
                        translation: [p.x, p.y, p.z],
                        rotation: [0.0, 0.0, 0.0, 1.0],
                    });
            }
        }
    }
    writer.declare::<TfMessage>(topics::TF)?;
    for (t, transforms) in by_stamp {
        writer.write(topics::TF, t, &TfMessage { transforms })?;
    }
    Ok(())
}
