//! Reading URDF robot descriptions and extracting serial chains from them.
//!
//! Parsing is `urdf-rs`; this module only adds what kinematics needs: a link tree with clear errors, and the
//! serial chain between two links with fixed joints folded into their neighbours. Mesh file names
//! (`package://...`) are kept as text and never resolved, so descriptions that reference meshes we do not have
//! (Rethink's Baxter URDF) load fine.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::chain::{Chain, ChainJoint, ChainLink, JointKind, JointLimits};

/// Why a URDF could not be read or does not hold the requested chain.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read.
    #[error("cannot read URDF {path}: {source}")]
    Read {
        /// The URDF file.
        path: PathBuf,
        /// What reading it reported.
        source: std::io::Error,
    },
    /// `urdf-rs` rejected the XML; the text is its message.
    #[error("not a valid URDF: {0}")]
    Parse(String),
    /// A base or tip link asked for is not in the description.
    #[error("URDF has no link `{link}`; links are: {}", available.join(", "))]
    MissingLink {
        /// The link asked for.
        link: String,
        /// Every link of the description, in file order.
        available: Vec<String>,
    },
    /// A link is the child of two joints, or walking up from the tip does not end (a cycle).
    #[error("URDF is not a tree: link `{link}` is the child of several joints ({})", joints.join(", "))]
    NotATree {
        /// The link with more than one parent joint.
        link: String,
        /// The joints found with it as child.
        joints: Vec<String>,
    },
    /// `base` is not an ancestor of `tip`, so no serial chain runs from one to the other.
    #[error(
        "no serial chain from `{base}` to `{tip}`: `{base}` is not an ancestor of `{tip}` (a chain must run from a \
         link down to one of its descendants); the ancestors of `{tip}` are: {}",
        if ancestors.is_empty() { "none (it is a root)".to_string() } else { ancestors.join(", ") }
    )]
    NoChain {
        /// The base link asked for.
        base: String,
        /// The tip link asked for.
        tip: String,
        /// The tip's ancestors, from its parent up to the root.
        ancestors: Vec<String>,
    },
    /// A joint on the chain is of a type other than revolute, continuous, prismatic or fixed (floating, planar).
    #[error("joint `{joint}` on the chain is {kind}, which serial-chain kinematics does not support (use revolute, continuous, prismatic or fixed)")]
    UnsupportedJoint {
        /// The joint's name.
        joint: String,
        /// Its URDF type, in lower case.
        kind: String,
    },
    /// A joint on the chain has a non-finite origin or axis, a zero axis, or limits that do not form a range.
    #[error("joint `{joint}`: {reason}")]
    BadJoint {
        /// The joint's name.
        joint: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// A parsed URDF together with its source text (replay publishes the text on `/robot_description`).
#[derive(Debug, Clone)]
pub struct Urdf {
    text: String,
    robot: urdf_rs::Robot,
}

impl Urdf {
    /// Parses URDF XML text.
    pub fn parse(text: &str) -> Result<Self, UrdfError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse(e.to_string()))?;
        Ok(Self {
            text: text.to_string(),
            robot,
        })
    }

    /// Reads and parses a URDF file.
    pub fn from_file(path: &Path) -> Result<Self, UrdfError> {
        let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text)
    }

    /// The XML text as read.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The parsed description (links with their geometry and materials, joints), for renderers.
    pub fn robot(&self) -> &urdf_rs::Robot {
        &self.robot
    }

    /// Link names in file order.
    pub fn link_names(&self) -> Vec<String> {
        self.robot.links.iter().map(|l| l.name.clone()).collect()
    }

    /// The serial chain from link `base` down to link `tip`. Fixed joints are folded into the transforms of their
    /// neighbours; every link on the path (with its pose offset) is kept for `/tf`.
    pub fn chain(&self, base: &str, tip: &str) -> Result<Chain, UrdfError> {
        for link in [base, tip] {
            if !self.robot.links.iter().any(|l| l.name == link) {
                return Err(UrdfError::MissingLink {
                    link: link.to_string(),
                    available: self.link_names(),
                });
            }
        }
        let parent_joint = self.parent_joints()?;
        // Walk up from the tip; the number of joints bounds the walk, so a cyclic file cannot loop forever.
        let mut path = Vec::new();
        let mut ancestors = Vec::new();
        let mut link = tip;
        while link != base {
            let Some(&j) = parent_joint.get(link) else {
                return Err(UrdfError::NoChain {
                    base: base.to_string(),
                    tip: tip.to_string(),
                    ancestors,
                });
            };
            let joint = &self.robot.joints[j];
            if path.len() > self.robot.joints.len() {
                return Err(UrdfError::NotATree {
                    link: link.to_string(),
                    joints: vec![joint.name.clone()],
                });
            }
            path.push(joint);
            link = &joint.parent.link;
            ancestors.push(link.to_string());
        }
        path.reverse();
        build_chain(base, tip, &path)
    }

    /// For every link that is a joint's child, the index of that joint.
    fn parent_joints(&self) -> Result<HashMap<&str, usize>, UrdfError> {
        let mut parent = HashMap::new();
        for (i, joint) in self.robot.joints.iter().enumerate() {
            if let Some(previous) = parent.insert(joint.child.link.as_str(), i) {
                return Err(UrdfError::NotATree {
                    link: joint.child.link.clone(),
                    joints: vec![self.robot.joints[previous].name.clone(), joint.name.clone()],
                });
            }
        }
        Ok(parent)
    }
}

