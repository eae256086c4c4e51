//! [`Demonstration`]: one reaching motion, as time-stamped states and their velocities.

use crate::point::Point;
use serde::{Deserialize, Serialize};

/// One demonstrated motion: strictly increasing stamps, states (positions in metres, or the source's units for
/// 2-D benchmarks such as LASA, or joint positions in the units of the file's
/// [`StateSpace`](crate::space::StateSpace)) and finite-difference velocities at the same stamps.
///
/// Every [`Point`] keeps zeros beyond `dim` (2-D data keeps `z == 0`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// The frame the positions are expressed in (e.g. `openni_depth_frame`).
    pub frame_id: String,
    /// Number of meaningful coordinates: 2 (planar benchmarks), 3 (positions) or up to
    /// [`MAX_DIM`](crate::MAX_DIM) (joint configurations).
    pub dim: usize,
    /// Sample times in nanoseconds (ROS time of the source, or since its start when it has none).
    pub stamps_ns: Vec<u64>,
    /// Position at each stamp.
    pub positions: Vec<Point>,
    /// Velocity at each stamp, in position units per second.
    pub velocities: Vec<Point>,
}

impl Demonstration {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.stamps_ns.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.stamps_ns.is_empty()
    }

    /// Sample times in seconds since this demonstration's first sample.
    pub fn times_s(&self) -> Vec<f64> {
        let t0 = self.stamps_ns.first().copied().unwrap_or(0);
        self.stamps_ns
            .iter()
            .map(|&t| (t - t0) as f64 * 1e-9)
            .collect()
    }

    /// Time from the first to the last sample, in seconds (0 when empty).
    pub fn duration_s(&self) -> f64 {
        match (self.stamps_ns.first(), self.stamps_ns.last()) {
            (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
            _ => 0.0,
        }
    }

    /// Mean sampling period in seconds (0 for fewer than two samples).
    pub fn mean_period_s(&self) -> f64 {
        if self.len() < 2 {
            0.0
        } else {
            self.duration_s() / (self.len() - 1) as f64
        }
    }

    /// The first position, `None` when empty.
    pub fn start(&self) -> Option<Point> {
        self.positions.first().copied()
    }

    /// The last position (where the motion ends), `None` when empty.
    pub fn end(&self) -> Option<Point> {
        self.positions.last().copied()
    }

    /// The meaningful coordinates of sample `i` (its first `dim` numbers).
    pub fn coords(&self, i: usize) -> &[f64] {
        &self.positions[i].as_slice()[..self.dim]
    }
}
