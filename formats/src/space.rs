//! [`StateSpace`]: what the numbers of a state mean — a Cartesian position, or a robot's joint configuration
//! with the joints' names and units. It travels from ingest through the model file to replay, so that every
//! stage can name the coordinates (and replay can publish `sensor_msgs/JointState` with the right names).

use serde::{Deserialize, Serialize};

/// The unit of one joint's position: radians for revolute and continuous joints, metres for prismatic ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointUnit {
    /// A revolute or continuous joint.
    Radian,
    /// A prismatic joint.
    Metre,
}

impl JointUnit {
    /// The unit's symbol (`rad`, `m`).
    pub fn symbol(self) -> &'static str {
        match self {
            JointUnit::Radian => "rad",
            JointUnit::Metre => "m",
        }
    }
}

/// One coordinate of a joint-space state.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Joint {
    /// The joint's name as the robot publishes it (`right_s0`).
    pub name: String,
    /// Its position's unit.
    pub unit: JointUnit,
}

/// What a state's coordinates are.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StateSpace {
    /// Positions in a frame (metres, or the source's units for planar benchmarks): what every file before
    /// joint space held, and so what a record without a `space` means.
    #[default]
    Cartesian,
    /// A joint configuration, one coordinate per joint in this order.
    Joints {
        /// The joints, in the order of the state's coordinates.
        joints: Vec<Joint>,
    },
}

impl StateSpace {
    /// Whether this is [`StateSpace::Cartesian`] (records omit the field then, so older files keep their bytes).
    pub fn is_cartesian(&self) -> bool {
        matches!(self, StateSpace::Cartesian)
    }

    /// The joints of a joint space (empty for Cartesian).
    pub fn joints(&self) -> &[Joint] {
        match self {
            StateSpace::Cartesian => &[],
            StateSpace::Joints { joints } => joints,
        }
    }

    /// The joints' names, in order (empty for Cartesian).
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints().iter().map(|j| j.name.as_str()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spaces_round_trip_and_cartesian_is_the_default() {
        let joints = StateSpace::Joints {
            joints: vec![
                Joint {
                    name: "right_s0".into(),
                    unit: JointUnit::Radian,
                },
                Joint {
                    name: "slider".into(),
                    unit: JointUnit::Metre,
                },
            ],
        };
        let text = serde_json::to_string(&joints).unwrap();
        assert_eq!(
            text,
            r#"{"kind":"joints","joints":[{"name":"right_s0","unit":"radian"},{"name":"slider","unit":"metre"}]}"#
        );
        assert_eq!(serde_json::from_str::<StateSpace>(&text).unwrap(), joints);
        assert_eq!(joints.joint_names(), ["right_s0", "slider"]);
        assert!(StateSpace::default().is_cartesian());
        assert!(StateSpace::Cartesian.joints().is_empty());
    }
}
