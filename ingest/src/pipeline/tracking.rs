//! Tracking loss: splitting a track into [`Piece`]s of continuous, believable tracking.
//!
//! The exact rule, applied to samples in time order:
//! - a sample is *untracked* when the source marked it so, or its position is not finite, or — for
//!   skeleton trackers ([`Limits::zero_is_untracked`]) — it is exactly `(0, 0, 0)`, what Kinect trackers
//!   report for a lost joint (benchmarks such as LASA end exactly at the origin, so not for them);
//!   untracked samples are skipped;
//! - between two tracked samples more than `max_gap_s` apart the track is split (a gap); holes up to
//!   `max_gap_s` stay inside the piece — nothing is interpolated, the smoothing fit and the differences
//!   use the real, uneven stamps;
//! - a step faster than `max_speed` from the last accepted sample is a jump. If, within `max_gap_s` of
//!   the last accepted sample, a later sample is again reachable at that speed, the samples in between
//!   are a spike and are dropped (counted as outliers); otherwise the tracker has re-locked elsewhere
//!   and the track is split there.
//!
//! So no data is ever invented, and no piece bridges more than `max_gap_s` without a real sample.

use super::report::{seconds_since, Gap, GapCause};
use crate::TrackSample;
use nalgebra::SVector;
#[cfg(test)]
use nalgebra::Vector3;

/// A stretch of continuous tracking: strictly increasing stamps and finite positions (of `D`
/// coordinates: 3 for positions, [`formats::MAX_DIM`] for joint configurations).
#[derive(Debug, Clone, PartialEq)]
pub struct Piece<const D: usize = 3> {
    /// The episode of the track it came from.
    pub episode: usize,
    /// Sample stamps, nanoseconds.
    pub stamps_ns: Vec<u64>,
    /// Sample positions, one per stamp.
    pub positions: Vec<SVector<f64, D>>,
}

impl<const D: usize> Piece<D> {
    /// How many samples the piece has.
    pub fn samples(&self) -> usize {
        self.stamps_ns.len()
    }

    /// Seconds since `origin_ns` of every sample (differences of integer stamps stay exact).
    pub fn times_s(&self, origin_ns: u64) -> Vec<f64> {
        self.stamps_ns
            .iter()
            .map(|&t| seconds_since(origin_ns, t))
            .collect()
    }
}

/// Limits that tell tracking from tracking loss.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Fastest believable joint speed (units of the positions per second); `None` disables the check.
    pub max_speed: Option<f64>,
    /// Longest hole without a tracked sample that a piece may span.
    pub max_gap_s: f64,
    /// Treat an exact `(0, 0, 0)` as a lost joint.
    pub zero_is_untracked: bool,
}

/// The pieces of one track plus what was lost between them.
#[derive(Debug)]
pub struct Split<const D: usize = 3> {
    /// The stretches of continuous tracking, in time order.
    pub pieces: Vec<Piece<D>>,
    /// Where and why the track was cut between them.
    pub gaps: Vec<Gap>,
    /// Samples reported as not tracked (or NaN, or zero with `zero_is_untracked`).
    pub untracked: usize,
    /// Samples dropped as spikes (a jump that came back within `max_gap_s`).
    pub outliers: usize,
}

/// The position of a sample if it is tracked (see the module rule), else `None`.
pub fn tracked<const D: usize>(
    s: &TrackSample<SVector<f64, D>>,
    zero_is_untracked: bool,
) -> Option<SVector<f64, D>> {
    s.position.filter(|p| {
        p.iter().all(|c| c.is_finite()) && !(zero_is_untracked && p.iter().all(|&c| c == 0.0))
    })
}

