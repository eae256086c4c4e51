//! A serial kinematic chain and its forward kinematics.
//!
//! The chain keeps one transform per actuated joint (the fixed joints before it folded in), so the hot path does
//! one isometry product and one axis rotation per degree of freedom and never allocates.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

/// How an actuated joint moves its child.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation by `q` radians about the axis (URDF `revolute` and `continuous`).
    Revolute,
    /// Translation by `q` metres along the axis.
    Prismatic,
}

/// Position and velocity limits of an actuated joint; infinite where the URDF gives none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest joint value, in rad (m for a prismatic joint); `-inf` for a continuous joint.
    pub lower: f64,
    /// Highest joint value, in rad (m for a prismatic joint); `+inf` for a continuous joint.
    pub upper: f64,
    /// Speed limit in rad/s (or m/s).
    pub velocity: f64,
}

impl JointLimits {
    /// True if `q` lies in `[lower, upper]` (limits included).
    pub fn contains(&self, q: f64) -> bool {
        (self.lower..=self.upper).contains(&q)
    }
    /// `q` moved to the nearest value within `[lower, upper]`.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }
}

/// An actuated joint of a chain.
#[derive(Debug, Clone)]
pub struct ChainJoint {
    /// The URDF joint's name.
    pub name: String,
    /// Whether it rotates or slides.
    pub kind: JointKind,
    /// Unit axis in the joint's own frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position and speed limits from the URDF.
    pub limits: JointLimits,
    /// From the frame after the previous actuated joint (or the chain base) to this joint's frame at q = 0,
    /// with any fixed joints in between folded in.
    pub(crate) origin: Isometry3<f64>,
}

/// A link on the chain's path (including links behind fixed joints), for publishing every frame on `/tf`.
#[derive(Debug, Clone)]
pub struct ChainLink {
    /// The URDF link's name.
    pub name: String,
    /// The link it hangs from (the chain's base for the first link).
    pub parent: String,
    /// The URDF joint between the parent and this link (fixed or actuated).
    pub joint: String,
    /// How many actuated joints lie between the base and this link.
    pub(crate) actuated_before: usize,
    /// From the frame after those joints to this link.
    pub(crate) offset: Isometry3<f64>,
}

/// A joint vector of the wrong length.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("chain `{base}` -> `{tip}` has {expected} actuated joints, got {got} joint values")]
pub struct DofMismatch {
    /// The chain's base link.
    pub base: String,
    /// The chain's tip link.
    pub tip: String,
    /// The chain's number of actuated joints.
    pub expected: usize,
    /// The number of joint values given.
    pub got: usize,
}

/// A point the chain's tip can never get further from than `radius`: the tip is within the sum of the lengths
/// of the links after the first joint, measured from that joint's origin (which no joint moves).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachBound {
    /// The first actuated joint's origin in the base frame (the tip, for a chain without actuated joints).
    pub center: Point3<f64>,
    /// The largest possible distance of the tip from `center`, in metres.
    pub radius: f64,
}

/// The serial chain from a base link to a tip link of a URDF; build it with [`crate::Urdf::chain`].
#[derive(Debug, Clone)]
pub struct Chain {
    base: String,
    tip: String,
    joints: Vec<ChainJoint>,
    links: Vec<ChainLink>,
    tip_offset: Isometry3<f64>,
}

/// A joint axis in the base frame: the joint frame's origin and its axis direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct WorldAxis {
    pub origin: Point3<f64>,
    pub direction: Vector3<f64>,
    pub kind: JointKind,
}

impl Chain {
    pub(crate) fn new(
        base: String,
        tip: String,
        joints: Vec<ChainJoint>,
        links: Vec<ChainLink>,
        tip_offset: Isometry3<f64>,
    ) -> Self {
        Self {
            base,
            tip,
            joints,
            links,
            tip_offset,
        }
    }

    /// The base link's name: the frame poses are given in.
    pub fn base(&self) -> &str {
        &self.base
    }
    /// The tip link's name: the frame [`Chain::tip_pose`] gives.
    pub fn tip(&self) -> &str {
        &self.tip
    }
    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
    /// The actuated joints from base to tip: the order of every joint vector `q`.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }
    /// The actuated joints' names, in [`Chain::joints`] order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }
    /// Every link from the base (exclusive) to the tip (inclusive), in path order.
    pub fn links(&self) -> &[ChainLink] {
        &self.links
    }

    /// Clamps every joint value into its limits, in place.
    pub fn clamp(&self, q: &mut [f64]) {
        for (v, j) in q.iter_mut().zip(&self.joints) {
            *v = j.limits.clamp(*v);
        }
    }

