//! Setting the robot up from the command line's choices: which arm, which URDF, the person → robot frame,
//! the initial configuration and the IK options. Everything here fails before any motion is generated.

use robot::baxter::{self, ArmError, Side, UnknownArm};
use robot::{AxisTask, Frame, FrameError, IkOptions, Urdf, UrdfError};
use serde::Serialize;
use std::path::Path;
use std::str::FromStr;
use thiserror::Error;

use super::Timing;

/// Both arms' configurations before the first motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Initial {
    /// The left arm's joint positions (rad), SDK order s0, s1, e0, e1, w0, w1, w2.
    pub left: [f64; 7],
    /// The right arm's joint positions (rad), same order.
    pub right: [f64; 7],
}

/// An `--initial` value that is neither a known name nor 7 or 14 numbers.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("initial configuration `{given}`: {why}; give `neutral`, 7 numbers (left arm, in SDK order s0,s1,e0,e1,w0,w1,w2; the right arm mirrors it) or 14 (left then right)")]
pub struct BadInitial {
    /// The value as given.
    pub given: String,
    /// What is wrong with it.
    pub why: String,
}

impl Initial {
    /// The SDK's neutral pose on both arms.
    pub fn neutral() -> Self {
        Self::mirrored(baxter::NEUTRAL)
    }
    /// `left` on the left arm and its mirror image on the right.
    pub fn mirrored(left: [f64; 7]) -> Self {
        Self {
            left,
            right: baxter::mirror(&left),
        }
    }
    /// The configuration of the `side` arm.
    pub fn of(&self, side: Side) -> [f64; 7] {
        match side {
            Side::Left => self.left,
            Side::Right => self.right,
        }
    }
}

impl FromStr for Initial {
    type Err = BadInitial;
    fn from_str(s: &str) -> Result<Self, BadInitial> {
        let bad = |why: String| BadInitial {
            given: s.to_string(),
            why,
        };
        if s.trim() == "neutral" {
            return Ok(Self::neutral());
        }
        let values = s
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(format!("{:?} is not a finite number", x.trim())))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let arm = |v: &[f64]| -> [f64; 7] { v.try_into().expect("slice of 7") };
        match values.len() {
            7 => Ok(Self::mirrored(arm(&values))),
            14 => Ok(Self {
                left: arm(&values[..7]),
                right: arm(&values[7..]),
            }),
            n => Err(bad(format!("{n} numbers"))),
        }
    }
}

/// How the robot follows the replay.
#[derive(Debug, Clone)]
pub struct RobotSetup {
    /// The robot's URDF (the bundled Baxter one unless a file is given).
    pub urdf: Urdf,
    /// Person (model) frame → robot base frame.
    pub frame: Frame,
    /// Only this arm moves (task segments of the other arm are left out); rollouts that name no arm move it.
    /// `None`: each task segment moves its own arm, and rollouts without an arm move the left one.
    pub arm: Option<Side>,
    /// Both arms' configurations before the approach.
    pub initial: Initial,
    /// The inverse kinematics options (with a pointing-down gripper task if asked for).
    pub ik: IkOptions,
    /// Whether motions are slowed to the joint speed limits.
    pub timing: Timing,
}

/// The person → robot transform used when no `--frame` is given: the one for the bundled sample.
pub const SAMPLE_FRAME: &str = include_str!("../../../sample_logs/robot_from_person.toml");

/// Why the robot could not be set up from the command line's choices.
#[derive(Debug, Error)]
pub enum SetupError {
    /// The arm name is neither `left` nor `right`.
    #[error(transparent)]
    Arm(#[from] UnknownArm),
    /// The URDF file cannot be read or parsed.
    #[error("URDF {path}: {error}")]
    Urdf {
        /// The URDF file.
        path: String,
        /// What went wrong.
        error: UrdfError,
    },
    /// The frame file cannot be read or parsed, or is not a rigid transform.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// The `--initial` value is not understood.
    #[error(transparent)]
    Initial(#[from] BadInitial),
    /// The URDF lacks one of Baxter's arm chains.
    #[error("URDF {path}: {error}")]
    Chain {
        /// The URDF file, or `(bundled Baxter)`.
        path: String,
        /// Which chain is wrong.
        error: ArmError,
    },
}

impl RobotSetup {
    /// Baxter's setup from names and files: `arm` (`left`/`right`, or both), a URDF (the bundled one if
    /// `None`), a frame file (the sample's if `None`), an `--initial` value, whether the gripper must also
    /// point down, and whether too fast motions are slowed down.
    pub fn load(
        arm: Option<&str>,
        urdf: Option<&Path>,
        frame: Option<&Path>,
        initial: &str,
        pointing_down: bool,
        timing: Timing,
    ) -> Result<Self, SetupError> {
        let arm = arm.map(str::parse::<Side>).transpose()?;
        let (urdf, urdf_name) = match urdf {
            Some(path) => (
                Urdf::from_file(path).map_err(|error| SetupError::Urdf {
                    path: path.display().to_string(),
                    error,
                })?,
                path.display().to_string(),
            ),
            None => (baxter::bundled_urdf(), "(bundled Baxter)".to_string()),
        };
        // Fail before any motion is generated if the URDF lacks an arm.
        for side in Side::BOTH {
            baxter::arm_chain(&urdf, side).map_err(|error| SetupError::Chain {
                path: urdf_name.clone(),
                error,
            })?;
        }
        let frame = match frame {
            Some(path) => Frame::load(path)?,
            None => Frame::from_toml(
                SAMPLE_FRAME,
                Path::new("sample_logs/robot_from_person.toml"),
            )?,
        };
        let initial: Initial = initial.parse()?;
        let ik = IkOptions {
            orientation: pointing_down.then(AxisTask::pointing_down),
            ..IkOptions::default()
        };
        Ok(Self {
            urdf,
            frame,
            arm,
            initial,
            ik,
            timing,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_configurations_parse_and_mirror() {
        assert_eq!("neutral".parse::<Initial>().unwrap(), Initial::neutral());
        let q = "0.1,-0.2,0.3,1.0,-0.5,0.6,0.7".parse::<Initial>().unwrap();
        assert_eq!(q.left, [0.1, -0.2, 0.3, 1.0, -0.5, 0.6, 0.7]);
        assert_eq!(q.right, [-0.1, -0.2, -0.3, 1.0, 0.5, 0.6, -0.7]);
        let both: Vec<String> = (0..14).map(|k| (k as f64 / 10.0).to_string()).collect();
        let q = both.join(",").parse::<Initial>().unwrap();
        assert_eq!(q.right[0], 0.7);
        for bad in ["", "1,2", "a,b,c,d,e,f,g", "0,0,0,0,0,0,NaN", "home"] {
            assert!(bad.parse::<Initial>().is_err(), "{bad:?} accepted");
        }
    }
}
