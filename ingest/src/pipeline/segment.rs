//! Cutting smoothed tracking into motions: rest to rest by speed, or explicit time windows.
//!
//! Rest to rest, with hysteresis: a *motion* is a maximal run of samples at or above `rest_speed`
//! that somewhere reaches `move_speed` (runs that never do are tracking noise at rest). The motion is
//! extended by one sample on each side, so it starts and ends at a sample below `rest_speed`. A motion
//! that touches the start or end of its piece began or ended outside the tracked data and is dropped,
//! as is one shorter than `min_duration_s`.

use super::report::DropReason;
pub use formats::ingest_record::settings::{RestThresholds, Window};
use nalgebra::SVector;
use std::ops::Range;

/// A motion found in a piece: its sample range, and why it is dropped, if it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The motion's samples in the piece.
    pub range: Range<usize>,
    /// Why it is dropped; `None` if it is kept.
    pub dropped: Option<DropReason>,
}

/// Rest-to-rest motions of a piece with the given sample times and velocities.
pub fn rest_to_rest<const D: usize>(
    times_s: &[f64],
    velocities: &[SVector<f64, D>],
    th: &RestThresholds,
) -> Vec<Motion> {
    let n = velocities.len();
    let speed: Vec<f64> = velocities.iter().map(|v| v.norm()).collect();
    let mut motions = Vec::new();
    let mut i = 0;
    while i < n {
        if speed[i] < th.rest_speed {
            i += 1;
            continue;
        }
        let a = i;
        while i < n && speed[i] >= th.rest_speed {
            i += 1;
        }
        let b = i - 1; // last moving sample
        if speed[a..=b].iter().all(|&s| s < th.move_speed) {
            continue;
        }
        let range = a.saturating_sub(1)..(b + 2).min(n);
        let dropped = if a == 0 {
            Some(DropReason::StartsInMotion)
        } else if b == n - 1 {
            Some(DropReason::EndsInMotion)
        } else if times_s[range.end - 1] - times_s[range.start] < th.min_duration_s {
            Some(DropReason::TooBrief {
                min_duration_s: th.min_duration_s,
            })
        } else {
            None
        };
        motions.push(Motion { range, dropped });
    }
    motions
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// Speed profile: rest, a reach, rest, a twitch that stays below move_speed, rest, motion cut at the end.
    fn velocities() -> (Vec<f64>, Vec<Vector3<f64>>) {
        let speeds = [
            0.0, 0.01, 0.1, 0.5, 0.8, 0.5, 0.1, 0.02, 0.0, 0.06, 0.1, 0.03, 0.0, 0.3, 0.6,
        ];
        let times = (0..speeds.len()).map(|i| i as f64 * 0.1).collect();
        (
            times,
            speeds.iter().map(|&s| Vector3::new(0.0, s, 0.0)).collect(),
        )
    }

    #[test]
    fn hysteresis_and_edges() {
        let (t, v) = velocities();
        let motions = rest_to_rest(&t, &v, &RestThresholds::default());
        assert_eq!(
            motions,
            vec![
                Motion {
                    range: 1..8,
                    dropped: None
                },
                Motion {
                    range: 12..15,
                    dropped: Some(DropReason::EndsInMotion)
                },
            ]
        );
        let strict = RestThresholds {
            min_duration_s: 0.7,
            ..RestThresholds::default()
        };
        assert_eq!(
            rest_to_rest(&t, &v, &strict)[0].dropped,
            Some(DropReason::TooBrief {
                min_duration_s: 0.7
            })
        );
        let moving_at_start: Vec<_> = v[3..].to_vec();
        assert_eq!(
            rest_to_rest(&t[3..], &moving_at_start, &RestThresholds::default())[0].dropped,
            Some(DropReason::StartsInMotion)
        );
    }
}
