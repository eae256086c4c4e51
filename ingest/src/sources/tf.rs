//! Skeletons from `/tf`: which frames are joints of which person, and where those joints are.
//!
//! Two trackers are understood:
//! - **openni_tracker**: child frames `<joint>_<user>` (e.g. `right_hand_1`) directly in the depth frame
//!   (`openni_depth_frame`); the translation is the joint position and the parent is the track's frame.
//! - **kinect2_tracker**: child frames `<prefix>/user_<id>/<joint>` forming a chain (hand in elbow, elbow
//!   in shoulder, shoulder in torso, torso in the camera frame). Positions are composed along the chain
//!   with full rigid transforms up to the first frame outside the person's subtree, which becomes the
//!   track's frame. Each link uses its latest transform; a link older than [`CHAIN_SKEW_NS`] relative to
//!   the child (the tracker lost that joint in this frame) makes the sample untracked rather than mixing
//!   two moments.
//!
//! Leading `/` on frame ids is ignored; other frames on `/tf` (camera mounts, calibration frames) are
//! skipped and reported if no skeleton is found at all.

use super::ros_topics::{strip_slash, tracked, StampedTransform, Transform};
use crate::recording::{SampleStore, Track, TrackSample};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::collections::{BTreeSet, HashMap};

/// Joints of openni_tracker, whose names are cdsp's canonical ones; kinect2_tracker uses the same set.
pub const OPENNI_JOINTS: [&str; 15] = [
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
];

/// The skeleton openni_tracker's joints form, for drawing.
const OPENNI_BONES: [(&str, &str); 14] = [
    ("head", "neck"),
    ("neck", "torso"),
    ("neck", "left_shoulder"),
    ("left_shoulder", "left_elbow"),
    ("left_elbow", "left_hand"),
    ("neck", "right_shoulder"),
    ("right_shoulder", "right_elbow"),
    ("right_elbow", "right_hand"),
    ("torso", "left_hip"),
    ("left_hip", "left_knee"),
    ("left_knee", "left_foot"),
    ("torso", "right_hip"),
    ("right_hip", "right_knee"),
    ("right_knee", "right_foot"),
];

/// How far apart (ns) the links of one kinect2_tracker chain may be stamped. The tracker stamps every
/// joint of a frame within microseconds; at 30 Hz the previous frame is 33 ms old.
pub const CHAIN_SKEW_NS: u64 = 10_000_000;

/// Longest chain followed; real skeletons have 5 links, a longer chain means a cycle in the data.
const MAX_CHAIN: usize = 32;

/// The canonical name of a joint spelled `right_hand`, `RightHand`, `hand_right` or `HandRight`.
pub fn canonical_joint(name: &str) -> Option<&'static str> {
    let fold = |s: &str| {
        s.chars()
            .filter(char::is_ascii_alphanumeric)
            .map(|c| c.to_ascii_lowercase())
            .collect::<String>()
    };
    let key = fold(name);
    OPENNI_JOINTS.iter().copied().find(|joint| {
        let swapped = match joint.split_once('_') {
            Some((side, part)) => format!("{part}{side}"),
            None => joint.to_string(),
        };
        fold(joint) == key || swapped == key
    })
}

/// What a child frame on `/tf` is.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Role {
    /// openni_tracker `<joint>_<user>`.
    Openni {
        joint: &'static str,
        user: String,
    },
    /// kinect2_tracker `<prefix>/user_<id>/<joint>`; `person` is `<prefix>/user_<id>`.
    Kinect2 {
        joint: &'static str,
        user: String,
        person: String,
    },
    Other,
}

fn role_of(frame: &str) -> Role {
    let mut parts = frame.rsplitn(3, '/');
    if let (Some(joint), Some(user_part), Some(prefix)) = (parts.next(), parts.next(), parts.next())
    {
        if let (Some(id), Some(joint)) = (user_part.strip_prefix("user_"), canonical_joint(joint)) {
            if is_number(id) {
                return Role::Kinect2 {
                    joint,
                    user: id.to_owned(),
                    person: format!("{prefix}/{user_part}"),
                };
            }
        }
    }
    // openni_tracker run with a tf_prefix publishes `<prefix>/<joint>_<user>`.
    let name = frame.rsplit('/').next().unwrap_or(frame);
    if let Some((joint, user)) = name.rsplit_once('_') {
        if let (true, Some(joint)) = (
            is_number(user),
            OPENNI_JOINTS.iter().copied().find(|j| *j == joint),
        ) {
            return Role::Openni {
                joint,
                user: user.to_owned(),
            };
        }
    }
    Role::Other
}

