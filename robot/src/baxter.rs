//! Rethink Robotics' Baxter: joint names in SDK order, the neutral pose, left↔right mirroring, the comfortable
//! working box and the arm chains of the bundled URDF (`robot/urdf/baxter.urdf`, written from docs/robot.md, "Baxter facts") or of a
//! user's URDF with the same link and joint names (e.g. Rethink's own).

use std::fmt;
use std::str::FromStr;

use nalgebra::Point3;

use crate::chain::Chain;
use crate::reach::WorkBox;
use crate::urdf::{Urdf, UrdfError};

/// The bundled kinematic URDF with primitive geometry.
pub const URDF: &str = include_str!("../urdf/baxter.urdf");

/// The link all arm chains start from (the torso frame: x forward, y left, z up).
pub const BASE_LINK: &str = "base";

/// Joint suffixes in SDK order (shoulder, elbow, wrist).
pub const JOINTS: [&str; 7] = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"];

/// The SDK's neutral pose for either arm (the right arm's mirror of it is the same vector: its twist joints are 0).
pub const NEUTRAL: [f64; 7] = [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0];

/// An arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left arm (joints `left_*`, +y side of the base).
    Left,
    /// The right arm (joints `right_*`, −y side of the base).
    Right,
}

/// An arm name other than `left` / `right`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown Baxter arm `{0}`; arms are: left, right")]
pub struct UnknownArm(pub String);

impl FromStr for Side {
    type Err = UnknownArm;
    fn from_str(s: &str) -> Result<Self, UnknownArm> {
        match s {
            "left" => Ok(Side::Left),
            "right" => Ok(Side::Right),
            _ => Err(UnknownArm(s.to_string())),
        }
    }
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.prefix())
    }
}

impl Side {
    /// Both arms, left first (the order of [`all_joint_names`]).
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// `left` or `right`: the arm's name and the prefix of its joint and link names.
    pub fn prefix(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
    /// The opposite arm.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
    /// `left_s0` ... `left_w2` (or `right_...`), the names `sensor_msgs/JointState` carries.
    pub fn joint_names(self) -> [String; 7] {
        JOINTS.map(|j| format!("{}_{j}", self.prefix()))
    }
    /// The wrist flange link (the DH table's last frame).
    pub fn hand_link(self) -> String {
        format!("{}_hand", self.prefix())
    }
    /// The gripper's end point (`hand` + 0.025 m along its z): the tip IK places on targets.
    pub fn gripper_link(self) -> String {
        format!("{}_gripper", self.prefix())
    }
    /// The comfortable working box (base frame): x 0.40..0.80, |y| 0..0.70 on the arm's side, z −0.20..0.30.
    pub fn working_box(self) -> WorkBox {
        let (y0, y1) = match self {
            Side::Left => (0.0, 0.70),
            Side::Right => (-0.70, 0.0),
        };
        WorkBox {
            min: Point3::new(0.40, y0, -0.20),
            max: Point3::new(0.80, y1, 0.30),
        }
    }
}

/// Both arms' joint names, left then right: the layout of cdsp's `/robot/joint_states`.
pub fn all_joint_names() -> Vec<String> {
    Side::BOTH.iter().flat_map(|s| s.joint_names()).collect()
}

/// Maps a configuration of one arm to the mirrored configuration of the other (the arms are mirror images in the
/// base's x-z plane): the twist joints s0, e0, w0, w2 change sign, the bend joints s1, e1, w1 do not.
pub fn mirror(q: &[f64; 7]) -> [f64; 7] {
    [-q[0], q[1], -q[2], q[3], -q[4], q[5], -q[6]]
}

/// A URDF whose chain for an arm does not have Baxter's seven joints.
#[derive(Debug, thiserror::Error)]
pub enum ArmError {
    /// The URDF has no chain from the base to the arm's tip link.
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// The chain exists but its actuated joints are not the arm's seven, in SDK order.
    #[error(
        "the chain `{BASE_LINK}` -> `{tip}` does not have Baxter's {side} arm joints {:?} in order; it has {found:?}",
        side.joint_names()
    )]
    WrongJoints {
        /// The arm asked for.
        side: Side,
        /// The chain's tip link.
        tip: String,
        /// The actuated joints the chain has, base to tip.
        found: Vec<String>,
    },
}

/// The bundled URDF, parsed.
pub fn bundled_urdf() -> Urdf {
    Urdf::parse(URDF).expect("the bundled Baxter URDF parses (tested)")
}

/// The chain `base` -> `<side>_<tip>` of `urdf`, checked to carry the arm's seven joints in SDK order.
fn arm_chain_to(urdf: &Urdf, side: Side, tip: &str) -> Result<Chain, ArmError> {
    let chain = urdf.chain(BASE_LINK, tip)?;
    if chain.joint_names() != side.joint_names() {
        return Err(ArmError::WrongJoints {
            side,
            tip: tip.to_string(),
            found: chain.joint_names(),
        });
    }
    Ok(chain)
}

/// The chain from the base to the arm's gripper end point (the IK tip).
pub fn arm_chain(urdf: &Urdf, side: Side) -> Result<Chain, ArmError> {
    arm_chain_to(urdf, side, &side.gripper_link())
}

/// The chain from the base to the arm's hand (wrist flange), whose pose the DH table describes.
pub fn hand_chain(urdf: &Urdf, side: Side) -> Result<Chain, ArmError> {
    arm_chain_to(urdf, side, &side.hand_link())
}
