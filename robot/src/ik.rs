//! Damped-least-squares inverse kinematics for one target position (optionally with a tool axis direction).
//!
//! Each iteration solves `dq = W⁻¹Jᵀ(J W⁻¹Jᵀ + λ²I)⁻¹(e − J z) + z`:
//! - `λ` (damping) keeps steps bounded near singularities, where plain pseudo-inverses blow up;
//! - `W` is Chan & Dubey's joint-limit weighting: a joint moving towards a limit gets weight `1 + |∂H/∂q|` of the
//!   limit potential `H = Σ (u−l)² / (4 (u−q)(q−l))`, so it slows down as it approaches the limit instead of
//!   hitting it, and is free again when moving away; clamping to the limits after each step is the backstop;
//! - `z` pulls the redundant degrees of freedom towards a rest posture (null-space term), which keeps solutions
//!   repeatable along a path and away from the limits.
//!
//! The task matrix `J W⁻¹Jᵀ` is only 3×3 (position) or 6×6 (position and tool axis), built from rank-one updates of
//! the Jacobian columns, so a solve never allocates.

use nalgebra::{Point3, SMatrix, SVector, Unit, Vector3};

use crate::chain::{Chain, DofMismatch, JointKind, WorldAxis};

/// Position error (m) below which the rest-posture pull starts fading out.
const REST_FADE: f64 = 0.01;

/// Keep a tool axis (in the tip frame) pointing along a direction of the base frame, e.g. the gripper's approach
/// axis pointing down. Rotation about that axis stays free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisTask {
    /// The axis to steer, in the tip frame.
    pub tool_axis: Unit<Vector3<f64>>,
    /// Where it should point, in the base frame.
    pub direction: Unit<Vector3<f64>>,
    /// How many metres of position error one unit of axis error (≈ radians) is worth.
    pub weight: f64,
}

impl AxisTask {
    /// The tip's z axis (a gripper's approach direction in URDF convention) pointing down the base's -z.
    pub fn pointing_down() -> Self {
        Self {
            tool_axis: Vector3::z_axis(),
            direction: -Vector3::z_axis(),
            weight: 0.2,
        }
    }
}

/// Settings of the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// Stop iterating once the position error is below this (m).
    pub tolerance: f64,
    /// A target whose final error exceeds this (m) is reported unreachable.
    pub accept: f64,
    /// Axis error (|a − d|, ≈ radians) tolerated with an [`AxisTask`]; above it the target is unreachable.
    pub axis_accept: f64,
    /// Iterations per solve before giving up (the closest approach is then reported).
    pub max_iterations: usize,
    /// λ of the damped least squares (m).
    pub damping: f64,
    /// Largest change of any joint per iteration (rad or m).
    pub max_step: f64,
    /// Gain of the pull towards `rest` per iteration (0 disables it).
    pub rest_gain: f64,
    /// Posture the redundant freedom is pulled to; `None` means the middle of each joint's range.
    pub rest: Option<Vec<f64>>,
    /// A tool axis direction to hold as well as the position; `None` solves for position only.
    pub orientation: Option<AxisTask>,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            accept: 1e-3,
            axis_accept: 1e-2,
            max_iterations: 300,
            damping: 0.01,
            max_step: 0.2,
            rest_gain: 0.02,
            rest: None,
            orientation: None,
        }
    }
}

