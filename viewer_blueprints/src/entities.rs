//! The entity tree and timelines every cdsp recording uses. The stages log to these paths and the
//! layouts in [`crate::layouts`] point their views at them, so both sides name them in one place.
//!
//! Conventions: right-handed, z up, metres (2-D benchmarks such as LASA keep their own units with z = 0).

/// Root of everything spatial; carries `ViewCoordinates::RIGHT_HAND_Z_UP`.
pub const WORLD: &str = "world";

/// Timelines.
pub mod timelines {
    /// Time since the start of a demonstration or recording (a duration timeline, seconds).
    pub const SAMPLE_TIME: &str = "sample_time";
    /// Integration step of a rollout (a sequence timeline).
    pub const STEP: &str = "step";
    /// Training iteration (a sequence timeline).
    pub const ITERATION: &str = "iteration";
    /// The robot's clock (a duration timeline, seconds): the stamps of its published joint states, from the
    /// start of the approach; task segments follow one another on it, slowed ones stretched.
    pub const ROBOT_TIME: &str = "robot_time";
}

// --- ingest -------------------------------------------------------------------------------------

/// Raw skeleton: one `Points3D` batch of all tracked joints per sample time.
pub const SKELETON_JOINTS: &str = "world/skeleton/joints";
/// Raw skeleton: one `LineStrips3D` batch of bones per sample time.
pub const SKELETON_BONES: &str = "world/skeleton/bones";
/// The joint demonstrations are cut from, over time.
pub const SELECTED_JOINT: &str = "world/skeleton/selected";
/// Where tracking of the selected joint was lost (line segments across each gap).
pub const GAPS: &str = "world/gaps";
/// Demonstration starts and ends found by segmentation.
pub const SEGMENT_BOUNDARIES: &str = "world/segments";
/// Parent of the per-demonstration entities.
pub const DEMOS: &str = "world/demos";
/// Speed plots (one series per demonstration).
pub const SPEED_PLOTS: &str = "plots/speed";
/// Markdown summary of what was ingested.
pub const INGEST_SUMMARY: &str = "ingest/summary";

/// Demonstration `k`: its whole path (static line strip).
pub fn demo_path(k: usize) -> String {
    format!("{DEMOS}/{k}/path")
}
/// Demonstration `k`: its position over sample time.
pub fn demo_position(k: usize) -> String {
    format!("{DEMOS}/{k}/position")
}
/// Demonstration `k`: its velocity arrow over sample time.
pub fn demo_velocity(k: usize) -> String {
    format!("{DEMOS}/{k}/velocity")
}
/// Demonstration `k`: coordinate `c` of a joint-space state over sample time.
pub fn demo_coordinate(k: usize, c: usize) -> String {
    format!("{DEMOS}/{k}/coordinate/{c}")
}
/// Demonstration `k`: its speed series.
pub fn demo_speed(k: usize) -> String {
    format!("{SPEED_PLOTS}/demo_{k}")
}

// --- learn --------------------------------------------------------------------------------------

/// Training objective per iteration.
pub const OBJECTIVE: &str = "training/objective";
/// Data (velocity-fit) error per iteration.
pub const DATA_ERROR: &str = "training/data_error";
/// Certificate margin per iteration (the largest eigenvalue that must be negative: < 0 is certified).
pub const MARGIN: &str = "training/margin";
/// The learned vector field, as arrows on a grid or slice.
pub const VECTOR_FIELD: &str = "world/field";
/// The goal (attractor).
pub const GOAL: &str = "world/goal";
/// Markdown document describing the certificate.
pub const CERTIFICATE: &str = "learn/certificate";

// --- replay -------------------------------------------------------------------------------------

/// Parent of the rollout entities.
pub const ROLLOUTS: &str = "world/rollouts";
/// Heads of all rollouts (one point per rollout) at each step.
pub const ROLLOUT_HEADS: &str = "world/rollouts/heads";
/// Obstacles: one entity per obstacle below this.
pub const OBSTACLES: &str = "world/obstacles";
/// Perturbation events: the jump of the state as an arrow, at the step it happens.
pub const PERTURBATIONS: &str = "world/perturbations";
/// Text log of events (perturbations, stalls).
pub const EVENTS: &str = "replay/events";
/// Markdown table of per-rollout results.
pub const REPLAY_SUMMARY: &str = "replay/summary";

/// Piece `j` of every rollout's trail: the strip from step `j * stride` to `(j + 1) * stride`,
/// logged at the step where it ends. In the viewer each piece appears when the time cursor reaches
/// its step and stays (latest-at), so the union is a line strip that grows with the cursor while
/// storing every point only once.
pub fn rollout_trail(j: usize) -> String {
    format!("{ROLLOUTS}/trail/{j:05}")
}
/// Obstacle `i` (its body).
pub fn obstacle(i: usize) -> String {
    format!("{OBSTACLES}/{i}")
}
/// Obstacle `i`'s region of influence.
pub fn obstacle_influence(i: usize) -> String {
    format!("{OBSTACLES}/{i}/influence")
}

// --- robot --------------------------------------------------------------------------------------

/// The robot's links (transforms, meshes) live below this.
pub const ROBOT: &str = "world/robot";
/// Joint-angle plots (one series per joint).
pub const JOINT_PLOTS: &str = "robot/joints";

// --- replay in joint space (without a robot) ----------------------------------------------------------

/// A joint-space replay's coordinates over time: the demonstrations and the rollouts, each from its own start.
pub const COORDINATE_PLOTS: &str = "plots/coordinates";
/// Coordinate `c` (a joint) of demonstration `k` over `sample_time` from the demonstration's start.
pub fn coordinate_of_demo(c: usize, k: usize) -> String {
    format!("{COORDINATE_PLOTS}/{c}/demo_{k}")
}
/// Coordinate `c` (a joint) of rollout `k` over `sample_time` from the rollout's start.
pub fn coordinate_of_rollout(c: usize, k: usize) -> String {
    format!("{COORDINATE_PLOTS}/{c}/rollout_{k}")
}
/// Markdown report of the robot run (per motion: IK error, joint speeds, reach, slowing).
pub const ROBOT_REPORT: &str = "robot/report";

/// Joint angle series of `joint` (e.g. `left_s0`).
pub fn joint_angle(joint: &str) -> String {
    format!("{JOINT_PLOTS}/{joint}")
}
/// The lower and upper limit of `joint`, drawn as two constant lines next to its series.
pub fn joint_limits(joint: &str) -> String {
    format!("{JOINT_PLOTS}/{joint}/limits")
}
