//! Cutting smoothed tracking into motions: rest to rest by speed, or explicit time windows.
//!
//! Rest to rest, with hysteresis: a *motion* is a maximal run of samples at or above `rest_speed`
//! that somewhere reaches `move_speed` (runs that never do are tracking noise at rest). The motion is
//! extended by one sample on each side, so it starts and ends at a sample below `rest_speed`. A motion
//! that touches the start or end of its piece began or ended outside the tracked data and is dropped,
//! as is one shorter than `min_duration_s`.

use super::report::DropReason;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Speeds (position units per second) and the minimum duration of rest-to-rest segmentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RestThresholds {
    /// Below this the joint is at rest; a motion ends at the first sample below it.
    pub rest_speed: f64,
    /// A motion must reach this speed; must be at least `rest_speed`.
    pub move_speed: f64,
    /// Shorter motions are dropped as twitches, in seconds.
    pub min_duration_s: f64,
}

impl Default for RestThresholds {
    fn default() -> Self {
        Self {
            rest_speed: 0.05,
            move_speed: 0.2,
            min_duration_s: 0.3,
        }
    }
}

/// A motion found in a piece: its sample range, and why it is dropped, if it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The motion's samples in the piece.
    pub range: Range<usize>,
    /// Why it is dropped; `None` if it is kept.
    pub dropped: Option<DropReason>,
}

/// Rest-to-rest motions of a piece with the given sample times and velocities.
pub fn rest_to_rest(
    times_s: &[f64],
    velocities: &[Vector3<f64>],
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

/// An explicit `--segment` window in seconds since the recording's first sample, both ends included.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
}

impl Window {
    /// The index range of the samples of `times_s` inside the window.
    pub fn range(&self, times_s: &[f64]) -> Range<usize> {
        let a = times_s.partition_point(|&t| t < self.start_s);
        let b = times_s.partition_point(|&t| t <= self.end_s);
        a..b.max(a)
    }
}

impl fmt::Display for Window {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.start_s, self.end_s)
    }
}

impl FromStr for Window {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (a, b) = s
            .split_once(':')
            .ok_or_else(|| format!("expected T0:T1 in seconds (e.g. 2.5:4), got {s:?}"))?;
        let parse = |x: &str| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| format!("{x:?} is not a time in seconds >= 0"))
        };
        let w = Window {
            start_s: parse(a)?,
            end_s: parse(b)?,
        };
        if w.end_s <= w.start_s {
            return Err(format!("window {s:?} ends before it starts"));
        }
        Ok(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn windows_parse_and_select() {
        let w: Window = "0.15:0.4".parse().unwrap();
        assert_eq!(w.range(&[0.0, 0.1, 0.2, 0.3, 0.4, 0.5]), 2..5);
        assert_eq!(
            Window {
                start_s: 2.0,
                end_s: 3.0
            }
            .range(&[0.0, 1.0]),
            2..2
        );
        assert!("3:2".parse::<Window>().is_err());
        assert!("a:2".parse::<Window>().is_err());
        assert!("2".parse::<Window>().is_err());
    }
}
