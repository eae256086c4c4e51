//! Joint trajectories for a path of tip positions: IK warm-started point to point, with a report of what the
//! robot would have to do (position error, joint speeds against the URDF limits, unreachable stretches).
//!
//! Warm starting is what makes the joint trajectory smooth: each point starts from the previous solution, so the
//! arm never switches to another IK branch between samples. Restarts are tried for the first point only; later
//! they could reach a point by jumping, so a point the warm start cannot reach is flagged (closest approach kept).

use nalgebra::Point3;

use crate::ik::{ArmSolver, IkError};

/// Extra starting configurations tried for a path's first point when `start` does not reach it.
const FIRST_POINT_RESTARTS: usize = 32;

/// A run of consecutive path points the tip did not reach within the tolerance.
#[derive(Debug, Clone, PartialEq)]
pub struct UnreachableSegment {
    /// Index of the run's first point.
    pub first: usize,
    /// Index of the run's last point (inclusive).
    pub last: usize,
    /// Largest distance between target and reached position in the run (m).
    pub worst_error: f64,
}

/// Peak speed of one joint along the path, against its URDF limit.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpeed {
    /// The joint's name.
    pub joint: String,
    /// Largest |Δq/Δt| over consecutive samples (rad/s or m/s).
    pub peak: f64,
    /// The URDF velocity limit (infinite if it gives none).
    pub limit: f64,
    /// Index of the sample that starts the fastest step.
    pub at: usize,
}

impl JointSpeed {
    /// `peak / limit`: above 1 the robot cannot follow the path at its time stamps.
    pub fn ratio(&self) -> f64 {
        self.peak / self.limit
    }
}

/// What solving a path found.
#[derive(Debug, Clone, PartialEq)]
pub struct PathReport {
    /// Largest distance between a target and the tip position reached (m).
    pub worst_position_error: f64,
    /// Index of the point with that error.
    pub worst_position_index: usize,
    /// Worst |tool axis − direction| when an axis task was set.
    pub worst_axis_error: Option<f64>,
    /// Peak speed of every actuated joint, in chain order.
    pub speeds: Vec<JointSpeed>,
    /// The runs of points missed by more than the accept tolerance, in path order (empty when all are reached).
    pub unreachable: Vec<UnreachableSegment>,
    /// IK iterations over the whole path.
    pub iterations: usize,
}

impl PathReport {
    /// The joint closest to (or furthest beyond) its speed limit.
    pub fn fastest(&self) -> Option<&JointSpeed> {
        self.speeds
            .iter()
            .max_by(|a, b| a.ratio().total_cmp(&b.ratio()))
    }
    /// Joints whose peak speed exceeds the URDF limit.
    pub fn too_fast(&self) -> impl Iterator<Item = &JointSpeed> {
        self.speeds.iter().filter(|s| s.ratio() > 1.0)
    }
}

/// A joint trajectory: one configuration per target, at the targets' time stamps.
#[derive(Debug, Clone, PartialEq)]
pub struct JointPath {
    /// The actuated joints' names: the order of the values in `positions` and `velocities`.
    pub names: Vec<String>,
    /// Seconds, as given.
    pub stamps: Vec<f64>,
    /// The joint configuration at each sample (rad or m).
    pub positions: Vec<Vec<f64>>,
    /// The speed of the step that starts at each sample, `(q[k+1] − q[k]) / (t[k+1] − t[k])` (zero at the last
    /// sample, where the motion ends): what a controller interpolating between the samples commands, and the
    /// quantity the speed report checks against the limits.
    pub velocities: Vec<Vec<f64>>,
    /// The tip positions asked for, in the chain's base frame.
    pub targets: Vec<Point3<f64>>,
    /// Tip positions the configurations actually reach.
    pub reached: Vec<Point3<f64>>,
    /// Errors, joint speeds and misses along the path.
    pub report: PathReport,
}

