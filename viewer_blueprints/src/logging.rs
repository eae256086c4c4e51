//! Small pieces every stage's logging shares: the world frame, colours, f64 → f32 points.

use crate::entities;
use rerun::{RecordingStream, RecordingStreamResult};

/// Declares the world right-handed with z up (cdsp's convention, also ROS's), so the 3-D views
/// orient themselves correctly.
pub fn log_world_frame(rec: &RecordingStream) -> RecordingStreamResult<()> {
    rec.log_static(entities::WORLD, &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
}

/// A fixed, distinguishable colour for item `k` (the Tableau 10 palette, cycled), so that
/// demonstration 3 has the same colour in every view and every run.
pub fn color(k: usize) -> rerun::Color {
    const TABLEAU10: [u32; 10] = [
        0x4e79a7ff, 0xf28e2bff, 0xe15759ff, 0x76b7b2ff, 0x59a14fff, 0xedc948ff, 0xb07aa1ff,
        0xff9da7ff, 0x9c755fff, 0xbab0acff,
    ];
    rerun::Color::from_u32(TABLEAU10[k % TABLEAU10.len()])
}

/// Rerun stores positions as f32; cdsp computes in f64.
pub fn f32x3(p: &[f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}
