//! What ROS 1 and ROS 2 bags have in common once their container and wire format are decoded: which
//! topic is read, what its messages mean, and how they become a [`Recording`].
//!
//! Bag readers ([`super::ros1`], [`super::rosbag2`]) register every topic with [`TopicCollector::select`],
//! decode only the messages of the selected one (as [`StampedTransform`]s or [`StampedPoint`]s) and hand
//! them over with the bag time; the collector applies the stamp rule and builds the tracks. A reader that
//! decodes on worker threads fills a [`Batch`] per piece of the bag instead, which the collector absorbs
//! in file order.

use super::joint_state::{JointPicker, JointStateMessage, JointStateRequest, JOINT_STATE_TYPES};
use super::tf::{self, OpenniJoint, Run, SkeletonBuilder};
use super::{SourceError, SourceOptions};
use crate::recording::{
    Format, JointRecording, NaturalSegmentation, Recording, SampleStore, TopicInfo, Track,
    TrackSample,
};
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
    /// `sensor_msgs/JointState` (`--joint-state`, and every such topic's names for `--list`).
    JointState,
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
            "sensor_msgs/JointState" => Self::JointState,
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

/// Every topic a reader decodes: the skeleton or point topic (none when joint states are read instead), the
/// joint-state topic asked for, and for `--list` every joint-state topic (for its joint names).
#[derive(Debug, Clone)]
pub struct Wanted {
    topic: Option<WantedTopic>,
    joint_state: Option<JointStateRequest>,
    joint_names: bool,
}

impl Wanted {
    /// What `options` ask for.
    pub fn new(options: &SourceOptions) -> Self {
        Self {
            topic: options
                .joint_state
                .is_none()
                .then(|| WantedTopic::new(options)),
            joint_state: options.joint_state.clone(),
            joint_names: options.joint_names,
        }
    }

    /// Whether `topic` is the joint-state topic asked for.
    fn is_joint_state(&self, topic: &str) -> bool {
        (self.joint_state.as_ref()).is_some_and(|r| strip_slash(topic) == strip_slash(&r.topic))
    }

    /// How to decode the messages of `topic`, of type `type_name`: not at all unless it is a topic asked
    /// for, of a type cdsp reads there ([`TopicCollector::select`] reports one of another type).
    pub fn kind(&self, topic: &str, type_name: &str) -> Option<MessageKind> {
        let kind = MessageKind::of(type_name);
        let joint_state = kind == Some(MessageKind::JointState);
        if (self.topic.as_ref()).is_some_and(|w| w.matches(topic)) {
            return kind.filter(|_| !joint_state || self.joint_names);
        }
        (joint_state && (self.joint_names || self.is_joint_state(topic)))
            .then_some(MessageKind::JointState)
    }

