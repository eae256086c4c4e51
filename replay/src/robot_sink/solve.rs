//! Solving: each rollout, in time order, is given to the arm that performs it, mapped into the base frame,
//! checked for reach and turned into joint positions; then motions too fast for a joint are slowed down and
//! the approach is planned in front of them.

use super::timing::{TimeWarp, SLOWED_PEAK_SHARE};
use super::{index, Approach, ArmMotion, Initial, RobotError, RobotRun, RobotSetup, Timing};
use crate::generate::{Replay, Rollout};
use nalgebra::Point3;
use robot::baxter::{self, Side};
use robot::{check_reach, ArmSolver, Chain, Frame};

pub(super) fn side_of(arm: crate::task::Arm) -> Side {
    match arm {
        crate::task::Arm::Left => Side::Left,
        crate::task::Arm::Right => Side::Right,
    }
}

/// Rate of the approach when the first motion has a single sample.
const DEFAULT_PERIOD_S: f64 = 1.0 / 30.0;

/// Solves every rollout of `replay` for the arm that performs it: a Cartesian (3-D) model's paths by IK, a
/// joint-space model's configurations as they are ([`super::joints`]).
pub fn solve(replay: &Replay, setup: &RobotSetup) -> Result<RobotRun, RobotError> {
    if !replay.space.is_cartesian() {
        return super::joints::solve_joints(replay, setup);
    }
    if replay.dim != 3 {
        return Err(RobotError::NotThreeD { dim: replay.dim });
    }
    let mut arms = Arms::new(setup)?;
    let mut motions: Vec<ArmMotion> = Vec::new();
    for (k, r) in replay.rollouts.iter().enumerate() {
        let Some(side) = arm_for(r, setup.arm) else {
            continue;
        };
        motions.push(arms.follow(replay, k, side, &setup.frame)?);
    }
    finish(motions, setup, arms.chains, setup.frame)
}

/// The run of `motions` (in time order): slowed to the speed limits if asked, after the approach onto them.
pub(super) fn finish(
    mut motions: Vec<ArmMotion>,
    setup: &RobotSetup,
    chains: [Chain; 2],
    frame: Frame,
) -> Result<RobotRun, RobotError> {
    if motions.is_empty() {
        return Err(RobotError::NoMotion {
            arms: setup.arm.map_or("left or right".into(), |s| s.to_string()),
        });
    }
    if setup.timing == Timing::WithinLimits {
        slow_down(&mut motions)?;
    }
    let approach = plan_approach(&motions, setup, &chains);
    let offset = approach.offset_ns();
    for m in &mut motions {
        m.stamps_ns.iter_mut().for_each(|t| *t += offset);
    }
    Ok(RobotRun {
        urdf: setup.urdf.clone(),
        frame,
        initial: setup.initial,
        chains,
        approach,
        motions,
        timing: setup.timing,
    })
}

/// The arm that performs rollout `r`: its own (`None` if only the other arm moves), else the only arm
/// that moves, else the left one.
fn arm_for(r: &Rollout, only: Option<Side>) -> Option<Side> {
    match (r.arm.map(side_of), only) {
        (Some(own), Some(only)) if own != only => None,
        (Some(own), _) => Some(own),
        (None, only) => Some(only.unwrap_or(Side::Left)),
    }
}

/// Both arms while the rollouts are solved in time order (index 0 left, 1 right).
struct Arms {
    chains: [Chain; 2],
    solvers: [ArmSolver; 2],
    /// Each arm's configuration at the end of its previous motion: the next motion is warm-started from
    /// it, so the joint trajectory stays continuous.
    current: [Vec<f64>; 2],
    /// The last sample time of each arm's previous motion and its rollout, to refuse two motions of one
    /// arm at once.
    busy_until: [Option<(u64, usize)>; 2],
}

impl Arms {
    fn new(setup: &RobotSetup) -> Result<Self, RobotError> {
        let chains = [
            baxter::arm_chain(&setup.urdf, Side::Left)?,
            baxter::arm_chain(&setup.urdf, Side::Right)?,
        ];
        let solvers = [
            ArmSolver::new(chains[0].clone(), setup.ik.clone()).map_err(RobotError::Options)?,
            ArmSolver::new(chains[1].clone(), setup.ik.clone()).map_err(RobotError::Options)?,
        ];
        Ok(Self {
            chains,
            solvers,
            current: [setup.initial.left.to_vec(), setup.initial.right.to_vec()],
            busy_until: [None, None],
        })
    }

