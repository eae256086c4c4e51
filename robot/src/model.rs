//! The robots cdsp knows by name (`--robot <name>`).

use std::str::FromStr;

/// A robot model built into cdsp; [`FromStr`] parses its `--robot` name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotModel {
    /// Rethink's Baxter, two 7-joint arms (`robot::baxter`), named `baxter`.
    Baxter,
}

/// A robot name cdsp has no model for.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown robot `{name}`; known robots are: {known}", name = .0, known = RobotModel::NAMES.join(", "))]
pub struct UnknownRobot(pub String);

impl RobotModel {
    /// Every known robot's name, as `--robot` takes it.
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