/// Splits samples with strictly increasing stamps (see [`super::stamps::validate`]).
pub fn split<const D: usize>(
    samples: &[TrackSample<SVector<f64, D>>],
    episode: usize,
    limits: &Limits,
    origin_ns: u64,
) -> Split<D> {
    // (index in `samples`, stamp, position) of every tracked sample. Sized at once: growing a vector
    // of a long track by doubling touches fresh memory at every step.
    let mut points: Vec<(usize, u64, SVector<f64, D>)> = Vec::with_capacity(samples.len());
    points.extend(
        (samples.iter().enumerate())
            .filter_map(|(i, s)| tracked(s, limits.zero_is_untracked).map(|p| (i, s.stamp_ns, p))),
    );
    let mut out = Split {
        pieces: Vec::new(),
        gaps: Vec::new(),
        untracked: samples.len() - points.len(),
        outliers: 0,
    };
    let dt = |a: u64, b: u64| (b - a) as f64 * 1e-9;
    let too_fast = |from: &(usize, u64, SVector<f64, D>), to: &(usize, u64, SVector<f64, D>)| {
        limits
            .max_speed
            .is_some_and(|m| (to.2 - from.2).norm() / dt(from.1, to.1) > m)
    };
    let mut current = Piece {
        episode,
        stamps_ns: Vec::new(),
        positions: Vec::new(),
    };
    let mut last: Option<(usize, u64, SVector<f64, D>)> = None;
    let mut i = 0;
    while i < points.len() {
        let p = points[i];
        if let Some(l) = last {
            let cause = if dt(l.1, p.1) > limits.max_gap_s {
                Some(GapCause::TimeGap {
                    untracked_samples: p.0 - l.0 - 1,
                })
            } else if too_fast(&l, &p) {
                let back = points[i + 1..]
                    .iter()
                    .take_while(|q| dt(l.1, q.1) <= limits.max_gap_s)
                    .position(|q| !too_fast(&l, q));
                match back {
                    Some(k) => {
                        out.outliers += k + 1;
                        i += k + 1;
                        continue;
                    }
                    None => Some(GapCause::Jump {
                        speed: (p.2 - l.2).norm() / dt(l.1, p.1),
                    }),
                }
            } else {
                None
            };
            if let Some(cause) = cause {
                out.gaps.push(Gap {
                    episode,
                    start_s: seconds_since(origin_ns, l.1),
                    end_s: seconds_since(origin_ns, p.1),
                    cause,
                });
                out.pieces.push(std::mem::replace(
                    &mut current,
                    Piece {
                        episode,
                        stamps_ns: Vec::new(),
                        positions: Vec::new(),
                    },
                ));
            }
        }
        current.stamps_ns.push(p.1);
        current.positions.push(p.2);
        last = Some(p);
        i += 1;
    }
    if !current.stamps_ns.is_empty() {
        out.pieces.push(current);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: u64 = 33_333_333;
    const LIMITS: Limits = Limits {
        max_speed: Some(5.0),
        max_gap_s: 0.1,
        zero_is_untracked: true,
    };

    fn walk(n: usize) -> Vec<TrackSample> {
        (0..n)
            .map(|i| TrackSample {
                stamp_ns: i as u64 * DT,
                position: Some(Vector3::new(0.01 * i as f64, 0.2, 1.5)),
            })
            .collect()
    }

    #[test]
    fn short_holes_stay_long_gaps_split() {
        let mut s = walk(30);
        s[5].position = None; // one lost frame: bridged (66 ms hole)
        s[6].position = Some(Vector3::zeros()); // two frames: 100 ms hole, still bridged
        for x in &mut s[15..19] {
            x.position = Some(Vector3::new(f64::NAN, 0.0, 0.0)); // four frames: 166 ms, split
        }
        let split = split(&s, 0, &LIMITS, 0);
        assert_eq!(split.pieces.len(), 2);
        assert_eq!(split.pieces[0].samples(), 13);
        assert_eq!(split.pieces[1].samples(), 11);
        assert_eq!(split.untracked, 6);
        assert_eq!(split.gaps.len(), 1);
        assert_eq!(
            split.gaps[0].cause,
            GapCause::TimeGap {
                untracked_samples: 4
            }
        );
        assert!((split.gaps[0].start_s - 14.0 * DT as f64 * 1e-9).abs() < 1e-12);
    }

    #[test]
    fn a_spike_is_dropped_a_relock_splits() {
        let mut s = walk(30);
        s[10].position = Some(Vector3::new(1.0, 1.0, 1.0)); // one-frame spike, comes back
        let spiked = split(&s, 0, &LIMITS, 0);
        assert_eq!((spiked.pieces.len(), spiked.outliers), (1, 1));
        assert_eq!(spiked.pieces[0].samples(), 29);
        assert!(!spiked.pieces[0].stamps_ns.contains(&(10 * DT)));

        for x in &mut s[20..] {
            x.position = Some(x.position.unwrap() + Vector3::new(0.0, 0.5, 0.0));
            // tracker re-locks 0.5 m away
        }
        let relocked = split(&s, 0, &LIMITS, 0);
        assert_eq!(relocked.pieces.len(), 2);
        assert_eq!(relocked.pieces[1].samples(), 10);
        assert!(matches!(relocked.gaps[0].cause, GapCause::Jump { speed } if speed > 5.0));

        let unlimited = split(
            &s,
            0,
            &Limits {
                max_speed: None,
                ..LIMITS
            },
            0,
        );
        assert_eq!((unlimited.pieces.len(), unlimited.outliers), (1, 0));
    }

    #[test]
    fn zero_is_a_position_when_so_configured() {
        let mut s = walk(10);
        s[4].position = Some(Vector3::zeros());
        assert_eq!(split(&s, 0, &LIMITS, 0).untracked, 1);
        let planar = Limits {
            max_speed: None,
            zero_is_untracked: false,
            ..LIMITS
        };
        assert_eq!(split(&s, 0, &planar, 0).untracked, 0);
    }

    #[test]
    fn nothing_tracked_gives_no_pieces() {
        let s: Vec<_> = walk(5)
            .into_iter()
            .map(|x| TrackSample {
                position: None,
                ..x
            })
            .collect();
        let split = split(&s, 0, &LIMITS, 0);
        assert!(split.pieces.is_empty());
        assert_eq!(split.untracked, 5);
    }
}
