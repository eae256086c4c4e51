//! Checking a mapped task against an arm's workspace before running IK on it.
//!
//! Two tests of different strength: a point beyond the chain's [`ReachBound`] can never be reached (an error);
//! a point outside the comfortable working box may still be reachable but is worth a warning.

use nalgebra::Point3;

use crate::chain::{Chain, ReachBound};

/// An axis-aligned box in the robot base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkBox {
    /// The corner with the smallest x, y and z, in metres.
    pub min: Point3<f64>,
    /// The corner with the largest x, y and z, in metres.
    pub max: Point3<f64>,
}

impl WorkBox {
    /// True if `p` lies in the box (faces included).
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|i| (self.min[i]..=self.max[i]).contains(&p[i]))
    }
    /// The box's centre.
    pub fn center(&self) -> Point3<f64> {
        nalgebra::center(&self.min, &self.max)
    }
}

/// Points of a task that lie beyond the arm's reach.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{} of {points} task points lie beyond the reach of `{tip}` (it never gets further than {:.3} m from the \
     first joint at ({:.3}, {:.3}, {:.3})); first: point {} at ({:.3}, {:.3}, {:.3}), {:.3} m away",
    beyond.len(), bound.radius, bound.center.x, bound.center.y, bound.center.z,
    beyond[0], first.x, first.y, first.z, (first - bound.center).norm()
)]
pub struct OutOfReach {
    /// The chain's tip link.
    pub tip: String,
    /// How many points the task has.
    pub points: usize,
    /// The chain's reach bound the points were tested against.
    pub bound: ReachBound,
    /// Indices of the points beyond the bound (never empty).
    pub beyond: Vec<usize>,
    /// The first point beyond the bound (index `beyond[0]`), in the robot base frame.
    pub first: Point3<f64>,
}

/// What a reach check found for a task that is not out of reach.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachReport {
    /// How many points the task has.
    pub points: usize,
    /// Indices of points outside the comfortable working box.
    pub outside_box: Vec<usize>,
    /// Largest distance of any point from the reach-bound centre, in metres.
    pub farthest: f64,
    /// The reach bound's radius, in metres.
    pub radius: f64,
}

/// Checks task points (robot base frame) against the chain's reach bound and a working box.
pub fn check_reach(
    chain: &Chain,
    work_box: &WorkBox,
    points: &[Point3<f64>],
) -> Result<ReachReport, OutOfReach> {
    let bound = chain.reach_bound();
    let distance = |p: &Point3<f64>| (p - bound.center).norm();
    let beyond: Vec<usize> = (0..points.len())
        .filter(|&i| distance(&points[i]) > bound.radius || distance(&points[i]).is_nan())
        .collect();
    if let Some(&i) = beyond.first() {
        return Err(OutOfReach {
            tip: chain.tip().to_string(),
            points: points.len(),
            bound,
            first: points[i],
            beyond,
        });
    }
    Ok(ReachReport {
        points: points.len(),
        outside_box: (0..points.len())
            .filter(|&i| !work_box.contains(&points[i]))
            .collect(),
        farthest: points.iter().map(distance).fold(0.0, f64::max),
        radius: bound.radius,
    })
}
