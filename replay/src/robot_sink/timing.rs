//! Slowing motions down to the joints' speed limits.
//!
//! A generated path may ask a joint to move faster than the URDF allows (the learned model knows nothing about
//! the arm). The honest fix a robot controller would also make is to execute the same path more slowly: each
//! motion whose fastest joint needs `k > 1` times its limit is stretched in time by `k` (divided by
//! [`SLOWED_PEAK_SHARE`], see there). The robot's clock is then a monotone piecewise-linear [`TimeWarp`] of the
//! task's clock: slope `k` over a slowed motion, 1 elsewhere (dwells, the approach), so the motions keep their
//! order and the pauses between them, and everything after a slowed motion moves later by the time it gained.
//! Where motions of the two arms overlap, the slope there is the larger of their factors (both stay within
//! their limits).

/// A slowed motion peaks at this share of its fastest joint's limit rather than exactly at it, so that
/// rounding the stamps to whole nanoseconds cannot push a step over the limit.
pub const SLOWED_PEAK_SHARE: f64 = 0.999;

/// Whether motions are slowed to the joint speed limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// Stretch every motion that would exceed a speed limit (the default).
    WithinLimits,
    /// Publish the rollouts' own time stamps, even where a joint exceeds its limit (reported).
    AsGenerated,
}

/// A monotone piecewise-linear map of a clock (nanoseconds, as `f64`).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeWarp {
    /// Breakpoints of the original clock, increasing, with the slope from each one to the next (the last
    /// slope continues for ever; before the first breakpoint the slope is 1).
    knots: Vec<(f64, f64)>,
    /// The warped value at each breakpoint.
    at: Vec<f64>,
}

impl TimeWarp {
    /// A warp with slope `factor` over each interval `[start, end]` (the largest factor where intervals
    /// overlap) and 1 elsewhere. Intervals with a factor of at most 1 or no length change nothing.
    pub fn stretching(intervals: &[(f64, f64, f64)]) -> Self {
        let mut points: Vec<f64> = intervals
            .iter()
            .filter(|(a, b, k)| *k > 1.0 && b > a)
            .flat_map(|(a, b, _)| [*a, *b])
            .collect();
        points.sort_by(f64::total_cmp);
        points.dedup();
        let knots: Vec<(f64, f64)> = points
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let slope = points.get(i + 1).map_or(1.0, |&next| {
                    intervals
                        .iter()
                        .filter(|(a, b, _)| *a <= p && next <= *b)
                        .map(|(_, _, k)| *k)
                        .fold(1.0, f64::max)
                });
                (p, slope)
            })
            .collect();
        let mut at = Vec::with_capacity(knots.len());
        for (i, &(p, _)) in knots.iter().enumerate() {
            at.push(match i {
                0 => p,
                _ => {
                    let (q, slope) = knots[i - 1];
                    at[i - 1] + slope * (p - q)
                }
            });
        }
        Self { knots, at }
    }

    /// True if the warp changes no time.
    pub fn is_identity(&self) -> bool {
        self.knots.iter().all(|&(_, slope)| slope == 1.0)
    }

    /// The warped time of `t` (nanoseconds, as `f64`).
    pub fn apply(&self, t: f64) -> f64 {
        // The last breakpoint at or before t.
        let i = self.knots.partition_point(|&(p, _)| p <= t);
        if i == 0 {
            return t;
        }
        let (p, slope) = self.knots[i - 1];
        self.at[i - 1] + slope * (t - p)
    }

    /// [`TimeWarp::apply`] on a nanosecond stamp, rounded to whole nanoseconds.
    pub fn apply_ns(&self, t: u64) -> u64 {
        self.apply(t as f64).round().max(0.0) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warp_stretches_its_intervals_and_shifts_what_follows() {
        // [10, 20] slowed x2, [30, 40] x3, and [35, 50] x1.5 overlapping the second.
        let w = TimeWarp::stretching(&[(10.0, 20.0, 2.0), (30.0, 40.0, 3.0), (35.0, 50.0, 1.5)]);
        assert!(!w.is_identity());
        assert_eq!(w.apply(5.0), 5.0);
        assert_eq!(w.apply(10.0), 10.0);
        assert_eq!(w.apply(15.0), 20.0);
        assert_eq!(w.apply(20.0), 30.0);
        assert_eq!(w.apply(30.0), 40.0); // the pause keeps its length
        assert_eq!(w.apply(40.0), 70.0); // slope 3 where both overlap
        assert_eq!(w.apply(50.0), 85.0);
        assert_eq!(w.apply(60.0), 95.0);
        assert_eq!(w.apply_ns(15), 20);
        // Monotone everywhere.
        let mut last = f64::NEG_INFINITY;
        for k in 0..700 {
            let t = k as f64 * 0.1;
            assert!(w.apply(t) > last);
            last = w.apply(t);
        }
        assert!(TimeWarp::stretching(&[(0.0, 1.0, 1.0), (2.0, 2.0, 5.0)]).is_identity());
        assert_eq!(TimeWarp::stretching(&[]).apply(7.0), 7.0);
    }
}
