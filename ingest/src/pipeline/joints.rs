//! Joint states before the common steps: the joints chosen must exist, be 2 to [`MAX_DIM`] and distinct,
//! and revolute joints are unwrapped.
//!
//! Unwrapping: an encoder of a continuous joint (Baxter's `w2`, a wheel) reports its angle in (−π, π], so a
//! turn past π shows as a jump of almost 2π between two samples. Within a recording such a jump is not a
//! motion (no arm turns a joint by π between two readings at tens of hertz), so a step of more than π
//! between consecutive readings of a joint is taken as a wrap and the readings after it are shifted by the
//! multiple of 2π that makes the step smallest — exactly `numpy.unwrap` with its default `discont = π`,
//! applied to each joint's finite readings in file order (a reading that is missing or NaN is skipped, not
//! bridged: the next finite reading is compared with the last one). A revolute joint with limits never
//! steps by π, so unwrapping changes nothing there. Prismatic joints (metres) are left as they are.

use super::PipelineError;
use crate::{JointRecording, TrackSample};
use formats::{JointUnit, Point, StateSpace, MAX_DIM};
use std::f64::consts::PI;

/// The samples of `recording` ready for the common steps: its chosen joints checked against the names the
/// topic carries and `space`, its revolute joints unwrapped.
pub fn prepare(
    recording: &JointRecording,
    space: &StateSpace,
) -> Result<Vec<TrackSample<Point>>, PipelineError> {
    let chosen = &recording.chosen;
    if !(2..=MAX_DIM).contains(&chosen.len()) {
        return Err(PipelineError::JointCount {
            count: chosen.len(),
        });
    }
    for (i, joint) in chosen.iter().enumerate() {
        if chosen[..i].contains(joint) {
            return Err(PipelineError::RepeatedJoint {
                joint: joint.clone(),
            });
        }
        if !recording.names.contains(joint) {
            return Err(PipelineError::NoSuchJointState {
                joint: joint.clone(),
                topic: recording.topic.clone(),
                available: recording.names.clone(),
            });
        }
    }
    let mut samples = recording.samples.clone();
    for (k, joint) in space.joints().iter().enumerate().take(chosen.len()) {
        if joint.unit == JointUnit::Radian {
            unwrap(&mut samples, k);
        }
    }
    Ok(samples)
}

/// Unwraps coordinate `k` of `samples` as `numpy.unwrap` does (module documentation).
pub fn unwrap(samples: &mut [TrackSample<Point>], k: usize) {
    let mut previous: Option<f64> = None;
    let mut correction = 0.0;
    for p in samples.iter_mut().filter_map(|s| s.position.as_mut()) {
        let raw = p[k];
        if !raw.is_finite() {
            continue;
        }
        if let Some(before) = previous {
            let step = raw - before;
            if step.abs() >= PI {
                let mut wrapped = (step + PI).rem_euclid(2.0 * PI) - PI;
                if wrapped == -PI && step > 0.0 {
                    wrapped = PI;
                }
                correction += wrapped - step;
            }
        }
        previous = Some(raw);
        p[k] = raw + correction;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(values: &[f64]) -> Vec<TrackSample<Point>> {
        values
            .iter()
            .enumerate()
            .map(|(i, &v)| TrackSample {
                stamp_ns: i as u64,
                position: Some(formats::point::padded(&[v, 0.5])),
            })
            .collect()
    }

    #[test]
    fn wraps_are_undone_as_numpy_does() {
        // numpy.unwrap([3.0, -3.0, -2.9, 3.1, 0.2, 3.05]) (computed by numpy; the NaN and the missing
        // reading below are skipped).
        let mut samples = track(&[3.0, -3.0, -2.9, 3.1, 0.2, 3.05]);
        samples.insert(
            2,
            TrackSample {
                stamp_ns: 9,
                position: None,
            },
        );
        samples.insert(
            3,
            TrackSample {
                stamp_ns: 9,
                position: Some(formats::point::padded(&[f64::NAN, 0.5])),
            },
        );
        unwrap(&mut samples, 0);
        let got: Vec<f64> = (samples.iter())
            .filter_map(|s| s.position.map(|p| p[0]))
            .filter(|x| x.is_finite())
            .collect();
        let two_pi = 2.0 * PI;
        let want = [3.0, -3.0 + two_pi, -2.9 + two_pi, 3.1, 0.2, 3.05];
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12, "{got:?} vs {want:?}");
        }
        assert!(samples
            .iter()
            .filter_map(|s| s.position)
            .all(|p| p[1] == 0.5));
    }
}