/// The message of [`IkError::Unreachable`].
pub(crate) fn describe_unreachable(path: &JointPath) -> String {
    let segments = &path.report.unreachable;
    let points: usize = segments.iter().map(|s| s.last - s.first + 1).sum();
    let list: Vec<String> = segments
        .iter()
        .take(5)
        .map(|s| {
            let t = &path.targets[s.first];
            format!(
                "points {}..={} (from ({:.3}, {:.3}, {:.3}), closest approach {:.4} m off)",
                s.first, s.last, t.x, t.y, t.z, s.worst_error
            )
        })
        .collect();
    let more = if segments.len() > 5 {
        format!(" and {} more", segments.len() - 5)
    } else {
        String::new()
    };
    format!(
        "{points} of {} path points are out of reach of the arm from its warm start: {}{more}",
        path.targets.len(),
        list.join("; ")
    )
}

impl ArmSolver {
    /// Solves the targets in order from the configuration `start`, each warm-started from the previous solution
    /// (the first with restarts, see [`ArmSolver::solve_global`], if `start` cannot reach it).
    ///
    /// Errors on malformed input, and with [`IkError::Unreachable`] (holding the complete path with its flagged
    /// segments, for inspection) if any target is missed by more than the `accept` tolerance.
    pub fn solve_path(
        &mut self,
        targets: &[Point3<f64>],
        stamps: &[f64],
        start: &[f64],
    ) -> Result<JointPath, IkError> {
        if targets.is_empty() {
            return Err(IkError::EmptyPath);
        }
        if targets.len() != stamps.len() {
            return Err(IkError::StampCount {
                targets: targets.len(),
                stamps: stamps.len(),
            });
        }
        if let Some((index, t)) = targets
            .iter()
            .enumerate()
            .find(|(_, t)| !t.iter().all(|c| c.is_finite()))
        {
            return Err(IkError::NonFiniteTarget {
                index,
                x: t.x,
                y: t.y,
                z: t.z,
            });
        }
        check_increasing(stamps)?;
        // A start outside the limits is a configuration the robot cannot be in: refuse it rather than clamp it.
        for (joint, &value) in self.chain().joints().iter().zip(start) {
            if !joint.limits.contains(value) {
                let (lower, upper) = (joint.limits.lower, joint.limits.upper);
                return Err(IkError::BadStart {
                    joint: joint.name.clone(),
                    value,
                    why: format!("is outside its limits [{lower}, {upper}]"),
                });
            }
        }
        let mut q = start.to_vec();
        let mut positions = Vec::with_capacity(targets.len());
        let mut reached = Vec::with_capacity(targets.len());
        let mut unreachable: Vec<UnreachableSegment> = Vec::new();
        let (mut worst, mut worst_index, mut worst_axis, mut iterations) = (0.0_f64, 0, 0.0_f64, 0);
        for (k, target) in targets.iter().enumerate() {
            // The first point may start anywhere (restarts cannot cause a jump yet); the rest follow it.
            let s = if k == 0 {
                self.solve_global(target, &mut q, FIRST_POINT_RESTARTS)?
            } else {
                self.solve(target, &mut q)?
            };
            iterations += s.iterations;
            if s.position_error > worst {
                (worst, worst_index) = (s.position_error, k);
            }
            worst_axis = worst_axis.max(s.axis_error);
            if !s.reachable {
                match unreachable.last_mut() {
                    Some(seg) if seg.last + 1 == k => {
                        seg.last = k;
                        seg.worst_error = seg.worst_error.max(s.position_error);
                    }
                    _ => unreachable.push(UnreachableSegment {
                        first: k,
                        last: k,
                        worst_error: s.position_error,
                    }),
                }
            }
            positions.push(q.clone());
            reached.push(s.reached);
        }
        let velocities = step_velocities(&positions, stamps);
        let speeds = self
            .chain()
            .joints()
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let (at, peak) = peak_speed(&velocities, j);
                JointSpeed {
                    joint: joint.name.clone(),
                    peak,
                    limit: joint.limits.velocity,
                    at,
                }
            })
            .collect();
        let path = JointPath {
            names: self.chain().joint_names(),
            stamps: stamps.to_vec(),
            positions,
            velocities,
            targets: targets.to_vec(),
            reached,
            report: PathReport {
                worst_position_error: worst,
                worst_position_index: worst_index,
                worst_axis_error: self.options().orientation.map(|_| worst_axis),
                speeds,
                unreachable,
                iterations,
            },
        };
        if path.report.unreachable.is_empty() {
            Ok(path)
        } else {
            Err(IkError::Unreachable {
                path: Box::new(path),
            })
        }
    }
}