/// Why the solver could not be set up or run.
#[derive(Debug, thiserror::Error)]
pub enum IkError {
    /// The start (or warm start) configuration does not have one value per actuated joint.
    #[error(transparent)]
    Dof(#[from] DofMismatch),
    /// [`IkOptions::rest`] does not have one value per actuated joint.
    #[error("the rest posture has {got} values, the chain has {expected} joints")]
    RestLength {
        /// The chain's number of actuated joints.
        expected: usize,
        /// The number of rest values given.
        got: usize,
    },
    /// A tolerance, the damping or the step cap is not a positive number, or `rest_gain` is not in `[0, 1)`.
    #[error("IK option {name} = {value} is invalid: {why}")]
    BadOption {
        /// The [`IkOptions`] field.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The range it must be in.
        why: &'static str,
    },
    /// A target has a NaN or infinite coordinate.
    #[error("target {index} ({x}, {y}, {z}) is not a finite point")]
    NonFiniteTarget {
        /// The target's index in the path (0 for a single solve).
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
        /// Its z coordinate.
        z: f64,
    },
    /// A path has not one time stamp per target (or, for [`crate::JointPath::retime`], per sample).
    #[error("{targets} targets but {stamps} time stamps")]
    StampCount {
        /// How many targets (samples) there are.
        targets: usize,
        /// How many stamps were given.
        stamps: usize,
    },
    /// A time stamp is not finite or not later than the one before.
    #[error("time stamps must increase strictly: stamp {index} is {at} s after {before} s")]
    StampOrder {
        /// The index of the offending stamp.
        index: usize,
        /// The stamp before it, in seconds.
        before: f64,
        /// The offending stamp, in seconds.
        at: f64,
    },
    /// A start joint value is not finite, or (for a path) lies outside its limits.
    #[error("start configuration: joint `{joint}` = {value} {why}")]
    BadStart {
        /// The joint's name.
        joint: String,
        /// Its start value.
        value: f64,
        /// What is wrong with it.
        why: String,
    },
    /// A path with no targets.
    #[error("the path has no targets")]
    EmptyPath,
    /// Some targets of a path were missed by more than [`IkOptions::accept`] (or `axis_accept`).
    #[error("{}", crate::path::describe_unreachable(path))]
    Unreachable {
        /// The whole solved path, its misses in [`crate::PathReport::unreachable`], for inspection and plots.
        path: Box<crate::path::JointPath>,
    },
}

/// The outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Distance from the reached tip position to the target (m).
    pub position_error: f64,
    /// |tool axis − direction| with an axis task, else 0.
    pub axis_error: f64,
    /// Iterations of the solve that produced this solution.
    pub iterations: usize,
    /// The tip position reached.
    pub reached: Point3<f64>,
    /// Within `accept` (and `axis_accept`).
    pub reachable: bool,
}

/// IK for one chain with its scratch space; `solve` and `solve_path` reuse it without allocating per target.
#[derive(Debug, Clone)]
pub struct ArmSolver {
    chain: Chain,
    options: IkOptions,
    rest: Vec<f64>,
    axes: Vec<WorldAxis>,
    cols3: Vec<SVector<f64, 3>>,
    cols6: Vec<SVector<f64, 6>>,
    winv: Vec<f64>,
    dq: Vec<f64>,
    z: Vec<f64>,
}

