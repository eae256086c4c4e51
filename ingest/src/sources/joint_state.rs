//! `sensor_msgs/JointState` topics: joints chosen by name, looked up in every message.
//!
//! A robot publishes one message per reading with the names of the joints it carries and their positions,
//! indexed alike. The names need not come in the same order in every message, and a topic may mix messages
//! of different joint sets (Baxter publishes both arms, the head and the torso in one message and each
//! gripper in messages of its own on the same `/robot/joint_states`). So every chosen joint is looked up by
//! name in every message ([`JointPicker`]); a message that lacks one of them gives a sample without a
//! position ("no sample", as a lost skeleton joint), and a NaN position is kept for the pipeline to treat
//! as tracking loss.

use super::ros_topics::effective_stamp;
use crate::recording::{Format, JointRecording, TopicInfo, TrackSample};
use formats::Point;
use std::collections::BTreeMap;

/// The type names a joint-state topic may have (ROS 1, ROS 2 spelling).
pub const JOINT_STATE_TYPES: [&str; 2] = ["sensor_msgs/JointState", "sensor_msgs/msg/JointState"];

/// Baxter's arm joints, shoulder to wrist, without the side prefix (`right_` or `left_`).
pub const BAXTER_ARM: [&str; 7] = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"];

/// The names of Baxter's joints of `arm` (`left` or `right`), as `/robot/joint_states` names them.
pub fn baxter_arm(arm: &str) -> Vec<String> {
    BAXTER_ARM.iter().map(|j| format!("{arm}_{j}")).collect()
}

/// Joint states to read instead of a skeleton: the topic and the joints, in the order of the state's
/// coordinates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JointStateRequest {
    /// The `sensor_msgs/JointState` topic (with or without a leading `/`).
    pub topic: String,
    /// The joints chosen, in order.
    pub joints: Vec<String>,
    /// Those of `joints` that are prismatic (metres, not unwrapped); the others are revolute (radians).
    pub prismatic: Vec<String>,
}

/// One decoded `sensor_msgs/JointState` message, its names borrowed from the message bytes where the wire
/// format allows it.
#[derive(Debug, Clone, PartialEq)]
pub struct JointStateMessage<'a> {
    /// The header stamp, nanoseconds (0 when the publisher left it unset).
    pub stamp_ns: u64,
    /// The header frame.
    pub frame: &'a str,
    /// The joints' names.
    pub names: Vec<&'a str>,
    /// Their positions, indexed as `names` (may be shorter, or empty, in a malformed message).
    pub positions: Vec<f64>,
}

/// Collects one joint-state topic: the names its messages carry, and for the chosen joints (if any: a
/// topic listed by `--list` is read for its names only) one sample per message.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointPicker {
    chosen: Vec<String>,
    /// Every name seen, in the order first seen.
    names: Vec<String>,
    frame: Option<String>,
    samples: Vec<TrackSample<Point>>,
    lacking: usize,
    /// Where each chosen joint was in the previous message: messages of one publisher repeat their order,
    /// so a comparison usually replaces a search.
    last_index: Vec<usize>,
    /// The names of the previous message: when a message repeats them (the usual case) none is new.
    last_names: Vec<String>,
}

impl JointPicker {
    /// A picker of `chosen` (empty: names only).
    pub fn new(chosen: &[String]) -> Self {
        Self {
            chosen: chosen.to_vec(),
            last_index: vec![0; chosen.len()],
            ..Self::default()
        }
    }

    /// Adds a message received at `bag_ns`.
    pub fn push(&mut self, bag_ns: u64, m: &JointStateMessage<'_>) {
        if !self.last_names.iter().eq(m.names.iter().copied()) {
            for name in &m.names {
                if !self.names.iter().any(|n| n == name) {
                    self.names.push((*name).to_owned());
                }
            }
            self.last_names = m.names.iter().map(|&n| n.to_owned()).collect();
        }
        if self.chosen.is_empty() {
            return;
        }
        if self.frame.is_none() {
            self.frame = Some(m.frame.to_owned());
        }
        let mut position = Point::zeros();
        let mut complete = true;
        for (k, joint) in self.chosen.iter().enumerate() {
            let guess = self.last_index[k];
            let at = if m.names.get(guess) == Some(&joint.as_str()) {
                Some(guess)
            } else {
                m.names.iter().position(|n| n == joint)
            };
            match at.and_then(|i| m.positions.get(i).map(|&p| (i, p))) {
                Some((i, p)) => {
                    self.last_index[k] = i;
                    position[k] = p;
                }
                None => complete = false,
            }
        }
        self.lacking += usize::from(!complete);
        self.samples.push(TrackSample {
            stamp_ns: effective_stamp(m.stamp_ns, bag_ns),
            position: complete.then_some(position),
        });
    }