/// A frame that is an openni_tracker joint: which joint of which person.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OpenniJoint {
    /// The joint (canonical name).
    pub joint: &'static str,
    /// The person's number, as the frame spells it.
    pub user: String,
}

/// The openni_tracker joint `frame` is (a leading `/` is ignored), if it is one. A reader decoding on
/// worker threads uses it to gather each joint's samples ([`super::ros_topics::Batch`]) as
/// [`SkeletonBuilder`] would track them; kinect2_tracker joints are not gathered, as they are links of
/// the chains that place the others.
pub fn openni_joint(frame: &str) -> Option<OpenniJoint> {
    match role_of(strip_slash(frame)) {
        Role::Openni { joint, user } => Some(OpenniJoint { joint, user }),
        _ => None,
    }
}

fn is_number(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// The latest transform of a frame relative to its parent.
#[derive(Debug, Clone, Copy)]
struct Link {
    parent: usize,
    stamp_ns: u64,
    pose: Isometry3<f64>,
}

#[derive(Debug)]
struct Frame {
    name: String,
    role: Role,
    /// The latest transform to this frame's parent (kept for kinect2 joints, which form chains).
    link: Option<Link>,
    /// Whether the frame appeared as a child (for listing the non-joint frames of a `/tf` topic).
    is_child: bool,
    /// openni joints: (parent frame, track) for each parent seen, so that the hot path neither builds
    /// track keys nor hashes (there is one parent in practice).
    routes: Vec<(usize, usize)>,
}

/// The samples of one openni joint track gathered from a piece of a bag, with the numbers of the track's
/// child and parent frames in that piece ([`SkeletonBuilder::push_numbered`]).
#[derive(Debug, Clone)]
pub struct Run {
    /// The joint's frame.
    pub child: u32,
    /// The frame its positions are in.
    pub parent: u32,
    /// In file order.
    pub samples: Vec<TrackSample>,
}

/// A frame of a [`SkeletonBuilder`], from [`SkeletonBuilder::frame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FrameId(usize);

/// Track key: (user, joint, frame) — also the order of [`Skeleton::tracks`].
type TrackKey = (String, &'static str, String);

/// Builds joint tracks from the transforms of one `/tf` topic, in the order they arrive, with their
/// samples in `S`.
#[derive(Debug)]
pub struct SkeletonBuilder<S = Vec<TrackSample>> {
    frames: Vec<Frame>,
    by_name: HashMap<String, usize>,
    tracks: Vec<(TrackKey, S)>,
    track_index: HashMap<TrackKey, usize>,
    /// kinect2 person (`<prefix>/user_<id>`) → the frame its chain hangs from (the camera frame).
    roots: HashMap<String, usize>,
    kinect2_bones: BTreeSet<(&'static str, &'static str)>,
    openni_seen: bool,
}

// Derived, `Default` would ask `S: Default` of the store of no track.
impl<S> Default for SkeletonBuilder<S> {
    fn default() -> Self {
        Self {
            frames: Vec::new(),
            by_name: HashMap::new(),
            tracks: Vec::new(),
            track_index: HashMap::new(),
            roots: HashMap::new(),
            kinect2_bones: BTreeSet::new(),
            openni_seen: false,
        }
    }
}

/// What [`SkeletonBuilder::finish`] returns.
#[derive(Debug)]
pub struct Skeleton<S = Vec<TrackSample>> {
    /// Sorted by (user, joint, frame).
    pub tracks: Vec<Track<S>>,
    /// Bones between joints (canonical names): the tf tree's parent-child links of kinect2 skeletons,
    /// and openni's fixed skeleton when openni joints were seen.
    pub bones: Vec<(String, String)>,
    /// Child frames that are not skeleton joints (sorted), for the error when there is no skeleton.
    pub other_frames: Vec<String>,
}

impl<S: SampleStore> SkeletonBuilder<S> {
    /// The frame named `name` (a leading `/` is ignored), added if new.
    fn frame(&mut self, name: &str) -> FrameId {
        let name = strip_slash(name);
        if let Some(&id) = self.by_name.get(name) {
            return FrameId(id);
        }
        let id = self.frames.len();
        self.frames.push(Frame {
            name: name.to_owned(),
            role: role_of(name),
            link: None,
            is_child: false,
            routes: Vec::new(),
        });
        self.by_name.insert(name.to_owned(), id);
        FrameId(id)
    }

    /// Adds one transform; `stamp_ns` is the stamp to record (header stamp or bag time).
    pub fn push(&mut self, stamp_ns: u64, t: &StampedTransform<'_>) {
        let child = self.frame(t.child);
        let parent = self.frame(t.parent);
        self.push_frames(stamp_ns, child, parent, t);
    }

    /// Adds one transform from `parent` to `child` (its frame names in `t` are not looked at).
    fn push_frames<F>(
        &mut self,
        stamp_ns: u64,
        FrameId(child): FrameId,
        FrameId(parent): FrameId,
        t: &Transform<F>,
    ) {
        self.frames[child].is_child = true;
        // Only chains need the full transform; openni positions are the translation itself.
        if matches!(self.frames[child].role, Role::Kinect2 { .. }) {
            let [x, y, z, w] = t.rotation;
            let pose = Isometry3::from_parts(
                Translation3::from(Vector3::from(t.translation)),
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            );
            self.frames[child].link = Some(Link {
                parent,
                stamp_ns,
                pose,
            });
        }
        let (track, position) = match &self.frames[child].role {
            Role::Other => return,
            Role::Openni { .. } => match self.openni_track(child, parent) {
                Some(track) => (track, tracked(t.translation)),
                None => return,
            },
            Role::Kinect2 {
                joint,
                user,
                person,
            } => {
                match &self.frames[parent].role {
                    Role::Kinect2 {
                        joint: parent_joint,
                        person: parent_person,
                        ..
                    } if parent_person == person => {
                        self.kinect2_bones.insert((parent_joint, joint));
                    }
                    // This link leaves the person's subtree: its parent is the camera frame.
                    _ => {
                        if self.roots.get(person) != Some(&parent) {
                            self.roots.insert(person.clone(), parent);
                        }
                    }
                }
                // Before the first transform that reaches the camera there is no frame to report in.
                let Some(&root) = self.roots.get(person) else {
                    return;
                };
                let position = match self.compose(child, stamp_ns) {
                    Some((frame, pose)) if frame == root => tracked(pose.translation.vector.into()),
                    _ => None,
                };
                let key = (user.clone(), *joint, self.frames[root].name.clone());
                (self.track(key), position)
            }
        };
        self.tracks[track]
            .1
            .push(TrackSample { stamp_ns, position });
    }

    /// Reserves room in every track for the samples still to come if the recording goes on as it did:
    /// `done` of it has been read ([`SampleStore::reserve_for_the_rest`]).
    pub fn reserve_for_the_rest(&mut self, done: f64) {
        for (_, samples) in &mut self.tracks {
            samples.reserve_for_the_rest(done);
        }
    }

    /// Adds the samples of one piece of a bag whose frames are numbered by their position in `names`:
    /// `runs` (each the samples of one openni joint track, in file order), the other `transforms` in file
    /// order, then of each left-out transform its track's earliest sample, the only sample such a track
    /// has.
    pub fn push_numbered<'t>(
        &mut self,
        names: &[String],
        runs: &[Run],
        transforms: &[Transform<u32>],
        left_out: impl Iterator<Item = &'t Transform<u32>>,
    ) {
        let frames: Vec<FrameId> = names.iter().map(|name| self.frame(name)).collect();
        let ids = |child: u32, parent: u32| (frames[child as usize], frames[parent as usize]);
        for run in runs {
            let (FrameId(child), FrameId(parent)) = ids(run.child, run.parent);
            self.frames[child].is_child = true;
            if let Some(track) = self.openni_track(child, parent) {
                self.tracks[track].1.extend_from_slice(&run.samples);
            }
        }
        for t in transforms {
            let (child, parent) = ids(t.child, t.parent);
            self.push_frames(t.stamp_ns, child, parent, t);
        }
        for t in left_out {
            let (child, parent) = ids(t.child, t.parent);
            self.push_earliest(t.stamp_ns, child, parent, t);
        }
    }

    /// Of a transform whose samples are left out (an openni joint other than the one needed,
    /// [`super::ros_topics::TfSamples`]): keeps its track's earliest sample, the only one such a track has.
    fn push_earliest<F>(
        &mut self,
        stamp_ns: u64,
        FrameId(child): FrameId,
        FrameId(parent): FrameId,
        t: &Transform<F>,
    ) {
        self.frames[child].is_child = true;
        let Some(track) = self.openni_track(child, parent) else {
            return;
        };
        self.tracks[track].1.keep_earliest(TrackSample {
            stamp_ns,
            position: tracked(t.translation),
        });
    }

    /// The track of an openni joint frame seen in `parent`; `None` for other frames.
    fn openni_track(&mut self, child: usize, parent: usize) -> Option<usize> {
        let Role::Openni { joint, user } = &self.frames[child].role else {
            return None;
        };
        self.openni_seen = true;
        if let Some(&(_, track)) = self.frames[child].routes.iter().find(|r| r.0 == parent) {
            return Some(track);
        }
        let key = (user.clone(), *joint, self.frames[parent].name.clone());
        let track = self.track(key);
        self.frames[child].routes.push((parent, track));
        Some(track)
    }

    fn track(&mut self, key: TrackKey) -> usize {
        if let Some(&i) = self.track_index.get(&key) {
            return i;
        }
        self.tracks.push((key.clone(), S::default()));
        self.track_index.insert(key, self.tracks.len() - 1);
        self.tracks.len() - 1
    }

    /// The pose of `child` in its chain's root frame, if every link is known and fresh.
    fn compose(&self, child: usize, stamp_ns: u64) -> Option<(usize, Isometry3<f64>)> {
        let Role::Kinect2 { person, .. } = &self.frames[child].role else {
            return None;
        };
        let mut pose = Isometry3::identity();
        let mut frame = child;
        for _ in 0..MAX_CHAIN {
            match &self.frames[frame].role {
                Role::Kinect2 { person: p, .. } if p == person => {
                    let link = self.frames[frame].link?;
                    if link.stamp_ns.abs_diff(stamp_ns) > CHAIN_SKEW_NS {
                        return None;
                    }
                    pose = link.pose * pose;
                    frame = link.parent;
                }
                _ => return Some((frame, pose)),
            }
        }
        None
    }

    /// The tracks, bones and non-joint frames of everything pushed.
    pub fn finish(mut self) -> Skeleton<S> {
        self.tracks.sort_by(|a, b| a.0.cmp(&b.0));
        let other_frames: BTreeSet<&str> = self
            .frames
            .iter()
            .filter(|f| f.role == Role::Other && f.is_child)
            .map(|f| f.name.as_str())
            .collect();
        let mut bones: Vec<(String, String)> = self
            .kinect2_bones
            .iter()
            .map(|&(a, b)| (a.to_owned(), b.to_owned()))
            .collect();
        if self.openni_seen {
            bones.extend(
                OPENNI_BONES
                    .iter()
                    .map(|&(a, b)| (a.to_owned(), b.to_owned())),
            );
            bones.sort();
            bones.dedup();
        }
        Skeleton {
            other_frames: other_frames.into_iter().map(str::to_owned).collect(),
            bones,
            tracks: self
                .tracks
                .into_iter()
                .map(|((user, joint, frame_id), samples)| Track {
                    joint: joint.to_owned(),
                    user: Some(user),
                    frame_id,
                    episode: 0,
                    samples,
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf<'a>(
        stamp_ns: u64,
        parent: &'a str,
        child: &'a str,
        translation: [f64; 3],
        rotation: [f64; 4],
    ) -> StampedTransform<'a> {
        StampedTransform {
            stamp_ns,
            parent,
            child,
            translation,
            rotation,
        }
    }

    #[test]
    fn frame_roles() {
        assert_eq!(
            role_of("right_hand_1"),
            Role::Openni {
                joint: "right_hand",
                user: "1".into()
            }
        );
        assert_eq!(
            role_of("torso_12"),
            Role::Openni {
                joint: "torso",
                user: "12".into()
            }
        );
        assert_eq!(role_of("right_wrist_1"), Role::Other);
        assert_eq!(
            role_of("tracker/left_foot_2"),
            Role::Openni {
                joint: "left_foot",
                user: "2".into()
            }
        );
        assert_eq!(role_of("camera_link"), Role::Other);
        assert_eq!(
            role_of("kinect/user_3/right_hand"),
            Role::Kinect2 {
                joint: "right_hand",
                user: "3".into(),
                person: "kinect/user_3".into()
            }
        );
        assert_eq!(role_of("kinect/user_3/calibrationOrigin"), Role::Other);
        assert_eq!(canonical_joint("HandRight"), Some("right_hand"));
        assert_eq!(canonical_joint("RightHand"), Some("right_hand"));
        assert_eq!(canonical_joint("Head"), Some("head"));
    }

    #[test]
    fn kinect2_chain_composes_rotations_and_goes_stale() {
        let mut b: SkeletonBuilder = SkeletonBuilder::default();
        let quarter_z = [
            0.0,
            0.0,
            std::f64::consts::FRAC_1_SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
        ];
        // Torso 1 m ahead of the camera, turned 90° about z; the elbow 0.5 m along the torso's x axis.
        b.push(
            100,
            &tf(100, "/cam", "/k/user_1/torso", [0.0, 0.0, 1.0], quarter_z),
        );
        b.push(
            101,
            &tf(
                101,
                "/k/user_1/torso",
                "/k/user_1/right_elbow",
                [0.5, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ),
        );
        // Much later the elbow again, without a fresh torso: untracked, not a mix of two moments.
        b.push(
            100 + 2 * CHAIN_SKEW_NS,
            &tf(
                0,
                "/k/user_1/torso",
                "/k/user_1/right_elbow",
                [0.5, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ),
        );
        let s = b.finish();
        let elbow = s.tracks.iter().find(|t| t.joint == "right_elbow").unwrap();
        assert_eq!(elbow.frame_id, "cam");
        let p = elbow.samples[0].position.unwrap();
        assert!((p - Vector3::new(0.0, 0.5, 1.0)).norm() < 1e-12, "{p}");
        assert_eq!(elbow.samples[1].position, None);
        assert_eq!(
            s.bones,
            vec![("torso".to_owned(), "right_elbow".to_owned())]
        );
    }

    #[test]
    fn openni_frames_keep_their_parent_and_zero_is_untracked() {
        let mut b: SkeletonBuilder = SkeletonBuilder::default();
        b.push(
            5,
            &tf(
                5,
                "/openni_depth_frame",
                "/left_hand_2",
                [1.0, 2.0, 3.0],
                [0.0, 0.0, 0.0, 1.0],
            ),
        );
        b.push(
            6,
            &tf(
                6,
                "openni_depth_frame",
                "left_hand_2",
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ),
        );
        b.push(
            6,
            &tf(
                6,
                "world",
                "camera_link",
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ),
        );
        let s = b.finish();
        assert_eq!(s.tracks.len(), 1);
        let t = &s.tracks[0];
        assert_eq!(
            (t.joint.as_str(), t.user.as_deref(), t.frame_id.as_str()),
            ("left_hand", Some("2"), "openni_depth_frame")
        );
        assert_eq!(t.samples[0].position, Some(Vector3::new(1.0, 2.0, 3.0)));
        assert_eq!(t.samples[1].position, None);
        assert_eq!(s.other_frames, vec!["camera_link".to_owned()]);
        assert_eq!(s.bones.len(), OPENNI_BONES.len());
    }
}
