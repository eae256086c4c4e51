//! What ROS 1 and ROS 2 bags have in common once their container and wire format are decoded: which
//! topic is read, what its messages mean, and how they become a [`Recording`].
//!
//! Bag readers ([`super::ros1`], [`super::rosbag2`]) register every topic with [`TopicCollector::select`],
//! decode only the messages of the selected one (as [`StampedTransform`]s or [`StampedPoint`]s) and hand
//! them over with the bag time; the collector applies the stamp rule and builds the tracks. A reader that
//! decodes on worker threads fills a [`Batch`] per piece of the bag instead, which the collector absorbs
//! in file order.

use super::tf::{self, SkeletonBuilder};
use super::{SourceError, SourceOptions};
use crate::recording::{Format, NaturalSegmentation, Recording, TopicInfo, Track, TrackSample};
use nalgebra::Vector3;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// The topic read when `--topic` is not given.
pub const DEFAULT_TOPIC: &str = contract::topics::TF;

/// The message types cdsp reads from bags.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MessageKind {
    /// `tf/tfMessage`, `tf2_msgs/TFMessage` (ROS 1) or `tf2_msgs/msg/TFMessage` (ROS 2): skeleton frames.
    Tf,
    /// `geometry_msgs/PointStamped`.
    Point,
    /// `geometry_msgs/PoseStamped` (the position is used).
    Pose,
    /// `geometry_msgs/TransformStamped` (the translation is used).
    Transform,
}

impl MessageKind {
    /// The kind of a type name in ROS 1 (`pkg/Type`) or ROS 2 (`pkg/msg/Type`) spelling.
    pub fn of(type_name: &str) -> Option<Self> {
        let short = type_name.replacen("/msg/", "/", 1);
        Some(match short.as_str() {
            "tf/tfMessage" | "tf2_msgs/TFMessage" => Self::Tf,
            "geometry_msgs/PointStamped" => Self::Point,
            "geometry_msgs/PoseStamped" => Self::Pose,
            "geometry_msgs/TransformStamped" => Self::Transform,
            _ => return None,
        })
    }
}

/// One transform as the wire gives it, with its frame names as `F` (borrowed text, or numbers).
/// `stamp_ns` is the header stamp (0 when the publisher left it unset).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform<F> {
    /// The header stamp, nanoseconds.
    pub stamp_ns: u64,
    /// The parent frame (`header.frame_id`).
    pub parent: F,
    /// The child frame (`child_frame_id`).
    pub child: F,
    /// The child frame's origin in the parent frame, metres.
    pub translation: [f64; 3],
    /// x, y, z, w
    pub rotation: [f64; 4],
}

/// A transform borrowing its frame names from the message bytes.
pub type StampedTransform<'a> = Transform<&'a str>;

/// A stamped position (PointStamped, the position of a PoseStamped, the translation of a TransformStamped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPoint<'a> {
    /// The header stamp, nanoseconds (0 when the publisher left it unset).
    pub stamp_ns: u64,
    /// The header frame the position is in.
    pub frame: &'a str,
    /// The position, metres.
    pub position: [f64; 3],
}

/// The topic a reader decodes. `--topic tf` means `/tf`: topic names are global, and the leading `/` is
/// often left out.
#[derive(Debug, Clone)]
pub struct WantedTopic(String);

impl WantedTopic {
    /// The topic of `options`, or [`DEFAULT_TOPIC`].
    pub fn new(options: &SourceOptions) -> Self {
        Self(
            options
                .topic
                .clone()
                .unwrap_or_else(|| DEFAULT_TOPIC.to_owned()),
        )
    }

    /// Whether `topic` is the wanted one (with or without a leading `/`).
    pub fn matches(&self, topic: &str) -> bool {
        strip_slash(topic) == strip_slash(&self.0)
    }

    /// How to decode the messages of `topic`: not at all unless it is the wanted one and of a type cdsp
    /// reads ([`TopicCollector::select`] reports a wanted topic of another type).
    pub fn kind(&self, topic: &str, type_name: &str) -> Option<MessageKind> {
        self.matches(topic)
            .then(|| MessageKind::of(type_name))
            .flatten()
    }
}

