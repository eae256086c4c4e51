//! Time-stamp validation. Sources hand samples over in file order and do not sort (a reordered file is a
//! symptom worth reporting, not hiding). The rule:
//! - stamps must not decrease; a stamp below its predecessor (including a zero stamp after real ones)
//!   is an error naming the sample;
//! - a repeated stamp with the identical sample (the same message recorded twice, common when bags are
//!   merged) is dropped and counted;
//! - a repeated stamp with a different position is an error: there is no telling which one is right.
//!
//! A stamp of zero at the very start is legitimate (sources without wall time count from zero).

use super::PipelineError;
use crate::TrackSample;
use nalgebra::SVector;
use std::borrow::Cow;

/// A sample of `D` coordinates.
type Sample<const D: usize> = TrackSample<SVector<f64, D>>;

/// Returns the samples with strictly increasing stamps and the number of identical duplicates dropped.
/// Without duplicates (the usual case) the samples are not copied: a long track's copy is fresh memory.
pub fn validate<'a, const D: usize>(
    track: &str,
    samples: &'a [Sample<D>],
) -> Result<(Cow<'a, [Sample<D>]>, usize), PipelineError> {
    let mut duplicates = 0;
    for (index, pair) in samples.windows(2).enumerate() {
        duplicates += usize::from(check(track, index + 1, &pair[0], &pair[1])?);
    }
    if duplicates == 0 {
        return Ok((Cow::Borrowed(samples), 0));
    }
    // Every repeated stamp was checked to repeat the same sample: keeping the first of each is enough.
    let mut out: Vec<TrackSample<SVector<f64, D>>> = Vec::with_capacity(samples.len() - duplicates);
    for s in samples {
        if out.last().is_none_or(|prev| prev.stamp_ns != s.stamp_ns) {
            out.push(*s);
        }
    }
    Ok((Cow::Owned(out), duplicates))
}

/// Whether sample `index` (`s`) repeats its predecessor `prev`, or why the two cannot follow each other.
fn check<const D: usize>(
    track: &str,
    index: usize,
    prev: &TrackSample<SVector<f64, D>>,
    s: &TrackSample<SVector<f64, D>>,
) -> Result<bool, PipelineError> {
    if s.stamp_ns < prev.stamp_ns {
        return Err(PipelineError::BackwardsStamp {
            track: track.into(),
            index,
            stamp_ns: s.stamp_ns,
            previous_ns: prev.stamp_ns,
        });
    }
    if s.stamp_ns > prev.stamp_ns || same_sample(s, prev) {
        return Ok(s.stamp_ns == prev.stamp_ns);
    }
    Err(PipelineError::ConflictingDuplicate {
        track: track.into(),
        index,
        stamp_ns: s.stamp_ns,
    })
}

/// Equal positions, with NaN equal to NaN (a duplicated untracked sample is still a duplicate).
fn same_sample<const D: usize>(
    a: &TrackSample<SVector<f64, D>>,
    b: &TrackSample<SVector<f64, D>>,
) -> bool {
    match (a.position, b.position) {
        (None, None) => true,
        (Some(p), Some(q)) => p
            .iter()
            .zip(q.iter())
            .all(|(x, y)| x == y || (x.is_nan() && y.is_nan())),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn s(t: u64, x: f64) -> TrackSample {
        TrackSample {
            stamp_ns: t,
            position: Some(Vector3::new(x, 0.0, 1.0)),
        }
    }

    #[test]
    fn identical_duplicates_are_dropped() {
        let samples = [s(0, 1.0), s(10, 2.0), s(10, 2.0), s(20, 3.0)];
        let (out, dup) = validate("t", &samples).unwrap();
        assert_eq!(out, vec![s(0, 1.0), s(10, 2.0), s(20, 3.0)]);
        assert_eq!(dup, 1);
        let samples = [s(0, 1.0), s(10, 2.0), s(10, 2.0), s(10, 2.0)];
        let (out, dup) = validate("t", &samples).unwrap();
        assert_eq!((out.as_ref(), dup), ([s(0, 1.0), s(10, 2.0)].as_slice(), 2));
    }

    #[test]
    fn samples_without_duplicates_are_not_copied() {
        let samples = [s(0, 1.0), s(10, 2.0), s(20, 3.0)];
        let (out, dup) = validate("t", &samples).unwrap();
        assert!(matches!(out, Cow::Borrowed(b) if std::ptr::eq(b, &samples[..])));
        assert_eq!(dup, 0);
    }

    #[test]
    fn conflicting_duplicates_and_backwards_stamps_are_errors() {
        let err = validate("right_hand", &[s(0, 1.0), s(10, 2.0), s(10, 2.5)]).unwrap_err();
        assert_eq!(
            err,
            PipelineError::ConflictingDuplicate {
                track: "right_hand".into(),
                index: 2,
                stamp_ns: 10
            }
        );
        let err = validate("right_hand", &[s(5, 1.0), s(10, 2.0), s(0, 2.5)]).unwrap_err();
        assert!(err.to_string().contains("sample 2"), "{err}");
        assert!(matches!(
            err,
            PipelineError::BackwardsStamp {
                index: 2,
                stamp_ns: 0,
                previous_ns: 10,
                ..
            }
        ));
    }
}