impl ArmSolver {
    /// A solver for `chain`; errors if an option is out of range or the rest posture has the wrong length.
    pub fn new(chain: Chain, options: IkOptions) -> Result<Self, IkError> {
        let n = chain.dof();
        for (name, value) in [
            ("tolerance", options.tolerance),
            ("accept", options.accept),
            ("axis_accept", options.axis_accept),
            ("damping", options.damping),
            ("max_step", options.max_step),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(IkError::BadOption {
                    name,
                    value,
                    why: "must be a positive number",
                });
            }
        }
        if !(options.rest_gain.is_finite() && (0.0..1.0).contains(&options.rest_gain)) {
            return Err(IkError::BadOption {
                name: "rest_gain",
                value: options.rest_gain,
                why: "must be in [0, 1)",
            });
        }
        let rest = match &options.rest {
            Some(r) if r.len() != n => {
                return Err(IkError::RestLength {
                    expected: n,
                    got: r.len(),
                })
            }
            Some(r) => r.clone(),
            None => chain
                .joints()
                .iter()
                .map(|j| {
                    if j.limits.lower.is_finite() && j.limits.upper.is_finite() {
                        0.5 * (j.limits.lower + j.limits.upper)
                    } else {
                        0.0
                    }
                })
                .collect(),
        };
        let axis0 = WorldAxis {
            origin: Point3::origin(),
            direction: Vector3::zeros(),
            kind: JointKind::Revolute,
        };
        Ok(Self {
            rest,
            axes: vec![axis0; n],
            cols3: vec![SVector::zeros(); n],
            cols6: vec![SVector::zeros(); n],
            winv: vec![1.0; n],
            dq: vec![0.0; n],
            z: vec![0.0; n],
            chain,
            options,
        })
    }

    /// The chain it solves for.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }
    /// The settings it was built with.
    pub fn options(&self) -> &IkOptions {
        &self.options
    }

    /// Like [`ArmSolver::solve`], but if the warm start `q` misses the target, retries from the rest posture and
    /// then from up to `restarts` further configurations spread evenly over the joint ranges (a Halton sequence:
    /// deterministic, so results are reproducible), keeping the first that reaches the target, else the closest.
    ///
    /// For a path's first point only: later points must follow their predecessor, or the arm would jump.
    pub fn solve_global(
        &mut self,
        target: &Point3<f64>,
        q: &mut [f64],
        restarts: usize,
    ) -> Result<IkSolution, IkError> {
        let mut best = self.solve(target, q)?;
        if best.reachable {
            return Ok(best);
        }
        let mut best_q = q.to_vec();
        let mut seed = vec![0.0; q.len()];
        for k in 0..=restarts {
            if k == 0 {
                seed.copy_from_slice(&self.rest);
            } else {
                for (d, (s, joint)) in seed.iter_mut().zip(self.chain.joints()).enumerate() {
                    let (lo, hi) = (
                        joint.limits.lower.max(-std::f64::consts::PI),
                        joint.limits.upper.min(std::f64::consts::PI),
                    );
                    *s = lo + (hi - lo) * halton(k, PRIMES[d % PRIMES.len()]);
                }
            }
            let s = self.solve(target, &mut seed)?;
            if s.position_error < best.position_error || (s.reachable && !best.reachable) {
                best = s;
                best_q.copy_from_slice(&seed);
            }
            if best.reachable {
                break;
            }
        }
        q.copy_from_slice(&best_q);
        Ok(best)
    }

    /// Moves `q` (the warm start, clamped into the limits first) to a configuration whose tip reaches `target`.
    /// Never allocates; an unreachable target is reported in the solution (closest approach), not as an error.
    pub fn solve(&mut self, target: &Point3<f64>, q: &mut [f64]) -> Result<IkSolution, IkError> {
        self.check_start(target, q)?;
        self.chain.clamp(q);
        let mut iterations = 0;
        loop {
            let tip = self.chain.axes_and_tip(q, &mut self.axes);
            let p = Point3::from(tip.translation.vector);
            let e_p = target - p;
            let (tool, e_a) = match self.options.orientation {
                Some(task) => {
                    let a = tip.rotation * task.tool_axis.into_inner();
                    (a, task.direction.into_inner() - a)
                }
                None => (Vector3::zeros(), Vector3::zeros()),
            };
            let o = &self.options;
            let converged = e_p.norm() < o.tolerance && e_a.norm() < 0.1 * o.axis_accept;
            if converged || iterations == o.max_iterations {
                let position_error = e_p.norm();
                let axis_error = e_a.norm();
                return Ok(IkSolution {
                    position_error,
                    axis_error,
                    iterations,
                    reached: p,
                    reachable: position_error <= o.accept && axis_error <= o.axis_accept,
                });
            }
            iterations += 1;
            self.jacobian_columns(&p, &tool);
            self.rest_pull(q, e_p.norm());
            // First pass unweighted to see which way each joint wants to go; second pass with the limit weights.
            self.winv.fill(1.0);
            self.damped_step(&e_p, &e_a);
            self.limit_weights(q);
            self.damped_step(&e_p, &e_a);
            self.take_step(q);
        }
    }

    /// A finite target, and a start with one finite value per joint.
    fn check_start(&self, target: &Point3<f64>, q: &[f64]) -> Result<(), IkError> {
        self.chain.check(q)?;
        if !target.iter().all(|c| c.is_finite()) {
            return Err(IkError::NonFiniteTarget {
                index: 0,
                x: target.x,
                y: target.y,
                z: target.z,
            });
        }
        if let Some((joint, &value)) = self
            .chain
            .joints()
            .iter()
            .zip(q.iter())
            .find(|(_, v)| !v.is_finite())
        {
            return Err(IkError::BadStart {
                joint: joint.name.clone(),
                value,
                why: "is not a finite number".into(),
            });
        }
        Ok(())
    }

    /// The Jacobian's columns at tip position `p` with tool axis `tool`, from the axes of the last forward pass.
    fn jacobian_columns(&mut self, p: &Point3<f64>, tool: &Vector3<f64>) {
        for (i, axis) in self.axes.iter().enumerate() {
            // Column of the position Jacobian, and of d(tool axis)/dq = ω × a.
            let (jp, ja) = match axis.kind {
                JointKind::Revolute => (
                    axis.direction.cross(&(p - axis.origin)),
                    axis.direction.cross(tool),
                ),
                JointKind::Prismatic => (axis.direction, Vector3::zeros()),
            };
            self.cols3[i] = jp;
            if let Some(task) = self.options.orientation {
                let ja = ja * task.weight;
                self.cols6[i] = SVector::<f64, 6>::new(jp.x, jp.y, jp.z, ja.x, ja.y, ja.z);
            }
        }
    }

    /// The null-space pull towards the rest posture, `position_error` away from the target.
    fn rest_pull(&mut self, q: &[f64], position_error: f64) {
        // The pull fades out as the target is approached: with damping, a null-space term leaks into the task
        // by about λ²/σ² of its size, which would otherwise keep the last millimetre from converging.
        let fade = (position_error / REST_FADE).min(1.0);
        let gain = self.options.rest_gain;
        for (zi, (qi, ri)) in self.z.iter_mut().zip(q.iter().zip(&self.rest)) {
            *zi = -gain * fade * (qi - ri);
        }
    }

    /// Slows the joints that the last step drives towards a limit (weights from the limit potential's gradient).
    fn limit_weights(&mut self, q: &[f64]) {
        for ((w, joint), (&qi, &dqi)) in self
            .winv
            .iter_mut()
            .zip(self.chain.joints())
            .zip(q.iter().zip(&self.dq))
        {
            let grad = limit_gradient(joint.limits.lower, joint.limits.upper, qi);
            *w = if grad * dqi > 0.0 || grad.is_nan() {
                1.0 / (1.0 + grad.abs())
            } else {
                1.0
            };
            if !w.is_finite() {
                *w = 0.0;
            }
        }
    }

    /// The damped least-squares step for the position error (and the weighted axis error, with an
    /// orientation task) into `dq`.
    fn damped_step(&mut self, e_p: &Vector3<f64>, e_a: &Vector3<f64>) {
        let lambda2 = self.options.damping * self.options.damping;
        match self.options.orientation {
            Some(task) => {
                let e = SVector::<f64, 6>::new(
                    e_p.x,
                    e_p.y,
                    e_p.z,
                    e_a.x * task.weight,
                    e_a.y * task.weight,
                    e_a.z * task.weight,
                );
                dls_step(&self.cols6, &self.winv, &e, &self.z, lambda2, &mut self.dq);
            }
            None => dls_step(&self.cols3, &self.winv, e_p, &self.z, lambda2, &mut self.dq),
        }
    }

    /// Adds `dq` to `q`, scaled down so no joint moves more than `max_step`, and clamps into the limits.
    fn take_step(&mut self, q: &mut [f64]) {
        let max_step = self.options.max_step;
        let largest = self.dq.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        let scale = if largest > max_step {
            max_step / largest
        } else {
            1.0
        };
        for (qi, dqi) in q.iter_mut().zip(&self.dq) {
            *qi += scale * dqi;
        }
        self.chain.clamp(q);
    }
}