/// Frame names numbered in order of first appearance, each checked to be UTF-8 once.
///
/// Trackers send their frames in the same order frame after frame, so [`FrameTable::id_in`] first
/// tries the name that followed the previous one the last time, which costs a comparison instead of a
/// hash lookup.
#[derive(Debug, Default)]
pub struct FrameTable {
    ids: HashMap<Vec<u8>, u32, foldhash::fast::RandomState>,
    names: Vec<String>,
    /// Per frame and field: the frame that came next in that field the last time.
    next: Vec<[Option<u32>; 2]>,
    /// Per field: the last frame in it.
    last: [Option<u32>; 2],
    /// Per frame, once asked: whether it is an openni joint other than the one needed.
    other_joint: Vec<Option<bool>>,
}

impl FrameTable {
    /// The number of `name`, or `None` if it is not UTF-8.
    pub fn id(&mut self, name: &[u8]) -> Option<u32> {
        match self.ids.get(name) {
            Some(&id) => Some(id),
            None => std::str::from_utf8(name).ok().map(|text| self.insert(text)),
        }
    }

    /// The number of `name`, found in field `field` (0 or 1) of a sequence of messages; `None` if
    /// it is not UTF-8.
    pub fn id_in(&mut self, name: &[u8], field: usize) -> Option<u32> {
        let guess = self.last[field].and_then(|last| self.next[last as usize][field]);
        let id = match guess {
            Some(guess) if self.names[guess as usize].as_bytes() == name => guess,
            _ => self.id(name)?,
        };
        if let Some(last) = self.last[field] {
            self.next[last as usize][field] = Some(id);
        }
        self.last[field] = Some(id);
        Some(id)
    }

    /// The number of `name`.
    pub fn text_id(&mut self, name: &str) -> u32 {
        match self.ids.get(name.as_bytes()) {
            Some(&id) => id,
            None => self.insert(name),
        }
    }

    fn insert(&mut self, name: &str) -> u32 {
        let id = self.names.len() as u32;
        self.names.push(name.to_owned());
        self.next.push([None; 2]);
        self.ids.insert(name.as_bytes().to_vec(), id);
        id
    }

    /// The name numbered `id` (an id this table gave out).
    pub fn name(&self, id: u32) -> &str {
        &self.names[id as usize]
    }

    /// Whether frame `id` is an openni joint other than `joint` ([`tf::is_other_openni_joint`]).
    pub fn is_other_joint(&mut self, id: u32, joint: &str) -> bool {
        let id = id as usize;
        if self.other_joint.len() <= id {
            self.other_joint.resize(id + 1, None);
        }
        *self.other_joint[id]
            .get_or_insert_with(|| tf::is_other_openni_joint(&self.names[id], joint))
    }
}

/// Decoded messages of the selected topic from one piece of a bag, in file order, for
/// [`TopicCollector::absorb`]. Frame names are numbered in `frames`; stamps are already the effective
/// stamps ([`effective_stamp`]).
#[derive(Debug, Default)]
pub struct Batch {
    /// The frame names the numbers in this batch refer to.
    pub frames: FrameTable,
    /// Transforms whose samples are kept, in file order.
    pub transforms: Vec<Transform<u32>>,
    /// Transforms whose samples are left out ([`super::SourceOptions::only_joint`]): the earliest of
    /// each (child, parent).
    pub left_out: Earliest,
    /// Point-like samples with their header frame's number, in file order.
    pub points: Vec<(u32, TrackSample)>,
}

/// The earliest transform of each (child, parent) frame pair, by child.
#[derive(Debug, Default)]
pub struct Earliest(Vec<Vec<Transform<u32>>>);

impl Earliest {
    /// Keeps `t` if it is earlier than the transform kept for its (child, parent) pair, or the first.
    pub fn note(&mut self, t: Transform<u32>) {
        let child = t.child as usize;
        if self.0.len() <= child {
            self.0.resize_with(child + 1, Vec::new);
        }
        let of_child = &mut self.0[child];
        match of_child.iter_mut().find(|e| e.parent == t.parent) {
            Some(e) if e.stamp_ns <= t.stamp_ns => {}
            Some(e) => *e = t,
            None => of_child.push(t),
        }
    }
}

impl Batch {
    /// Adds a point received at `bag_ns`.
    pub fn point(&mut self, bag_ns: u64, p: &StampedPoint<'_>) {
        let frame = self.frames.text_id(p.frame);
        self.points.push((frame, sample(bag_ns, p)));
    }
}

fn sample(bag_ns: u64, p: &StampedPoint<'_>) -> TrackSample {
    TrackSample {
        stamp_ns: effective_stamp(p.stamp_ns, bag_ns),
        position: tracked(p.position),
    }
}

