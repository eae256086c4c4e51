//! The settings of ingest's pipeline as its record stores them: [`Settings`] and the types it is made of. The
//! pipeline that applies them is `cdsp-ingest`'s (`ingest::pipeline`); they are defined here, below the stages,
//! because every reader of a demos file reads them back (`cdsp.ingest` → `settings`).

use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Every setting of the pipeline; stored verbatim in the `cdsp.ingest` record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// `None`: `right_hand`, or the only joint of a single-joint recording.
    pub joint: Option<String>,
    /// `None`: the only user, or the one tracked longest.
    pub user: Option<String>,
    /// How positions are smoothed before differentiation.
    pub smoothing: Smoothing,
    /// Fastest believable joint speed in position units per second; `None` disables jump detection.
    pub max_speed: Option<f64>,
    /// Longest hole without a tracked sample a demonstration may span, in seconds.
    pub max_gap_s: f64,
    /// An exact `(0, 0, 0)` is a lost joint (Kinect trackers), not a position.
    pub zero_is_untracked: bool,
    /// Explicit windows; empty means the recording's natural segmentation (rest to rest, or one
    /// demonstration per episode).
    pub windows: Vec<Window>,
    /// The speeds that tell rest from motion in rest-to-rest segmentation.
    pub rest: RestThresholds,
    /// End points within this distance of the goal cluster's centre count as reaching the goal.
    pub goal_radius: f64,
    /// Keep motions that do not end at the goal.
    pub keep_all: bool,
}

impl Settings {
    /// Defaults for data of dimension `dim`. 3-D data is skeleton tracking in metres: physical limits
    /// (5 m/s is faster than any arm moves) and zero means lost. 2-D benchmarks (LASA) are in their own
    /// units and end exactly at the origin: no speed limit, zero is a position.
    pub fn defaults_for(dim: usize) -> Self {
        Self {
            joint: None,
            user: None,
            smoothing: Smoothing::SavitzkyGolay(SavitzkyGolay {
                window: 9,
                order: 3,
            }),
            max_speed: (dim == 3).then_some(5.0),
            max_gap_s: 0.1,
            zero_is_untracked: dim == 3,
            windows: Vec::new(),
            rest: RestThresholds::default(),
            goal_radius: 0.1,
            keep_all: false,
        }
    }
}

impl Settings {
    /// Defaults for joint states (`cdsp-ingest --joint-state`): speeds in rad/s and distances in rad, over
    /// all the chosen joints (the Euclidean norm of the joint velocity or difference). Encoders do not
    /// jump as skeleton trackers do, so there is no speed limit, and a joint at exactly 0 rad is a
    /// position, not a lost reading. The rest thresholds are those of positions read in rad/s: a held arm's
    /// encoder noise, smoothed, stays far below 0.05 rad/s, and a reach turns its joints at tenths of a
    /// radian per second or more.
    pub fn defaults_for_joints() -> Self {
        Self {
            max_speed: None,
            zero_is_untracked: false,
            ..Self::defaults_for(3)
        }
    }

    /// Demonstrations given as arrays (`ingest::arrays`): each is taken as it is, its positions neither
    /// smoothed, split at gaps nor dropped for its end point, and only differentiated.
    pub fn for_arrays() -> Self {
        Self {
            smoothing: Smoothing::None,
            max_speed: None,
            // No hole in an array is a tracking loss (JSON has no infinity: the largest number stands for it).
            max_gap_s: f64::MAX,
            zero_is_untracked: false,
            keep_all: true,
            ..Self::defaults_for(3)
        }
    }
}

/// How positions are smoothed before differentiation. Stored as `{"kind": "none"}` or
/// `{"kind": "savitzky_golay", "window": 9, "order": 3}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Smoothing {
    /// The raw positions are differentiated.
    None,
    /// A Savitzky–Golay filter over the sample times (`ingest::pipeline::savgol`).
    SavitzkyGolay(SavitzkyGolay),
}

impl Smoothing {
    /// The fewest samples a demonstration may have: the smoothing window, and at least the three
    /// samples a second-order difference needs.
    pub fn min_samples(&self) -> usize {
        match self {
            Self::None => 3,
            Self::SavitzkyGolay(sg) => sg.window.max(3),
        }
    }
}

impl fmt::Display for Smoothing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => write!(f, "none"),
            Self::SavitzkyGolay(sg) => write!(f, "{sg}"),
        }
    }
}

impl FromStr for Smoothing {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim().eq_ignore_ascii_case("none") {
            return Ok(Self::None);
        }
        s.parse().map(Self::SavitzkyGolay)
    }
}

/// Highest polynomial order accepted (powers of the scaled time stay well conditioned up to here).
pub const MAX_ORDER: usize = 8;

/// A Savitzky–Golay window: `window` samples (odd, at least 3), polynomial degree `order < window`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SavitzkyGolay {
    /// Samples in the window.
    pub window: usize,
    /// Degree of the fitted polynomial.
    pub order: usize,
}

impl SavitzkyGolay {
    /// Checks the window: odd (so it centres on a sample), at least 3, and longer than the degree
    /// (otherwise the fit interpolates and smooths nothing).
    pub fn new(window: usize, order: usize) -> Result<Self, String> {
        if window < 3 || window.is_multiple_of(2) {
            return Err(format!(
                "smoothing window must be an odd number of samples >= 3, got {window}"
            ));
        }
        if order > MAX_ORDER {
            return Err(format!(
                "smoothing order {order} is above {MAX_ORDER}: such polynomials follow the noise and are numerically ill-conditioned"
            ));
        }
        if order >= window {
            return Err(format!(
                "smoothing order {order} must be less than the window {window}"
            ));
        }
        Ok(Self { window, order })
    }
}

impl fmt::Display for SavitzkyGolay {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{}", self.window, self.order)
    }
}

impl FromStr for SavitzkyGolay {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (w, o) = s
            .split_once(',')
            .ok_or_else(|| format!("expected WINDOW,ORDER (e.g. 9,3), got {s:?}"))?;
        let parse = |x: &str, what: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|_| format!("{what} {x:?} is not a whole number"))
        };
        Self::new(parse(w, "window")?, parse(o, "order")?)
    }
}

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

    #[test]
    fn smoothing_parses_validates_and_is_stored_as_before() {
        assert_eq!(
            "9,3".parse::<SavitzkyGolay>().unwrap(),
            SavitzkyGolay {
                window: 9,
                order: 3
            }
        );
        assert!("8,3".parse::<SavitzkyGolay>().unwrap_err().contains("odd"));
        assert!("5,5"
            .parse::<SavitzkyGolay>()
            .unwrap_err()
            .contains("less than"));
        assert!("9".parse::<SavitzkyGolay>().is_err());
        assert!("31,9"
            .parse::<SavitzkyGolay>()
            .unwrap_err()
            .contains("above 8"));
        assert!("9,x".parse::<SavitzkyGolay>().is_err());
        assert_eq!("None".parse::<Smoothing>(), Ok(Smoothing::None));
        // The variant holds the struct; the stored JSON is flat, as written before it did.
        let sg = Smoothing::SavitzkyGolay(SavitzkyGolay::new(9, 3).unwrap());
        let json = serde_json::to_string(&sg).unwrap();
        assert_eq!(json, r#"{"kind":"savitzky_golay","window":9,"order":3}"#);
        assert_eq!(serde_json::from_str::<Smoothing>(&json).unwrap(), sg);
        assert_eq!(sg.to_string().parse::<Smoothing>(), Ok(sg));
        assert_eq!(
            serde_json::to_string(&Smoothing::None).unwrap(),
            r#"{"kind":"none"}"#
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