impl JointPath {
    /// The smallest factor by which the path's time must be stretched so that no joint exceeds its speed limit:
    /// the largest peak/limit ratio, or 1 if every joint is already within its limit.
    pub fn slowdown_needed(&self) -> f64 {
        self.report
            .speeds
            .iter()
            .map(JointSpeed::ratio)
            .filter(|r| r.is_finite())
            .fold(1.0, f64::max)
    }

    /// Moves the samples to new time stamps (the same configurations executed at another pace, e.g. slower):
    /// the step velocities and the speed report follow; positions, targets and IK errors do not change.
    pub fn retime(&mut self, stamps: Vec<f64>) -> Result<(), IkError> {
        if stamps.len() != self.positions.len() {
            return Err(IkError::StampCount {
                targets: self.positions.len(),
                stamps: stamps.len(),
            });
        }
        check_increasing(&stamps)?;
        self.velocities = step_velocities(&self.positions, &stamps);
        self.stamps = stamps;
        for (j, speed) in self.report.speeds.iter_mut().enumerate() {
            (speed.at, speed.peak) = peak_speed(&self.velocities, j);
        }
        Ok(())
    }
}

fn check_increasing(stamps: &[f64]) -> Result<(), IkError> {
    for (index, w) in stamps.windows(2).enumerate() {
        if w[1] <= w[0] || !w[0].is_finite() || !w[1].is_finite() {
            return Err(IkError::StampOrder {
                index: index + 1,
                before: w[0],
                at: w[1],
            });
        }
    }
    Ok(())
}

/// The sample starting joint `j`'s fastest step, and that speed.
fn peak_speed(velocities: &[Vec<f64>], j: usize) -> (usize, f64) {
    velocities
        .iter()
        .map(|v| v[j].abs())
        .enumerate()
        .fold(
            (0, 0.0),
            |best, (k, v)| if v > best.1 { (k, v) } else { best },
        )
}

fn step_velocities(positions: &[Vec<f64>], stamps: &[f64]) -> Vec<Vec<f64>> {
    let n = positions.len();
    (0..n)
        .map(|k| {
            if k + 1 == n {
                vec![0.0; positions[k].len()]
            } else {
                let dt = stamps[k + 1] - stamps[k];
                positions[k + 1]
                    .iter()
                    .zip(&positions[k])
                    .map(|(b, a)| (b - a) / dt)
                    .collect()
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baxter::{self, Side};
    use crate::IkOptions;

    #[test]
    fn retiming_a_too_fast_path_by_its_slowdown_brings_every_joint_within_its_limit() {
        let urdf = baxter::bundled_urdf();
        let chain = baxter::arm_chain(&urdf, Side::Left).unwrap();
        let start = baxter::NEUTRAL.to_vec();
        let p0 = chain.tip_pose(&start).unwrap().translation.vector;
        // 20 cm in 0.1 s: far beyond the shoulder joints' 1.5 rad/s.
        let targets: Vec<Point3<f64>> = (0..11)
            .map(|k| Point3::from(p0 + nalgebra::Vector3::new(0.0, 0.02 * k as f64, 0.0)))
            .collect();
        let stamps: Vec<f64> = (0..11).map(|k| 0.01 * k as f64).collect();
        let mut solver = ArmSolver::new(chain, IkOptions::default()).unwrap();
        let mut path = solver.solve_path(&targets, &stamps, &start).unwrap();
        let k = path.slowdown_needed();
        assert!(k > 1.0, "{k}");
        let before = path.clone();
        let slower: Vec<f64> = stamps.iter().map(|t| t * k).collect();
        path.retime(slower).unwrap();
        assert_eq!(path.positions, before.positions);
        for s in &path.report.speeds {
            assert!(
                s.peak <= s.limit * (1.0 + 1e-12),
                "{} {} > {}",
                s.joint,
                s.peak,
                s.limit
            );
        }
        assert!((path.slowdown_needed() - 1.0).abs() < 1e-9);
        for (a, b) in path
            .velocities
            .iter()
            .flatten()
            .zip(before.velocities.iter().flatten())
        {
            assert!((a * k - b).abs() < 1e-9);
        }
        assert!(path.retime(vec![0.0; 11]).is_err());
        assert!(path.retime(vec![0.0, 1.0]).is_err());
    }
}
