//! Demonstrations given as arrays (the Python package's `Demonstration.from_arrays` and `cdsp.fit` on them):
//! each is one episode of an in-memory recording, run through the pipeline with [`Settings::for_arrays`] —
//! its positions kept as given (not smoothed, split or dropped) and differentiated as `cdsp-ingest`
//! differentiates (central differences, second order at both ends), on the times given rather than on the
//! nanosecond stamps they are stored as: what `np.gradient(x, t, axis=0, edge_order=2)` computes of the same
//! arrays. Velocities may be given too. The set's record names the
//! arrays by the SHA-256 of their bytes, as a recording is named by its file's.

use crate::pipeline::derivative::central_differences;
use crate::pipeline::{run_arrays, PipelineError, Settings};
use crate::TrackSample;
use formats::ingest_record::{IngestRecord, IngestSettings, IngestSummary};
use formats::space::{Joint, JointUnit, StateSpace};
use formats::{point, DemoSet, Format, SourceRef, MAX_DIM};
use thiserror::Error;

/// The record's `joint` of demonstrations given as arrays.
pub const JOINT: &str = "arrays";

/// Fewest samples of a demonstration: a second-order difference needs three.
pub const MIN_SAMPLES: usize = 3;

/// Latest time an array may hold, in seconds (stamps are nanoseconds in 64 bits; a century is plenty).
const MAX_TIME_S: f64 = 3.2e9;

/// One demonstration as arrays: `times_s[i]` and row `i` of `positions` (and of `velocities`, if given),
/// rows of `dim` coordinates, flat.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrayDemo {
    /// Sample times in seconds, increasing, from 0 or later.
    pub times_s: Vec<f64>,
    /// Positions, row-major (samples × dim).
    pub positions: Vec<f64>,
    /// Velocities beside them (same layout), or `None` for the pipeline's differences.
    pub velocities: Option<Vec<f64>>,
}