    /// The joints to pick from the messages of joint-state topic `topic` (none: its names only).
    fn chosen(&self, topic: &str) -> &[String] {
        match &self.joint_state {
            Some(r) if self.is_joint_state(topic) => &r.joints,
            _ => &[],
        }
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
    /// Per frame, once asked: the openni joint it is, if any.
    openni: Vec<Option<Option<OpenniJoint>>>,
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
            Some(guess) if same_name(self.names[guess as usize].as_bytes(), name) => guess,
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

    /// The openni joint frame `id` is, if any ([`tf::openni_joint`]).
    pub fn openni_joint(&mut self, id: u32) -> Option<&OpenniJoint> {
        let id = id as usize;
        if self.openni.len() <= id {
            self.openni.resize(id + 1, None);
        }
        self.openni[id]
            .get_or_insert_with(|| tf::openni_joint(&self.names[id]))
            .as_ref()
    }
}

/// `a == b` for short byte strings such as frame names, without a call to `memcmp`: two names are
/// compared per transform, and the call costs more than comparing a few words.
#[inline]
fn same_name(a: &[u8], b: &[u8]) -> bool {
    let n = a.len();
    if n != b.len() {
        return false;
    }
    if n < 8 {
        return a.iter().zip(b).all(|(x, y)| x == y);
    }
    let word =
        |s: &[u8], at: usize| u64::from_ne_bytes(s[at..at + 8].try_into().unwrap_or_default());
    // Whole words, then the last eight bytes (which may overlap the words before).
    (0..n - 8).step_by(8).all(|at| word(a, at) == word(b, at)) && word(a, n - 8) == word(b, n - 8)
}

/// Decoded messages of the selected topic from one piece of a bag, in file order, for
/// [`TopicCollector::absorb`]. Frame names are numbered in `frames`; stamps are already the effective
/// stamps ([`effective_stamp`]).
#[derive(Debug, Default)]
pub struct Batch {
    /// The frame names the numbers in this batch refer to.
    pub frames: FrameTable,
    /// The transforms of the batch.
    pub tf: TfSamples,
    /// Point-like samples with their header frame's number, in file order.
    pub points: Vec<(u32, TrackSample)>,
    /// The joint-state topics' messages, per topic.
    pub joint_states: Vec<(String, JointPicker)>,
}

/// The transforms of a [`Batch`], sorted on the worker as [`SkeletonBuilder`] would track them, so that
/// absorbing a batch copies each joint's samples at once instead of looking up each one's track.
#[derive(Debug, Default)]
pub struct TfSamples {
    /// The samples of each openni joint track (one run per track), in file order within each.
    runs: Vec<Run>,
    /// The other transforms whose samples are kept (kinect2_tracker chains, other frames), in file
    /// order.
    transforms: Vec<Transform<u32>>,
    /// Transforms whose samples are left out ([`super::SourceOptions::only_joint`]): the earliest of
    /// each (child, parent).
    left_out: Earliest,
    /// Per child frame number: the parent it was last seen with and where its transforms go.
    routes: Vec<Option<(u32, Route)>>,
}

/// Where the transforms from one child frame to one parent frame go.
#[derive(Debug, Clone, Copy)]
enum Route {
    /// Into this run.
    Run(usize),
    /// Into [`TfSamples::transforms`].
    Keep,
    /// Into [`TfSamples::left_out`].
    LeftOut,
}

impl TfSamples {
    /// Adds `t` (frame numbers of `frames`); with `only_joint`, the samples of other openni joints are
    /// left out.
    pub fn push(&mut self, frames: &mut FrameTable, t: Transform<u32>, only_joint: Option<&str>) {
        let route = match self.routes.get(t.child as usize) {
            Some(&Some((parent, route))) if parent == t.parent => route,
            _ => self.route(frames, t.child, t.parent, only_joint),
        };
        match route {
            Route::Run(i) => self.runs[i].samples.push(TrackSample {
                stamp_ns: t.stamp_ns,
                position: tracked(t.translation),
            }),
            Route::Keep => self.transforms.push(t),
            Route::LeftOut => self.left_out.note(t),
        }
    }

    /// Works out (and remembers) where the transforms from `child` to `parent` go.
    fn route(
        &mut self,
        frames: &mut FrameTable,
        child: u32,
        parent: u32,
        only_joint: Option<&str>,
    ) -> Route {
        let route = match frames.openni_joint(child).cloned() {
            None => Route::Keep,
            Some(joint) if only_joint.is_some_and(|j| j != joint.joint) => Route::LeftOut,
            Some(joint) => {
                // Frames that differ only by a leading `/` or a tf prefix are one track, as in
                // `SkeletonBuilder`: their samples go into one run, in file order.
                let parent_name = strip_slash(frames.name(parent)).to_owned();
                let same = |run: &Run, frames: &mut FrameTable| {
                    strip_slash(frames.name(run.parent)) == parent_name
                        && frames.openni_joint(run.child) == Some(&joint)
                };
                match (0..self.runs.len()).find(|&i| same(&self.runs[i], frames)) {
                    Some(i) => Route::Run(i),
                    None => {
                        self.runs.push(Run {
                            child,
                            parent,
                            samples: Vec::new(),
                        });
                        Route::Run(self.runs.len() - 1)
                    }
                }
            }
        };
        let child = child as usize;
        if self.routes.len() <= child {
            self.routes.resize(child + 1, None);
        }
        self.routes[child] = Some((parent, route));
        route
    }
}

impl Batch {
    /// Adds a point received at `bag_ns`.
    pub fn point(&mut self, bag_ns: u64, p: &StampedPoint<'_>) {
        let frame = self.frames.text_id(p.frame);
        self.points.push((frame, sample(bag_ns, p)));
    }

