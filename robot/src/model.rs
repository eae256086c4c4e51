//! The robots cdsp knows by name (`--robot <name>`).

use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotModel {
    Baxter,
}

/// A robot name cdsp has no model for.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown robot `{name}`; known robots are: {known}", name = .0, known = RobotModel::NAMES.join(", "))]
pub struct UnknownRobot(pub String);

impl RobotModel {
    pub const NAMES: [&'static str; 1] = ["baxter"];
}

impl FromStr for RobotModel {
    type Err = UnknownRobot;
    fn from_str(s: &str) -> Result<Self, UnknownRobot> {
        match s {
            "baxter" => Ok(RobotModel::Baxter),
            _ => Err(UnknownRobot(s.to_string())),
        }
    }
}