/// Why arrays make no demonstrations.
#[derive(Debug, Error, PartialEq)]
pub enum ArraysError {
    /// No demonstration at all.
    #[error("no demonstrations given")]
    Empty,
    /// A dimension cdsp does not learn.
    #[error("demonstration {demo} has {dim} coordinates per sample; cdsp learns states of 2 to {MAX_DIM}")]
    Dim {
        /// The demonstration.
        demo: usize,
        /// Its coordinates per sample.
        dim: usize,
    },
    /// Fewer than [`MIN_SAMPLES`] samples.
    #[error("demonstration {demo} has {samples} samples; a demonstration needs at least {MIN_SAMPLES} (its velocities are second-order differences)")]
    TooShort {
        /// The demonstration.
        demo: usize,
        /// Its samples.
        samples: usize,
    },
    /// Positions or velocities with another number of rows than the times.
    #[error("demonstration {demo}: {what} has {rows} rows but t has {samples} samples")]
    Rows {
        /// The demonstration.
        demo: usize,
        /// `positions` or `velocities`.
        what: &'static str,
        /// Its rows.
        rows: usize,
        /// The times'.
        samples: usize,
    },
    /// A time that is not a number of seconds from 0 on.
    #[error("demonstration {demo}: t[{index}] is {value}; times must be finite seconds from 0 to {MAX_TIME_S:e}")]
    Time {
        /// The demonstration.
        demo: usize,
        /// The sample.
        index: usize,
        /// Its time.
        value: f64,
    },
    /// Times that do not increase (to the nanosecond, the stamps' resolution).
    #[error("demonstration {demo}: t must increase strictly, but t[{index}] = {value} s does not come after t[{previous_index}] = {previous} s (to the nanosecond)")]
    NotIncreasing {
        /// The demonstration.
        demo: usize,
        /// The sample that does not increase.
        index: usize,
        /// Its time.
        value: f64,
        /// The sample before it.
        previous_index: usize,
        /// Its time.
        previous: f64,
    },
    /// A NaN or infinite coordinate.
    #[error("demonstration {demo}: {what}[{row}, {col}] is {value}; positions and velocities must be finite")]
    NotFinite {
        /// The demonstration.
        demo: usize,
        /// `positions` or `velocities`.
        what: &'static str,
        /// The sample.
        row: usize,
        /// The coordinate.
        col: usize,
        /// Its value.
        value: f64,
    },
    /// What the pipeline refused.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}

/// The demonstrations of `demos` (`dim` coordinates each, positions in frame `frame_id`) as a set with its
/// `cdsp.ingest` record; from 4 coordinates on a joint space of joints `q1`, `q2`, … in radians.
pub fn demo_set(demos: &[ArrayDemo], dim: usize, frame_id: &str) -> Result<DemoSet, ArraysError> {
    if demos.is_empty() {
        return Err(ArraysError::Empty);
    }
    let episodes = (demos.iter().enumerate())
        .map(|(k, d)| episode(k, d, dim))
        .collect::<Result<Vec<_>, _>>()?;
    let space = space_of(dim);
    let settings = Settings::for_arrays();
    let outcome = run_arrays(&episodes, dim, frame_id, &settings, space.clone())?;
    let mut demonstrations = outcome.demos;
    let given = demos.iter().any(|d| d.velocities.is_some());
    // On the times given, not on the stamps they were rounded to: what numpy computes of the same arrays.
    for (demo, arrays) in demonstrations.iter_mut().zip(demos) {
        demo.velocities = match &arrays.velocities {
            Some(v) => v.chunks_exact(dim).map(point::padded).collect(),
            None => central_differences(&arrays.times_s, &demo.positions),
        };
    }
    let report = outcome.report;
    let record = IngestRecord {
        tool_version: contract::TOOL_VERSION.into(),
        sources: vec![SourceRef {
            path: JOINT.into(),
            sha256: sha256_of(demos),
            format: match given {
                true => Format::ArraysWithVelocities,
                false => Format::Arrays,
            },
        }],
        joint: report.joint.clone(),
        user: None,
        frame_id: frame_id.into(),
        dim,
        space,
        settings: IngestSettings {
            pipeline: settings,
            topic: None,
            skeleton: false,
        },
        summary: IngestSummary::Recording(Box::new(report)),
    };
    Ok(DemoSet {
        demos: demonstrations,
        record,
        file_sha256: None,
    })
}

/// Cartesian up to 3 coordinates, else joints `q1`…`qn` in radians.
fn space_of(dim: usize) -> StateSpace {
    match dim {
        0..=3 => StateSpace::Cartesian,
        _ => StateSpace::Joints {
            joints: (1..=dim)
                .map(|j| Joint {
                    name: format!("q{j}"),
                    unit: JointUnit::Radian,
                })
                .collect(),
        },
    }
}

/// Demonstration `k` checked and made into the samples of one episode.
fn episode(
    k: usize,
    d: &ArrayDemo,
    dim: usize,
) -> Result<Vec<TrackSample<formats::Point>>, ArraysError> {
    if !(2..=MAX_DIM).contains(&dim) {
        return Err(ArraysError::Dim { demo: k, dim });
    }
    let samples = d.times_s.len();
    if samples < MIN_SAMPLES {
        return Err(ArraysError::TooShort { demo: k, samples });
    }
    let rows = |what, v: &[f64]| match v.len() == samples * dim {
        true => Ok(()),
        false => Err(ArraysError::Rows {
            demo: k,
            what,
            rows: v.len() / dim,
            samples,
        }),
    };
    rows("positions", &d.positions)?;
    finite(k, "positions", &d.positions, dim)?;
    if let Some(v) = &d.velocities {
        rows("velocities", v)?;
        finite(k, "velocities", v, dim)?;
    }
    let stamps = stamps(k, &d.times_s)?;
    Ok(stamps
        .into_iter()
        .zip(d.positions.chunks_exact(dim))
        .map(|(stamp_ns, p)| TrackSample {
            stamp_ns,
            position: Some(point::padded(p)),
        })
        .collect())
}

fn finite(demo: usize, what: &'static str, values: &[f64], dim: usize) -> Result<(), ArraysError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(ArraysError::NotFinite {
            demo,
            what,
            row: i / dim,
            col: i % dim,
            value: values[i],
        }),
    }
}

/// The times as nanosecond stamps, strictly increasing.
fn stamps(demo: usize, times_s: &[f64]) -> Result<Vec<u64>, ArraysError> {
    let mut out: Vec<u64> = Vec::with_capacity(times_s.len());
    for (index, &value) in times_s.iter().enumerate() {
        if !(value.is_finite() && (0.0..=MAX_TIME_S).contains(&value)) {
            return Err(ArraysError::Time { demo, index, value });
        }
        let stamp = (value * 1e9).round() as u64;
        if out.last().is_some_and(|&previous| stamp <= previous) {
            return Err(ArraysError::NotIncreasing {
                demo,
                index,
                value,
                previous_index: index - 1,
                previous: times_s[index - 1],
            });
        }
        out.push(stamp);
    }
    Ok(out)
}