    /// True if every joint value lies within its limits.
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof()
            && q.iter()
                .zip(&self.joints)
                .all(|(v, j)| j.limits.contains(*v))
    }

    pub(crate) fn check(&self, q: &[f64]) -> Result<(), DofMismatch> {
        if q.len() == self.dof() {
            Ok(())
        } else {
            Err(DofMismatch {
                base: self.base.clone(),
                tip: self.tip.clone(),
                expected: self.dof(),
                got: q.len(),
            })
        }
    }

    /// The tip's pose in the base frame.
    pub fn tip_pose(&self, q: &[f64]) -> Result<Isometry3<f64>, DofMismatch> {
        self.check(q)?;
        let mut frame = Isometry3::identity();
        for (joint, &v) in self.joints.iter().zip(q) {
            frame = frame * joint.origin * motion(joint, v);
        }
        Ok(frame * self.tip_offset)
    }

    /// The pose of every link of [`Chain::links`] in the base frame, written into `out` (no allocation).
    pub fn link_poses_into(
        &self,
        q: &[f64],
        out: &mut [Isometry3<f64>],
    ) -> Result<(), DofMismatch> {
        self.check(q)?;
        let mut frame = Isometry3::identity();
        let mut done = 0;
        for (link, pose) in self.links.iter().zip(out.iter_mut()) {
            while done < link.actuated_before {
                let joint = &self.joints[done];
                frame = frame * joint.origin * motion(joint, q[done]);
                done += 1;
            }
            *pose = frame * link.offset;
        }
        Ok(())
    }

    /// The pose of every link of [`Chain::links`] in the base frame.
    pub fn link_poses(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>, DofMismatch> {
        let mut out = vec![Isometry3::identity(); self.links.len()];
        self.link_poses_into(q, &mut out)?;
        Ok(out)
    }

    /// Every link's pose relative to the link it hangs from (the first link's relative to the base), written into
    /// `out`: one `TransformStamped` per URDF joint, parent -> child, as `/tf` carries them.
    pub fn joint_transforms_into(
        &self,
        q: &[f64],
        out: &mut [Isometry3<f64>],
    ) -> Result<(), DofMismatch> {
        self.link_poses_into(q, out)?;
        // Links are in path order, so each link's parent is the entry before it; walk backwards to reuse `out`.
        for k in (1..out.len().min(self.links.len())).rev() {
            out[k] = out[k - 1].inv_mul(&out[k]);
        }
        Ok(())
    }

    /// Forward kinematics for the Jacobian: every joint axis in the base frame, and the tip pose. `q` must have
    /// `dof()` entries and `axes` room for them (callers inside the crate guarantee both).
    pub(crate) fn axes_and_tip(&self, q: &[f64], axes: &mut [WorldAxis]) -> Isometry3<f64> {
        let mut frame = Isometry3::identity();
        for ((joint, &v), axis) in self.joints.iter().zip(q).zip(axes.iter_mut()) {
            let at = frame * joint.origin;
            *axis = WorldAxis {
                origin: Point3::from(at.translation.vector),
                direction: at.rotation * joint.axis.into_inner(),
                kind: joint.kind,
            };
            frame = at * motion(joint, v);
        }
        frame * self.tip_offset
    }

    /// An upper bound on how far the tip can be from the first joint's origin (see [`ReachBound`]).
    pub fn reach_bound(&self) -> ReachBound {
        let Some(first) = self.joints.first() else {
            let tip = self.tip_offset.translation.vector;
            return ReachBound {
                center: Point3::from(tip),
                radius: 0.0,
            };
        };
        let center = Point3::from(first.origin.translation.vector);
        let mut radius: f64 = self.joints[1..]
            .iter()
            .map(|j| j.origin.translation.vector.norm())
            .sum();
        radius += self.tip_offset.translation.vector.norm();
        // A prismatic joint adds its travel along the axis.
        radius += self
            .joints
            .iter()
            .filter(|j| j.kind == JointKind::Prismatic)
            .map(|j| j.limits.lower.abs().max(j.limits.upper.abs()))
            .sum::<f64>();
        ReachBound { center, radius }
    }
}

fn motion(joint: &ChainJoint, q: f64) -> Isometry3<f64> {
    match joint.kind {
        JointKind::Revolute => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&joint.axis, q),
        ),
        JointKind::Prismatic => Isometry3::from_parts(
            Translation3::from(joint.axis.into_inner() * q),
            UnitQuaternion::identity(),
        ),
    }
}