fn build_chain(base: &str, tip: &str, path: &[&urdf_rs::Joint]) -> Result<Chain, UrdfError> {
    let mut joints = Vec::new();
    let mut links = Vec::new();
    // Transform from the frame after the last actuated joint (or the base) to the current link.
    let mut since_actuated = Isometry3::identity();
    for joint in path {
        let origin = origin(joint)?;
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                Some(JointKind::Revolute)
            }
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            ref other => {
                return Err(UrdfError::UnsupportedJoint {
                    joint: joint.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        match kind {
            None => since_actuated *= origin,
            Some(kind) => {
                joints.push(ChainJoint {
                    name: joint.name.clone(),
                    kind,
                    axis: axis(joint)?,
                    limits: limits(joint)?,
                    origin: since_actuated * origin,
                });
                since_actuated = Isometry3::identity();
            }
        }
        links.push(ChainLink {
            name: joint.child.link.clone(),
            parent: joint.parent.link.clone(),
            joint: joint.name.clone(),
            actuated_before: joints.len(),
            offset: since_actuated,
        });
    }
    Ok(Chain::new(
        base.to_string(),
        tip.to_string(),
        joints,
        links,
        since_actuated,
    ))
}

fn bad(joint: &urdf_rs::Joint, reason: impl Into<String>) -> UrdfError {
    UrdfError::BadJoint {
        joint: joint.name.clone(),
        reason: reason.into(),
    }
}

fn origin(joint: &urdf_rs::Joint) -> Result<Isometry3<f64>, UrdfError> {
    let [x, y, z] = joint.origin.xyz.0;
    let [roll, pitch, yaw] = joint.origin.rpy.0;
    if ![x, y, z, roll, pitch, yaw].iter().all(|v| v.is_finite()) {
        return Err(bad(joint, "origin xyz/rpy is not finite"));
    }
    // URDF rpy is extrinsic x-y-z, i.e. R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's convention.
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    ))
}

fn axis(joint: &urdf_rs::Joint) -> Result<Unit<Vector3<f64>>, UrdfError> {
    let v = Vector3::from(joint.axis.xyz.0);
    if !v.iter().all(|c| c.is_finite()) {
        return Err(bad(joint, "axis is not finite"));
    }
    Unit::try_new(v, 1e-12).ok_or_else(|| bad(joint, "axis is the zero vector"))
}

fn limits(joint: &urdf_rs::Joint) -> Result<JointLimits, UrdfError> {
    let l = &joint.limit;
    // A velocity of 0 is urdf-rs's default for an omitted attribute: no known limit.
    let velocity = if l.velocity > 0.0 {
        l.velocity
    } else {
        f64::INFINITY
    };
    if joint.joint_type == urdf_rs::JointType::Continuous {
        return Ok(JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity,
        });
    }
    if l.lower.is_nan() || l.upper.is_nan() || l.lower > l.upper {
        return Err(bad(
            joint,
            format!(
                "limits lower {} upper {} do not form a range",
                l.lower, l.upper
            ),
        ));
    }
    Ok(JointLimits {
        lower: l.lower,
        upper: l.upper,
        velocity,
    })
}
