//! The common goal of a set of motions: the dominant cluster of their end points.
//!
//! A continuous recording of reaches also holds the strokes back to the next start. The reaches end
//! together (at the goal); the returns end wherever the next start is. The goal cluster is found as:
//! the end point with the most end points within `radius` seeds it (ties go to the earliest motion,
//! since recordings start with a reach from rest), then the cluster is re-centred on the mean of its
//! members and its members recomputed until it no longer changes. Distances are Euclidean in the
//! state's coordinates (metres, or radians in joint space).

use nalgebra::SVector;

/// The cluster centre and, per end point, whether it belongs to the cluster. `ends` must not be empty.
pub fn dominant_cluster<const D: usize>(
    ends: &[SVector<f64, D>],
    radius: f64,
) -> (SVector<f64, D>, Vec<bool>) {
    let within = |c: &SVector<f64, D>| {
        ends.iter()
            .map(|e| (e - c).norm() <= radius)
            .collect::<Vec<bool>>()
    };
    let count = |m: &[bool]| m.iter().filter(|&&b| b).count();
    let mut best = within(&ends[0]);
    for e in &ends[1..] {
        let m = within(e);
        if count(&m) > count(&best) {
            best = m;
        }
    }
    let mut members = best;
    let mut centre = mean(ends, &members);
    // Each round either changes the member set or stops; a set cannot recur without cycling, so bound it.
    for _ in 0..ends.len() {
        let next = within(&centre);
        if next == members || count(&next) == 0 {
            break;
        }
        members = next;
        centre = mean(ends, &members);
    }
    (centre, members)
}

/// The mean of the selected points (`selected` has at least one `true`).
pub fn mean<const D: usize>(points: &[SVector<f64, D>], selected: &[bool]) -> SVector<f64, D> {
    let (sum, n) = points
        .iter()
        .zip(selected)
        .filter(|(_, &s)| s)
        .fold((SVector::zeros(), 0.0), |(s, n), (p, _)| (s + p, n + 1.0));
    sum / n
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn reaches_outnumber_returns() {
        let goal = Vector3::new(0.3, 0.1, 1.2);
        let ends = vec![
            goal + Vector3::new(0.01, 0.0, 0.0),
            Vector3::new(-0.2, -0.3, 1.4), // return to start 1
            goal + Vector3::new(-0.02, 0.01, 0.0),
            Vector3::new(0.1, -0.35, 1.5), // return to start 2
            goal + Vector3::new(0.0, -0.01, 0.02),
        ];
        let (centre, members) = dominant_cluster(&ends, 0.1);
        assert_eq!(members, vec![true, false, true, false, true]);
        assert!((centre - goal).norm() < 0.01);
    }

    #[test]
    fn ties_go_to_the_earliest_motion() {
        let (a, b) = (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.5, 0.0, 1.0));
        let (centre, members) = dominant_cluster(&[a, b, a, b], 0.1);
        assert_eq!(members, vec![true, false, true, false]);
        assert_eq!(centre, a);
    }
}