    /// Adds what `other` collected after this one (the next piece of the bag, in file order).
    pub fn absorb(&mut self, other: JointPicker) {
        for name in other.names {
            if !self.names.contains(&name) {
                self.names.push(name);
            }
        }
        if self.frame.is_none() {
            self.frame = other.frame;
        }
        self.samples.extend(other.samples);
        self.lacking += other.lacking;
    }

    /// Every name seen, in the order first seen.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The recording of `topic`, a topic of a file of `format` with `topics`.
    pub fn into_recording(
        self,
        format: Format,
        topics: BTreeMap<String, TopicInfo>,
        topic: &str,
    ) -> JointRecording {
        JointRecording {
            format,
            topics,
            topic: topic.to_owned(),
            frame_id: self.frame.unwrap_or_default(),
            chosen: self.chosen,
            names: self.names,
            samples: self.samples,
            lacking: self.lacking,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message<'a>(stamp_ns: u64, names: &[&'a str], positions: &[f64]) -> JointStateMessage<'a> {
        JointStateMessage {
            stamp_ns,
            frame: "",
            names: names.to_vec(),
            positions: positions.to_vec(),
        }
    }

    #[test]
    fn joints_are_found_by_name_whatever_the_order_and_missing_ones_give_no_sample() {
        let chosen: Vec<String> = ["b", "a"].map(String::from).to_vec();
        let mut picker = JointPicker::new(&chosen);
        picker.push(5, &message(10, &["a", "b", "c"], &[1.0, 2.0, 3.0]));
        picker.push(5, &message(20, &["c", "b", "a"], &[3.0, 4.0, 5.0]));
        picker.push(30, &message(0, &["gripper"], &[0.1]));
        picker.push(5, &message(40, &["a", "b"], &[6.0]));
        let track = picker.into_recording(Format::Ros1Bag, BTreeMap::new(), "/js");
        assert_eq!(track.names, ["a", "b", "c", "gripper"]);
        let got: Vec<(u64, Option<[f64; 2]>)> = (track.samples.iter())
            .map(|s| (s.stamp_ns, s.position.map(|p| [p[0], p[1]])))
            .collect();
        assert_eq!(
            got,
            [
                (10, Some([2.0, 1.0])),
                (20, Some([4.0, 5.0])),
                (30, None),
                (40, None)
            ]
        );
        assert_eq!(track.lacking, 2);
        assert!(track.samples[0].position.unwrap().as_slice()[2..]
            .iter()
            .all(|&x| x == 0.0));
    }

    #[test]
    fn pieces_absorbed_in_order_give_what_one_picker_gives() {
        let chosen = baxter_arm("right");
        let names: Vec<String> = baxter_arm("left")
            .into_iter()
            .chain(chosen.clone())
            .collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let messages: Vec<JointStateMessage> = (0..20)
            .map(|i| {
                let positions: Vec<f64> = (0..14).map(|j| (i * 14 + j) as f64).collect();
                if i % 5 == 3 {
                    message(i as u64, &["r_gripper_l_finger_joint"], &[0.0])
                } else {
                    message(i as u64, &names, &positions)
                }
            })
            .collect();
        let mut whole = JointPicker::new(&chosen);
        messages.iter().for_each(|m| whole.push(0, m));
        for size in [1, 3, 7] {
            let mut joined = JointPicker::new(&chosen);
            for piece in messages.chunks(size) {
                let mut p = JointPicker::new(&chosen);
                piece.iter().for_each(|m| p.push(0, m));
                joined.absorb(p);
            }
            let recording =
                |p: JointPicker| p.into_recording(Format::Ros1Bag, BTreeMap::new(), "t");
            assert_eq!(recording(joined), recording(whole.clone()));
        }
    }
}