    /// Rollout `k` of `replay` performed by the `side` arm, which must be free when it starts.
    fn follow(
        &mut self,
        replay: &Replay,
        k: usize,
        side: Side,
        frame: &Frame,
    ) -> Result<ArmMotion, RobotError> {
        let r = &replay.rollouts[k];
        let i = index(side);
        let stamps_ns: Vec<u64> = (0..r.positions.len()).map(|s| r.stamp_ns(s)).collect();
        if let Some((until, earlier)) = self.busy_until[i] {
            if stamps_ns[0] < until {
                return Err(RobotError::Overlap {
                    side,
                    earlier,
                    earlier_label: replay.rollouts[earlier].label.clone(),
                    later: k,
                    later_label: r.label.clone(),
                });
            }
        }
        self.busy_until[i] = Some((*stamps_ns.last().expect("a rollout has samples"), k));
        let targets: Vec<Point3<f64>> = r
            .positions
            .iter()
            .map(|p| frame.apply(&Point3::new(p[0], p[1], p[2])))
            .collect();
        let reach =
            check_reach(&self.chains[i], &side.working_box(), &targets).map_err(|error| {
                RobotError::Reach {
                    label: r.label.clone(),
                    side,
                    error: Box::new(error),
                }
            })?;
        let stamps: Vec<f64> = r.times_s.iter().map(|t| r.t0_s + t).collect();
        let path = self.solvers[i]
            .solve_path(&targets, &stamps, &self.current[i])
            .map_err(|error| RobotError::Ik {
                label: r.label.clone(),
                side,
                error,
            })?;
        self.current[i] = path.positions.last().expect("non-empty path").clone();
        Ok(ArmMotion {
            rollout: k,
            label: r.label.clone(),
            side,
            stamps_ns,
            rollout_pace_peak_ratio: path.report.fastest().map_or(0.0, |s| s.ratio()),
            path,
            reach,
            slowed_by: 1.0,
        })
    }
}

/// The approach from the initial configurations to each arm's first configuration (an arm that never
/// moves stays where it is), sampled at the first motion's rate.
fn plan_approach(motions: &[ArmMotion], setup: &RobotSetup, chains: &[Chain; 2]) -> Approach {
    let first = |side: Side| -> [f64; 7] {
        motions
            .iter()
            .find(|m| m.side == side)
            .map_or(setup.initial.of(side), |m| {
                m.path.positions[0].as_slice().try_into().expect("7 joints")
            })
    };
    let to = Initial {
        left: first(Side::Left),
        right: first(Side::Right),
    };
    let period_s = motions[0]
        .path
        .stamps
        .get(1)
        .map_or(DEFAULT_PERIOD_S, |t1| t1 - motions[0].path.stamps[0]);
    Approach::plan(setup.initial, to, chains, period_s)
}

/// Stretches the robot's clock over every motion that would exceed a joint speed limit (see [`timing`]).
fn slow_down(motions: &mut [ArmMotion]) -> Result<(), RobotError> {
    let intervals: Vec<(f64, f64, f64)> = motions
        .iter()
        .map(|m| {
            let needed = m.path.slowdown_needed();
            let factor = if needed > 1.0 {
                needed / SLOWED_PEAK_SHARE
            } else {
                1.0
            };
            let (first, last) = (m.stamps_ns[0], *m.stamps_ns.last().expect("non-empty"));
            (first as f64, last as f64, factor)
        })
        .collect();
    let warp = TimeWarp::stretching(&intervals);
    if warp.is_identity() {
        return Ok(());
    }
    for m in motions {
        let before = m.stamps_ns.last().expect("non-empty") - m.stamps_ns[0];
        m.stamps_ns.iter_mut().for_each(|t| *t = warp.apply_ns(*t));
        let after = m.stamps_ns.last().expect("non-empty") - m.stamps_ns[0];
        if before > 0 && after > before {
            m.slowed_by = after as f64 / before as f64;
        }
        // The published stamps are whole nanoseconds; the velocities are computed from exactly those.
        let stamps = m.stamps_ns.iter().map(|&t| t as f64 * 1e-9).collect();
        m.path.retime(stamps).map_err(|error| RobotError::Ik {
            label: m.label.clone(),
            side: m.side,
            error,
        })?;
    }
    Ok(())
}
