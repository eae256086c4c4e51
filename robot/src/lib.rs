//! Serial-chain kinematics from URDF (forward kinematics and damped-least-squares IK), with a kinematic Baxter
//! model.
//!
//! ```text
//! Urdf::parse / from_file ──chain(base, tip)──▶ Chain ──tip_pose / link_poses──▶ poses (FK, /tf)
//!                                                 └──ArmSolver::solve_path(targets, stamps, start)──▶ JointPath
//! Frame (robot_from_person.toml) maps person-frame paths into the base frame; check_reach tests them first.
//! ```

pub mod baxter;
mod chain;
mod frame;
mod ik;
mod path;
mod reach;
mod urdf;

pub use chain::{Chain, ChainJoint, ChainLink, DofMismatch, JointKind, JointLimits, ReachBound};
pub use frame::{Frame, FrameError};
pub use ik::{ArmSolver, AxisTask, IkError, IkOptions, IkSolution};
pub use path::{JointPath, JointSpeed, PathReport, UnreachableSegment};
pub use reach::{check_reach, OutOfReach, ReachReport, WorkBox};
pub use urdf::{Urdf, UrdfError};
/// The parser behind [`Urdf::robot`], re-exported so renderers use the same version of its types.
pub use urdf_rs;