    /// Adds a joint-state message of `topic` received at `bag_ns`.
    pub fn joint_state(
        &mut self,
        wanted: &Wanted,
        topic: &str,
        bag_ns: u64,
        m: &JointStateMessage<'_>,
    ) {
        picker(&mut self.joint_states, wanted, topic).push(bag_ns, m);
    }
}

/// The picker of `topic` among `pickers`, made on its first message.
fn picker<'a>(
    pickers: &'a mut Vec<(String, JointPicker)>,
    wanted: &Wanted,
    topic: &str,
) -> &'a mut JointPicker {
    let at = match pickers.iter().position(|(t, _)| t == topic) {
        Some(at) => at,
        None => {
            pickers.push((topic.to_owned(), JointPicker::new(wanted.chosen(topic))));
            pickers.len() - 1
        }
    };
    &mut pickers[at].1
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

/// Collects the selected topic of one bag into a [`Recording`] whose samples are in `S`.
pub struct TopicCollector<S = Vec<TrackSample>> {
    wanted: Wanted,
    kind: Option<MessageKind>,
    /// Whether the joint-state topic asked for is in the bag.
    joint_state_found: bool,
    /// The joint-state topics' messages, per topic.
    joint_states: Vec<(String, JointPicker)>,
    topics: BTreeMap<String, TopicInfo>,
    skeleton: SkeletonBuilder<S>,
    /// Point-like topics: one track per header frame (normally exactly one).
    points: BTreeMap<String, S>,
    /// Whether samples were left out ([`TfSamples`]).
    left_out: bool,
}

