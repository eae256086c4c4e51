//! Topic names and record names of the channel contract (`docs/contract.md`).

/// Positions of demonstration `k` (`geometry_msgs/msg/PointStamped`).
pub fn demo_position(k: usize) -> String {
    format!("/cdsp/demos/{k}/position")
}
/// Finite-difference velocities of demonstration `k` (`geometry_msgs/msg/Vector3Stamped`).
pub fn demo_velocity(k: usize) -> String {
    format!("/cdsp/demos/{k}/velocity")
}
/// Joint-space demonstration `k` (`sensor_msgs/msg/JointState`): per sample the joints' names, positions
/// and finite-difference velocities, in place of the position and velocity channels of Cartesian
/// demonstrations.
pub fn demo_joint_state(k: usize) -> String {
    format!("/cdsp/demos/{k}/joint_state")
}
/// Generated positions of rollout `k` (`geometry_msgs/msg/PointStamped`).
pub fn rollout_position(k: usize) -> String {
    format!("/cdsp/rollouts/{k}/position")
}
/// Generated joint states of rollout `k` of a joint-space model (`sensor_msgs/msg/JointState`: the joints'
/// names, positions and the field's velocities), in place of its position channel.
pub fn rollout_joint_state(k: usize) -> String {
    format!("/cdsp/rollouts/{k}/joint_state")
}
/// The generated path of a robot arm (`left` or `right`) mapped into the base frame: the IK targets
/// (`geometry_msgs/msg/PointStamped`).
pub fn robot_target(arm: &str) -> String {
    format!("/robot/{arm}/target")
}
/// Where a robot arm's gripper is: forward kinematics of the published joint states
/// (`geometry_msgs/msg/PointStamped`).
pub fn robot_gripper(arm: &str) -> String {
    format!("/robot/{arm}/gripper")
}
/// Parses `/cdsp/rollouts/<k>/position` into `k`.
pub fn parse_rollout_topic(topic: &str) -> Option<usize> {
    let rest = topic.strip_prefix("/cdsp/rollouts/")?;
    rest.strip_suffix("/position")?.parse().ok()
}
/// Parses `/cdsp/rollouts/<k>/joint_state` into `k`.
pub fn parse_rollout_joint_state_topic(topic: &str) -> Option<usize> {
    let rest = topic.strip_prefix("/cdsp/rollouts/")?;
    rest.strip_suffix("/joint_state")?.parse().ok()
}
/// Parses `/cdsp/demos/<k>/<what>` into `(k, what)`.
pub fn parse_demo_topic(topic: &str) -> Option<(usize, &str)> {
    let rest = topic.strip_prefix("/cdsp/demos/")?;
    let (k, what) = rest.split_once('/')?;
    Some((k.parse().ok()?, what))
}

/// Transforms (`tf2_msgs/msg/TFMessage`): the raw skeleton of demos.mcap (`--skeleton`), the robot's links in
/// rollouts.mcap.
pub const TF: &str = "/tf";
/// Obstacle markers of a replay (`visualization_msgs/msg/MarkerArray`), written only when there are obstacles.
pub const OBSTACLES: &str = "/cdsp/obstacles";
/// Goal markers of a replay (`visualization_msgs/msg/MarkerArray`).
pub const GOALS: &str = "/cdsp/goals";
/// Perturbations and dwell times of the rollouts (`cdsp_msgs/msg/ReplayEvent`).
pub const EVENTS: &str = "/cdsp/replay/events";
/// The robot's joint angles along the rollouts (`sensor_msgs/msg/JointState`).
pub const JOINT_STATES: &str = "/robot/joint_states";
/// The robot's URDF (`std_msgs/msg/String`).
pub const ROBOT_DESCRIPTION: &str = "/robot_description";
/// One message per fit iteration in model.mcap (`cdsp_msgs/msg/TrainingProgress`).
pub const TRAINING_PROGRESS: &str = "/cdsp/learn/progress";

/// Metadata record of demos.mcap: source, options and report of `cdsp-ingest`.
pub const METADATA_INGEST: &str = "cdsp.ingest";
/// Metadata record of model.mcap: inputs, settings and certificate summary of `cdsp-learn`.
pub const METADATA_LEARN: &str = "cdsp.learn";
/// Metadata record of rollouts.mcap, written by `cdsp-replay`.
pub const METADATA_REPLAY: &str = "cdsp.replay";
/// Attachment of model.mcap holding the model as JSON.
pub const MODEL_ATTACHMENT: &str = "cdsp-model.json";

#[cfg(test)]
mod tests {
    #[test]
    fn demo_topics_parse_back() {
        assert_eq!(
            super::parse_demo_topic(&super::demo_velocity(12)),
            Some((12, "velocity"))
        );
        assert_eq!(
            super::parse_demo_topic(&super::demo_joint_state(3)),
            Some((3, "joint_state"))
        );
        assert_eq!(super::parse_demo_topic("/cdsp/demos/x/position"), None);
        assert_eq!(super::parse_demo_topic("/tf"), None);
        let joint_state = super::rollout_joint_state(4);
        assert_eq!(
            super::parse_rollout_joint_state_topic(&joint_state),
            Some(4)
        );
        assert_eq!(super::parse_rollout_topic(&joint_state), None);
    }
}