/// SHA-256 of the arrays' bytes: for each demonstration its times, positions and velocities (if given), as
/// little-endian doubles.
fn sha256_of(demos: &[ArrayDemo]) -> String {
    let bytes: Vec<u8> = demos
        .iter()
        .flat_map(|d| {
            let velocities = d.velocities.as_deref().unwrap_or_default();
            d.times_s.iter().chain(&d.positions).chain(velocities)
        })
        .flat_map(|v| v.to_le_bytes())
        .collect();
    contract::sha256_hex(&bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quadratic reach sampled unevenly: central differences of a quadratic are exact.
    fn reach(offset: f64) -> ArrayDemo {
        let times_s: Vec<f64> = (0..40)
            .map(|i| 0.01 * i as f64 + 0.002 * (i % 3) as f64)
            .collect();
        let positions = (times_s.iter())
            .flat_map(|t| [offset + t * t, 2.0 * t - t * t])
            .collect();
        ArrayDemo {
            times_s,
            positions,
            velocities: None,
        }
    }

    #[test]
    fn positions_are_kept_and_velocities_are_the_pipelines_differences() {
        let set = demo_set(&[reach(0.0), reach(0.5)], 2, "world").unwrap();
        assert_eq!(set.demos.len(), 2);
        assert_eq!(set.record.sources[0].format, Format::Arrays);
        let (given, demo) = (reach(0.5), &set.demos[1]);
        for (i, (p, v)) in demo.positions.iter().zip(&demo.velocities).enumerate() {
            let t = given.times_s[i];
            assert_eq!(p[0], given.positions[2 * i]);
            // d/dt (t², 2t − t²), exact for a quadratic.
            assert!((v[0] - 2.0 * t).abs() < 1e-9, "{i}: {}", v[0]);
            assert!((v[1] - (2.0 - 2.0 * t)).abs() < 1e-9, "{i}: {}", v[1]);
        }
        // One array alone gives the same demonstration as within a set.
        let alone = demo_set(&[reach(0.5)], 2, "world").unwrap();
        assert_eq!(alone.demos[0], set.demos[1]);
    }

    #[test]
    fn bad_arrays_are_refused_naming_the_sample() {
        let short = ArrayDemo {
            times_s: vec![0.0, 0.1],
            positions: vec![0.0; 4],
            velocities: None,
        };
        let e = demo_set(&[reach(0.0), short], 2, "world").unwrap_err();
        assert_eq!(
            e,
            ArraysError::TooShort {
                demo: 1,
                samples: 2
            }
        );
        let mut nan = reach(0.0);
        nan.positions[7] = f64::NAN;
        let e = demo_set(&[nan], 2, "world").unwrap_err().to_string();
        assert!(e.contains("positions[3, 1] is NaN"), "{e}");
        let mut repeated = reach(0.0);
        repeated.times_s[5] = repeated.times_s[4];
        let e = demo_set(&[repeated], 2, "world").unwrap_err();
        assert!(
            matches!(e, ArraysError::NotIncreasing { index: 5, .. }),
            "{e}"
        );
        assert!(matches!(
            demo_set(&[reach(0.0)], 3, "world").unwrap_err(),
            ArraysError::Rows {
                what: "positions",
                ..
            }
        ));
        assert_eq!(demo_set(&[], 2, "world").unwrap_err(), ArraysError::Empty);
    }

    #[test]
    fn given_velocities_are_kept_and_named_in_the_record() {
        let mut d = reach(0.0);
        d.velocities = Some(vec![0.25; d.positions.len()]);
        let set = demo_set(&[d], 2, "world").unwrap();
        assert!(set.demos[0]
            .velocities
            .iter()
            .all(|v| v[0] == 0.25 && v[1] == 0.25));
        assert_eq!(set.record.sources[0].format, Format::ArraysWithVelocities);
    }

    #[test]
    fn seven_coordinates_are_a_joint_space() {
        let d = ArrayDemo {
            times_s: (0..10).map(|i| i as f64 * 0.1).collect(),
            positions: (0..70)
                .map(|i| (i / 7) as f64 * 0.01 * (1 + i % 7) as f64)
                .collect(),
            velocities: None,
        };
        let set = demo_set(&[d], 7, "").unwrap();
        assert_eq!(set.record.space.joints().len(), 7);
        assert_eq!(set.record.space.joints()[6].name, "q7");
    }
}