/// The stamp cdsp uses for a sample: the header stamp, which says when the tracker saw the skeleton,
/// or the bag's receive time when the publisher left the stamp at zero (it cannot be a real time).
pub fn effective_stamp(header_ns: u64, bag_ns: u64) -> u64 {
    if header_ns == 0 {
        bag_ns
    } else {
        header_ns
    }
}

/// ROS frame ids are often written with a leading `/` (tf before ROS Hydro); tf2 and cdsp drop it.
pub fn strip_slash(frame: &str) -> &str {
    frame.strip_prefix('/').unwrap_or(frame)
}

/// A position of exactly zero is what trackers report for a joint they lost.
pub(crate) fn tracked(position: [f64; 3]) -> Option<Vector3<f64>> {
    (position != [0.0; 3]).then(|| Vector3::from(position))
}

/// Collects the selected topic of one bag into a [`Recording`].
pub struct TopicCollector {
    wanted: WantedTopic,
    kind: Option<MessageKind>,
    topics: BTreeMap<String, TopicInfo>,
    skeleton: SkeletonBuilder,
    /// Point-like topics: one track per header frame (normally exactly one).
    points: BTreeMap<String, Vec<TrackSample>>,
    /// Whether samples were left out ([`Batch::left_out`]).
    left_out: bool,
}

impl TopicCollector {
    /// A collector for the topic `options` select, before any topic is registered.
    pub fn new(options: &SourceOptions) -> Self {
        Self {
            wanted: WantedTopic::new(options),
            kind: None,
            topics: BTreeMap::new(),
            skeleton: SkeletonBuilder::default(),
            points: BTreeMap::new(),
            left_out: false,
        }
    }

    /// Whether some tracks hold only their earliest sample ([`super::SourceOptions::only_joint`]).
    pub fn left_out_samples(&self) -> bool {
        self.left_out
    }

    /// The topic being read.
    pub fn wanted(&self) -> &WantedTopic {
        &self.wanted
    }

    /// Registers a topic (once per topic, before its messages) and says whether and how to decode its
    /// messages. The selected topic having a type cdsp cannot read is an error.
    pub fn select(
        &mut self,
        path: &Path,
        topic: &str,
        type_name: &str,
    ) -> Result<Option<MessageKind>, SourceError> {
        self.topics
            .entry(topic.to_owned())
            .or_insert_with(|| TopicInfo {
                type_name: type_name.to_owned(),
                messages: 0,
            });
        if !self.wanted.matches(topic) {
            return Ok(None);
        }
        let kind = MessageKind::of(type_name).ok_or_else(|| SourceError::Unsupported {
            path: path.into(),
            detail: format!(
                "topic {topic} has type {type_name}; cdsp reads tf/tfMessage, tf2_msgs/TFMessage, geometry_msgs/PointStamped, PoseStamped and TransformStamped"
            ),
        })?;
        self.kind = Some(kind);
        Ok(Some(kind))
    }

    /// Adds `n` to the message count of `topic` (readers count per connection and report at the end).
    pub fn count(&mut self, topic: &str, n: u64) {
        if let Some(info) = self.topics.get_mut(topic) {
            info.messages += n;
        }
    }

    /// Adds a transform received at `bag_ns` (the bag time, used when the header stamp is 0).
    pub fn transform(&mut self, bag_ns: u64, t: &StampedTransform<'_>) {
        self.skeleton.push(effective_stamp(t.stamp_ns, bag_ns), t);
    }

    /// Adds a point received at `bag_ns` (the bag time, used when the header stamp is 0).
    pub fn point(&mut self, bag_ns: u64, p: &StampedPoint<'_>) {
        self.push_point(p.frame, sample(bag_ns, p));
    }

    /// Adds the messages of a [`Batch`] (the next piece of the bag, in file order).
    pub fn absorb(&mut self, batch: Batch) {
        let left_out = !batch.left_out.0.is_empty();
        self.left_out |= left_out;
        if !batch.transforms.is_empty() || left_out {
            self.skeleton.push_numbered(
                &batch.frames.names,
                &batch.transforms,
                batch.left_out.0.iter().flatten(),
            );
        }
        for (frame, sample) in batch.points {
            self.push_point(batch.frames.name(frame), sample);
        }
    }

    /// `done` (a fraction) of the bag has been read: room is made for the rest of the tracks
    /// ([`SkeletonBuilder::reserve_for_the_rest`]).
    pub fn reserve_for_the_rest(&mut self, done: f64) {
        self.skeleton.reserve_for_the_rest(done);
    }