/// Bases of the Halton sequence, one per joint (chains longer than this reuse them, which only correlates seeds).
const PRIMES: [usize; 10] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29];

/// The `index`-th element of the van der Corput sequence in `base`, in [0, 1).
fn halton(mut index: usize, base: usize) -> f64 {
    let (mut result, mut f) = (0.0, 1.0);
    while index > 0 {
        f /= base as f64;
        result += f * (index % base) as f64;
        index /= base;
    }
    result
}

/// `∂H/∂q` of the limit potential `H = (u−l)² / (4 (u−q)(q−l))`: zero mid-range, infinite at a limit, NaN for a
/// joint with a zero-width range (treated as locked), zero for unlimited joints.
fn limit_gradient(lower: f64, upper: f64, q: f64) -> f64 {
    if !(lower.is_finite() && upper.is_finite()) {
        return 0.0;
    }
    let range = upper - lower;
    let (to_upper, to_lower) = (upper - q, q - lower);
    range * range * (2.0 * q - upper - lower) / (4.0 * to_upper * to_upper * to_lower * to_lower)
}

/// One weighted damped-least-squares step with a null-space term `z` (see the module comment).
fn dls_step<const M: usize>(
    cols: &[SVector<f64, M>],
    winv: &[f64],
    e: &SVector<f64, M>,
    z: &[f64],
    lambda2: f64,
    dq: &mut [f64],
) {
    let mut a = SMatrix::<f64, M, M>::identity() * lambda2;
    let mut r = *e;
    for ((c, &w), &zi) in cols.iter().zip(winv).zip(z) {
        a.ger(w, c, c, 1.0);
        r -= c * zi;
    }
    // λ² > 0 makes `a` positive definite, so Cholesky only fails on non-finite input; then stand still.
    let Some(chol) = a.cholesky() else {
        dq.fill(0.0);
        return;
    };
    let y = chol.solve(&r);
    for ((d, c), (&w, &zi)) in dq.iter_mut().zip(cols).zip(winv.iter().zip(z)) {
        *d = zi + w * c.dot(&y);
    }
}