impl<S: SampleStore> TopicCollector<S> {
    /// A collector for the topic `options` select, before any topic is registered.
    pub fn new(options: &SourceOptions) -> Self {
        Self {
            wanted: Wanted::new(options),
            kind: None,
            joint_state_found: false,
            joint_states: Vec::new(),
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

    /// The topics being read.
    pub fn wanted(&self) -> &Wanted {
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
                joints: Vec::new(),
            });
        let kind = MessageKind::of(type_name);
        if self.wanted.is_joint_state(topic) {
            // Refused once every topic is known ([`Self::finish_joint_states`]), naming those that are
            // joint states.
            self.joint_state_found = kind == Some(MessageKind::JointState);
            return Ok(kind.filter(|_| self.joint_state_found));
        }
        let Some(wanted) = self.wanted.topic.as_ref().filter(|w| w.matches(topic)) else {
            return Ok(self.wanted.kind(topic, type_name));
        };
        let unsupported = |detail: String| SourceError::Unsupported {
            path: path.into(),
            detail,
        };
        let kind = match kind {
            Some(MessageKind::JointState) if !self.wanted.joint_names => {
                return Err(unsupported(format!(
                    "topic {topic} has type {type_name}: read joint states with --joint-state {} and --joints or --arm",
                    wanted.0
                )))
            }
            Some(kind) => kind,
            None => {
                return Err(unsupported(format!(
                    "topic {topic} has type {type_name}; cdsp reads tf/tfMessage, tf2_msgs/TFMessage, geometry_msgs/PointStamped, PoseStamped and TransformStamped, and sensor_msgs/JointState with --joint-state"
                )))
            }
        };
        if kind != MessageKind::JointState {
            self.kind = Some(kind);
        }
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

    /// Adds a joint-state message of `topic` received at `bag_ns`.
    pub fn joint_state(&mut self, topic: &str, bag_ns: u64, m: &JointStateMessage<'_>) {
        picker(&mut self.joint_states, &self.wanted, topic).push(bag_ns, m);
    }

    /// Adds the messages of a [`Batch`] (the next piece of the bag, in file order).
    pub fn absorb(&mut self, batch: Batch) {
        for (topic, piece) in batch.joint_states {
            picker(&mut self.joint_states, &self.wanted, &topic).absorb(piece);
        }
        let tf = &batch.tf;
        let left_out = !tf.left_out.0.is_empty();
        self.left_out |= left_out;
        if !tf.runs.is_empty() || !tf.transforms.is_empty() || left_out {
            self.skeleton.push_numbered(
                &batch.frames.names,
                &tf.runs,
                &tf.transforms,
                tf.left_out.0.iter().flatten(),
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
                let mut samples = S::default();
                samples.push(sample);
                self.points.insert(frame.to_owned(), samples);
            }
        }
    }

    /// The topics with the joint names of the joint-state topics read.
    fn topics_with_joints(&mut self) -> BTreeMap<String, TopicInfo> {
        let mut topics = std::mem::take(&mut self.topics);
        for (topic, picker) in &self.joint_states {
            if let Some(info) = topics.get_mut(topic) {
                info.joints = picker.names().to_vec();
            }
        }
        topics
    }

    /// The joint states asked for ([`SourceOptions::joint_state`]), or why there are none (the topic is
    /// missing).
    pub fn finish_joint_states(
        mut self,
        path: &Path,
        format: Format,
    ) -> Result<JointRecording, SourceError> {
        let request = self
            .wanted
            .joint_state
            .clone()
            .ok_or_else(|| SourceError::Unsupported {
                path: path.into(),
                detail: "no joint-state topic was asked for".into(),
            })?;
        let topics = self.topics_with_joints();
        let asked = (topics.iter()).find(|(t, _)| self.wanted.is_joint_state(t));
        if let (Some((topic, info)), false) = (asked, self.joint_state_found) {
            let joint_states: Vec<&str> = (topics.iter())
                .filter(|(_, i)| MessageKind::of(&i.type_name) == Some(MessageKind::JointState))
                .map(|(t, _)| t.as_str())
                .collect();
            return Err(SourceError::Unsupported {
                path: path.into(),
                detail: format!(
                    "topic {topic} has type {}, not sensor_msgs/JointState (--joint-state reads {}); joint-state topics in the file: {}",
                    info.type_name,
                    JOINT_STATE_TYPES.join(" or "),
                    if joint_states.is_empty() { "none".to_owned() } else { joint_states.join(", ") }
                ),
            });
        }
        if !self.joint_state_found {
            return Err(SourceError::NoSuchTopic {
                path: path.into(),
                topic: request.topic,
                available: list_topics(&topics),
            });
        }
        let (topic, picker) =
            match (self.joint_states.iter()).position(|(t, _)| self.wanted.is_joint_state(t)) {
                Some(at) => self.joint_states.swap_remove(at),
                // The topic is declared but carries no message.
                None => (request.topic.clone(), JointPicker::new(&request.joints)),
            };
        Ok(picker.into_recording(format, topics, &topic))
    }

    /// The recording, or why there is none (the selected topic is missing, or holds no skeleton). Listing a
    /// file (`SourceOptions::joint_names`) without the default topic gives a recording without tracks: its
    /// topics, and the joint names of its joint-state topics, are what is listed.
    pub fn finish(mut self, path: &Path, format: Format) -> Result<Recording<S>, SourceError> {
        let topics = self.topics_with_joints();
        let wanted =
            (self.wanted.topic.clone()).unwrap_or_else(|| WantedTopic(DEFAULT_TOPIC.into()));
        let Some(kind) = self.kind else {
            let joint_states = |(t, info): (&String, &TopicInfo)| {
                wanted.matches(t)
                    && MessageKind::of(&info.type_name) == Some(MessageKind::JointState)
            };
            if self.wanted.joint_names
                && (wanted.0 == DEFAULT_TOPIC || topics.iter().any(joint_states))
            {
                return Ok(Recording {
                    format,
                    dim: 3,
                    tracks: Vec::new(),
                    segmentation: NaturalSegmentation::Continuous,
                    topics,
                    bones: Vec::new(),
                });
            }
            return Err(SourceError::NoSuchTopic {
                path: path.into(),
                topic: wanted.0,
                available: list_topics(&topics),
            });
        };
        self.topics = topics;
        let (tracks, bones) = match kind {
            MessageKind::Tf => {
                let skeleton = self.skeleton.finish();
                if skeleton.tracks.is_empty() {
                    return Err(SourceError::Unsupported {
                        path: path.into(),
                        detail: format!(
                            "{} holds no openni_tracker (`<joint>_<user>`) or kinect2_tracker (`<prefix>/user_<id>/<joint>`) skeleton frames; child frames seen: {}",
                            wanted.0,
                            if skeleton.other_frames.is_empty() { "none".to_owned() } else { skeleton.other_frames.join(", ") }
                        ),
                    });
                }
                (skeleton.tracks, skeleton.bones)
            }
            // Listed for its joint names only: no tracks.
            MessageKind::JointState => (Vec::new(), Vec::new()),
            MessageKind::Point | MessageKind::Pose | MessageKind::Transform => {
                let joint = strip_slash(&wanted.0).to_owned();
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

    /// A stream with every kind of frame: openni joints spelt with and without `/` and a tf prefix
    /// (one track each way), interleaved people, a kinect2_tracker chain, a camera frame, lost joints
    /// (zero) and stamps that go back.
    fn mixed_stream() -> Vec<(String, String, u64, [f64; 3])> {
        let mut out = Vec::new();
        for k in 0..60u64 {
            let depth = if k % 3 == 0 {
                "/openni_depth_frame"
            } else {
                "openni_depth_frame"
            };
            let hand =
                ["right_hand_1", "/right_hand_1", "tracker/right_hand_1"][(k % 4 % 3) as usize];
            let stamp = 1_000 + k * 10 - if k % 7 == 3 { 25 } else { 0 };
            let x = if k % 11 == 5 { 0.0 } else { k as f64 };
            out.push((depth.to_owned(), hand.to_owned(), stamp, [x, 1.0, 2.0]));
            out.push((
                depth.to_owned(),
                format!("left_elbow_{}", 1 + k % 2),
                stamp + 1,
                [x, 3.0, 4.0],
            ));
            out.push((
                "cam".into(),
                "k/user_1/torso".into(),
                stamp,
                [0.0, 0.0, 1.0],
            ));
            out.push((
                "k/user_1/torso".into(),
                "k/user_1/right_hand".into(),
                stamp,
                [x, 0.5, 0.0],
            ));
            out.push(("world".into(), "camera_link".into(), stamp, [1.0, 0.0, 0.0]));
        }
        out
    }

    /// The stream through worker batches of `size` transforms, as the bag reader absorbs them.
    fn batched(size: usize, only_joint: Option<&str>) -> tf::Skeleton {
        let mut collector = TopicCollector::new(&SourceOptions::default());
        for piece in mixed_stream().chunks(size) {
            let mut batch = Batch::default();
            for (parent, child, stamp_ns, translation) in piece {
                let t = Transform {
                    stamp_ns: *stamp_ns,
                    parent: batch.frames.text_id(parent),
                    child: batch.frames.text_id(child),
                    translation: *translation,
                    rotation: [0.0, 0.0, 0.0, 1.0],
                };
                batch.tf.push(&mut batch.frames, t, only_joint);
            }
            collector.absorb(batch);
        }
        collector.skeleton.finish()
    }

    #[test]
    fn batches_track_transforms_as_the_sequential_builder_does() {
        let mut sequential = SkeletonBuilder::default();
        for (parent, child, stamp_ns, translation) in &mixed_stream() {
            let t = Transform {
                stamp_ns: *stamp_ns,
                parent: parent.as_str(),
                child: child.as_str(),
                translation: *translation,
                rotation: [0.0, 0.0, 0.0, 1.0],
            };
            sequential.push(*stamp_ns, &t);
        }
        let want = sequential.finish();
        // right_hand (three spellings), left_elbow of two people, the kinect2 torso and hand.
        assert_eq!(want.tracks.len(), 5, "{:?}", want.tracks);
        assert_eq!(want.other_frames, vec!["camera_link".to_owned()]);
        for size in [1, 7, 64, 1000] {
            let got = batched(size, None);
            assert_eq!(got.tracks, want.tracks, "batches of {size}");
            assert_eq!(
                (&got.bones, &got.other_frames),
                (&want.bones, &want.other_frames)
            );
            // Only the right hand: the other openni joints keep their earliest sample alone.
            let only = batched(size, Some("right_hand"));
            for (got, want) in only.tracks.iter().zip(&want.tracks) {
                if want.joint == "left_elbow" {
                    let earliest = want.samples.iter().min_by_key(|s| s.stamp_ns);
                    assert_eq!(
                        got.samples.iter().collect::<Vec<_>>(),
                        Vec::from_iter(earliest)
                    );
                } else {
                    assert_eq!(got, want, "batches of {size}, only the right hand");
                }
            }
        }
    }

    #[test]
    fn names_compare_as_bytes_at_every_length() {
        let a: Vec<u8> = (0..40u8).map(|i| b'a' + i % 26).collect();
        for n in 0..a.len() {
            assert!(same_name(&a[..n], &a[..n]), "{n}");
            assert!(!same_name(&a[..n], &a[..n + 1]), "{n}");
            for at in 0..n {
                let mut b = a[..n].to_vec();
                b[at] ^= 1;
                assert!(!same_name(&a[..n], &b), "{n} differs at {at}");
            }
        }
    }

    #[test]
    fn zero_stamp_falls_back_to_bag_time() {
        assert_eq!(effective_stamp(0, 42), 42);
        assert_eq!(effective_stamp(7, 42), 7);
    }

    #[test]
    fn missing_topic_lists_what_exists() {
        let mut c = TopicCollector::<Vec<TrackSample>>::new(&SourceOptions::default());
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