    fn push_point(&mut self, frame: &str, sample: TrackSample) {
        let frame = strip_slash(frame);
        match self.points.get_mut(frame) {
            Some(samples) => samples.push(sample),
            None => {
                self.points.insert(frame.to_owned(), vec![sample]);
            }
        }
    }

    /// The recording, or why there is none (the selected topic is missing, or holds no skeleton).
    pub fn finish(self, path: &Path, format: Format) -> Result<Recording, SourceError> {
        let Some(kind) = self.kind else {
            return Err(SourceError::NoSuchTopic {
                path: path.into(),
                topic: self.wanted.0,
                available: list_topics(&self.topics),
            });
        };
        let (tracks, bones) = match kind {
            MessageKind::Tf => {
                let skeleton = self.skeleton.finish();
                if skeleton.tracks.is_empty() {
                    return Err(SourceError::Unsupported {
                        path: path.into(),
                        detail: format!(
                            "{} holds no openni_tracker (`<joint>_<user>`) or kinect2_tracker (`<prefix>/user_<id>/<joint>`) skeleton frames; child frames seen: {}",
                            self.wanted.0,
                            if skeleton.other_frames.is_empty() { "none".to_owned() } else { skeleton.other_frames.join(", ") }
                        ),
                    });
                }
                (skeleton.tracks, skeleton.bones)
            }
            MessageKind::Point | MessageKind::Pose | MessageKind::Transform => {
                let joint = strip_slash(&self.wanted.0).to_owned();
                let tracks = self
                    .points
                    .into_iter()
                    .map(|(frame_id, samples)| Track {
                        joint: joint.clone(),
                        user: None,
                        frame_id,
                        episode: 0,
                        samples,
                    })
                    .collect();
                (tracks, Vec::new())
            }
        };
        Ok(Recording {
            format,
            dim: 3,
            tracks,
            segmentation: NaturalSegmentation::Continuous,
            topics: self.topics,
            bones,
        })
    }
}

/// `"/a (pkg/Type, 12 messages), /b (...)"`, for errors that must list what exists.
fn list_topics(topics: &BTreeMap<String, TopicInfo>) -> String {
    if topics.is_empty() {
        return "none".to_owned();
    }
    topics
        .iter()
        .map(|(name, info)| format!("{name} ({}, {} messages)", info.type_name, info.messages))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_accept_ros1_and_ros2_spellings() {
        assert_eq!(MessageKind::of("tf/tfMessage"), Some(MessageKind::Tf));
        assert_eq!(MessageKind::of("tf2_msgs/TFMessage"), Some(MessageKind::Tf));
        assert_eq!(
            MessageKind::of("tf2_msgs/msg/TFMessage"),
            Some(MessageKind::Tf)
        );
        assert_eq!(
            MessageKind::of("geometry_msgs/msg/PoseStamped"),
            Some(MessageKind::Pose)
        );
        assert_eq!(MessageKind::of("sensor_msgs/Image"), None);
    }

    #[test]
    fn frame_numbers_do_not_depend_on_guesses() {
        // A cycle of names in two fields, broken now and then: the guessed number is always the one
        // the name got on its first appearance.
        let names = ["/a", "b", "/c", "d", "b", "é", "/a"];
        let mut table = FrameTable::default();
        let mut first: Vec<&str> = Vec::new();
        for k in 0..200 {
            let name = names[(k * 3 + k / 17) % names.len()];
            if !first.contains(&name) {
                first.push(name);
            }
            let id = table.id_in(name.as_bytes(), k % 2).unwrap();
            assert_eq!(first[id as usize], name, "step {k}");
        }
        assert_eq!(table.id_in(b"\xff", 0), None, "not UTF-8");
    }

    #[test]
    fn zero_stamp_falls_back_to_bag_time() {
        assert_eq!(effective_stamp(0, 42), 42);
        assert_eq!(effective_stamp(7, 42), 7);
    }

    #[test]
    fn missing_topic_lists_what_exists() {
        let mut c = TopicCollector::new(&SourceOptions::default());
        let path = Path::new("x.bag");
        assert_eq!(
            c.select(path, "/hand", "geometry_msgs/PointStamped")
                .unwrap(),
            None
        );
        c.count("/hand", 3);
        let err = c.finish(path, Format::Ros1Bag).unwrap_err().to_string();
        assert!(
            err.contains("no topic /tf")
                && err.contains("/hand (geometry_msgs/PointStamped, 3 messages)"),
            "{err}"
        );
    }
}
