//! Joint-name tables of the skeleton trackers cdsp reads, mapped to cdsp's canonical snake_case names
//! (openni_tracker style: `right_hand`, `left_wrist`, `spine_base`, ...).
//!
//! Every source reports its joints in its own spelling (Kinect v2 `HandRight`, Azure Kinect `HAND_RIGHT`,
//! kinect2_tracker `hand_right`); the pipeline selects joints by the canonical name only, so `--joint
//! right_hand` means the same body part whatever the recording came from.

use crate::recording::{Format, NaturalSegmentation, Recording, TopicInfo, Track, TrackSample};
use nalgebra::Vector3;
use std::collections::{BTreeMap, HashMap, HashSet};

/// The joints of one tracker in its index order, with the bones that connect them.
#[derive(Debug)]
pub struct JointTable {
    /// Human-readable tracker name, used in error messages.
    pub tracker: &'static str,
    /// `(source name, canonical name)` in the tracker's index order.
    joints: &'static [(&'static str, &'static str)],
    /// Alternative source spellings `(alias, index)`; Azure's SDK renamed `SPINE_NAVAL` to `SPINE_NAVEL`.
    aliases: &'static [(&'static str, usize)],
    /// Bones as pairs of joint indices (parent, child).
    bones: &'static [(usize, usize)],
}

impl JointTable {
    /// How many joints the tracker has.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Whether the table has no joints.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The canonical name of joint `index`, if the tracker has that many joints.
    pub fn canonical(&self, index: usize) -> Option<&'static str> {
        self.joints.get(index).map(|&(_, c)| c)
    }

    /// The tracker's own name of joint `index`.
    pub fn source_name(&self, index: usize) -> Option<&'static str> {
        self.joints.get(index).map(|&(s, _)| s)
    }

    /// The index of a joint given in the tracker's own spelling (exact, or an accepted alias).
    pub fn index_of(&self, source_name: &str) -> Option<usize> {
        self.joints
            .iter()
            .position(|&(s, _)| s == source_name)
            .or_else(|| {
                self.aliases
                    .iter()
                    .find(|&&(a, _)| a == source_name)
                    .map(|&(_, i)| i)
            })
    }

    /// The tracker's own names, in index order (for "joints that exist" messages).
    pub fn source_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.joints.iter().map(|&(s, _)| s)
    }

    /// Bones as pairs of canonical names, for [`crate::Recording::bones`].
    pub fn bones(&self) -> Vec<(String, String)> {
        self.bones
            .iter()
            .map(|&(a, b)| (self.joints[a].1.to_string(), self.joints[b].1.to_string()))
            .collect()
    }
}

/// Kinect for Windows SDK v2 `JointType` (25 joints; NTU RGB+D uses the same order).
pub const KINECT_V2: JointTable = JointTable {
    tracker: "Kinect v2",
    joints: &[
        ("SpineBase", "spine_base"),
        ("SpineMid", "spine_mid"),
        ("Neck", "neck"),
        ("Head", "head"),
        ("ShoulderLeft", "left_shoulder"),
        ("ElbowLeft", "left_elbow"),
        ("WristLeft", "left_wrist"),
        ("HandLeft", "left_hand"),
        ("ShoulderRight", "right_shoulder"),
        ("ElbowRight", "right_elbow"),
        ("WristRight", "right_wrist"),
        ("HandRight", "right_hand"),
        ("HipLeft", "left_hip"),
        ("KneeLeft", "left_knee"),
        ("AnkleLeft", "left_ankle"),
        ("FootLeft", "left_foot"),
        ("HipRight", "right_hip"),
        ("KneeRight", "right_knee"),
        ("AnkleRight", "right_ankle"),
        ("FootRight", "right_foot"),
        ("SpineShoulder", "spine_shoulder"),
        ("HandTipLeft", "left_hand_tip"),
        ("ThumbLeft", "left_thumb"),
        ("HandTipRight", "right_hand_tip"),
        ("ThumbRight", "right_thumb"),
    ],
    aliases: &[],
    bones: &[
        (0, 1),
        (1, 20),
        (20, 2),
        (2, 3),
        (20, 4),
        (4, 5),
        (5, 6),
        (6, 7),
        (7, 21),
        (6, 22),
        (20, 8),
        (8, 9),
        (9, 10),
        (10, 11),
        (11, 23),
        (10, 24),
        (0, 12),
        (12, 13),
        (13, 14),
        (14, 15),
        (0, 16),
        (16, 17),
        (17, 18),
        (18, 19),
    ],
};

/// Azure Kinect Body Tracking SDK `k4abt_joint_id_t` (32 joints).
pub const AZURE_KINECT: JointTable = JointTable {
    tracker: "Azure Kinect",
    joints: &[
        ("PELVIS", "pelvis"),
        ("SPINE_NAVEL", "spine_navel"),
        ("SPINE_CHEST", "spine_chest"),
        ("NECK", "neck"),
        ("CLAVICLE_LEFT", "left_clavicle"),
        ("SHOULDER_LEFT", "left_shoulder"),
        ("ELBOW_LEFT", "left_elbow"),
        ("WRIST_LEFT", "left_wrist"),
        ("HAND_LEFT", "left_hand"),
        ("HANDTIP_LEFT", "left_hand_tip"),
        ("THUMB_LEFT", "left_thumb"),
        ("CLAVICLE_RIGHT", "right_clavicle"),
        ("SHOULDER_RIGHT", "right_shoulder"),
        ("ELBOW_RIGHT", "right_elbow"),
        ("WRIST_RIGHT", "right_wrist"),
        ("HAND_RIGHT", "right_hand"),
        ("HANDTIP_RIGHT", "right_hand_tip"),
        ("THUMB_RIGHT", "right_thumb"),
        ("HIP_LEFT", "left_hip"),
        ("KNEE_LEFT", "left_knee"),
        ("ANKLE_LEFT", "left_ankle"),
        ("FOOT_LEFT", "left_foot"),
        ("HIP_RIGHT", "right_hip"),
        ("KNEE_RIGHT", "right_knee"),
        ("ANKLE_RIGHT", "right_ankle"),
        ("FOOT_RIGHT", "right_foot"),
        ("HEAD", "head"),
        ("NOSE", "nose"),
        ("EYE_LEFT", "left_eye"),
        ("EAR_LEFT", "left_ear"),
        ("EYE_RIGHT", "right_eye"),
        ("EAR_RIGHT", "right_ear"),
    ],
    aliases: &[("SPINE_NAVAL", 1)],
    bones: &[
        (0, 1),
        (1, 2),
        (2, 3),
        (2, 4),
        (4, 5),
        (5, 6),
        (6, 7),
        (7, 8),
        (8, 9),
        (7, 10),
        (2, 11),
        (11, 12),
        (12, 13),
        (13, 14),
        (14, 15),
        (15, 16),
        (14, 17),
        (0, 18),
        (18, 19),
        (19, 20),
        (20, 21),
        (0, 22),
        (22, 23),
        (23, 24),
        (24, 25),
        (3, 26),
        (26, 27),
        (26, 28),
        (26, 29),
        (26, 30),
        (26, 31),
    ],
};

/// Folds case and separators so that `HandRight`, `HAND_RIGHT` and `hand_right` compare equal.
fn fold(name: &str) -> String {
    name.chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .map(|c| c.to_ascii_lowercase())
        .collect()
}

/// The canonical name of a joint spelled the way any known tracker spells it (Kinect v2 `HandRight`,
/// Azure `HAND_RIGHT`, kinect2_tracker `hand_right`, or already canonical `right_hand`), ignoring case
/// and `_`/`-` separators. `None` for names no table knows.
pub fn canonical_name(name: &str) -> Option<&'static str> {
    let key = fold(name);
    [&KINECT_V2, &AZURE_KINECT].into_iter().find_map(|table| {
        let by_source = table
            .joints
            .iter()
            .find(|&&(s, c)| fold(s) == key || fold(c) == key)
            .map(|&(_, c)| c);
        by_source.or_else(|| {
            table
                .aliases
                .iter()
                .find(|&&(a, _)| fold(a) == key)
                .map(|&(_, i)| table.joints[i].1)
        })
    })
}

/// Collects the samples of skeleton exports (one row or frame per body at a time) into one
/// [`Track`] per (joint, body), in order of first appearance, so every skeleton source builds its
/// [`Recording`] the same way.
pub struct SkeletonTracks<'t> {
    table: &'t JointTable,
    frame_id: &'static str,
    tracks: Vec<Track>,
    index: HashMap<(Option<String>, &'static str), usize>,
}

impl<'t> SkeletonTracks<'t> {
    /// An empty collector for a tracker's joints, every track in `frame_id`.
    pub fn new(table: &'t JointTable, frame_id: &'static str) -> Self {
        Self {
            table,
            frame_id,
            tracks: Vec::new(),
            index: HashMap::new(),
        }
    }

    /// Adds one sample. A position that is all zeros or not finite is what trackers report for a joint
    /// they lost, so it becomes an untracked (`None`) sample, as does `tracked == false`.
    pub fn push(
        &mut self,
        body: Option<&str>,
        joint: &'static str,
        stamp_ns: u64,
        position: Vector3<f64>,
        tracked: bool,
    ) {
        let lost = position == Vector3::zeros() || !position.iter().all(|v| v.is_finite());
        let sample = TrackSample {
            stamp_ns,
            position: (tracked && !lost).then_some(position),
        };
        let key = (body.map(str::to_string), joint);
        let next = self.tracks.len();
        let i = *self.index.entry(key).or_insert(next);
        if i == next {
            self.tracks.push(Track {
                joint: joint.to_string(),
                user: body.map(str::to_string),
                frame_id: self.frame_id.to_string(),
                episode: 0,
                samples: Vec::new(),
            });
        }
        self.tracks[i].samples.push(sample);
    }

    /// The recording: continuous (cut at rest later), with the table's bones between joints present.
    pub fn finish(self, format: Format, topics: BTreeMap<String, TopicInfo>) -> Recording {
        let present: HashSet<&str> = self.tracks.iter().map(|t| t.joint.as_str()).collect();
        let bones = self
            .table
            .bones()
            .into_iter()
            .filter(|(a, b)| present.contains(a.as_str()) && present.contains(b.as_str()))
            .collect();
        Recording {
            format,
            dim: 3,
            tracks: self.tracks,
            segmentation: NaturalSegmentation::Continuous,
            topics,
            bones,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_have_the_sdk_sizes_and_indices() {
        assert_eq!(KINECT_V2.len(), 25);
        assert_eq!(KINECT_V2.canonical(11), Some("right_hand"));
        assert_eq!(KINECT_V2.canonical(24), Some("right_thumb"));
        assert_eq!(AZURE_KINECT.len(), 32);
        assert_eq!(AZURE_KINECT.canonical(8), Some("left_hand"));
        assert_eq!(AZURE_KINECT.canonical(15), Some("right_hand"));
        assert_eq!(
            KINECT_V2.bones().len(),
            24,
            "a tree of 25 joints has 24 bones"
        );
        assert_eq!(
            AZURE_KINECT.bones().len(),
            31,
            "a tree of 32 joints has 31 bones"
        );
    }

    #[test]
    fn every_joint_is_in_exactly_one_bone_as_child_except_the_root() {
        for table in [&KINECT_V2, &AZURE_KINECT] {
            let mut children: Vec<usize> = table.bones.iter().map(|&(_, c)| c).collect();
            children.sort();
            children.dedup();
            assert_eq!(children.len(), table.len() - 1, "{}", table.tracker);
            assert!(
                !children.contains(&0),
                "{}: joint 0 is the root",
                table.tracker
            );
        }
    }

    #[test]
    fn canonical_names_are_unique_per_table() {
        for table in [&KINECT_V2, &AZURE_KINECT] {
            let mut names: Vec<&str> = (0..table.len())
                .filter_map(|i| table.canonical(i))
                .collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), table.len(), "{}", table.tracker);
        }
    }

    #[test]
    fn both_azure_spellings_of_the_navel_are_accepted() {
        assert_eq!(AZURE_KINECT.index_of("SPINE_NAVEL"), Some(1));
        assert_eq!(AZURE_KINECT.index_of("SPINE_NAVAL"), Some(1));
        assert_eq!(canonical_name("SPINE_NAVAL"), Some("spine_navel"));
    }

    #[test]
    fn skeleton_tracks_split_by_body_and_mark_lost_joints() {
        let mut tracks = SkeletonTracks::new(&KINECT_V2, "cam");
        tracks.push(
            Some("7"),
            "right_hand",
            1,
            Vector3::new(1.0, 2.0, 3.0),
            true,
        );
        tracks.push(
            Some("9"),
            "right_hand",
            1,
            Vector3::new(4.0, 5.0, 6.0),
            true,
        );
        tracks.push(Some("7"), "right_hand", 2, Vector3::zeros(), true);
        tracks.push(
            Some("7"),
            "right_hand",
            3,
            Vector3::new(f64::NAN, 0.0, 1.0),
            true,
        );
        tracks.push(
            Some("7"),
            "right_hand",
            4,
            Vector3::new(1.0, 1.0, 1.0),
            false,
        );
        tracks.push(
            Some("7"),
            "right_wrist",
            4,
            Vector3::new(1.0, 1.0, 1.0),
            true,
        );
        let rec = tracks.finish(Format::KinectV2Csv, BTreeMap::new());
        assert_eq!(rec.tracks.len(), 3);
        let seven: Vec<_> = rec
            .tracks_of("right_hand", Some("7"))
            .next()
            .unwrap()
            .samples
            .iter()
            .map(|s| s.position)
            .collect();
        assert_eq!(
            seven,
            vec![Some(Vector3::new(1.0, 2.0, 3.0)), None, None, None]
        );
        assert_eq!(
            rec.bones,
            vec![("right_wrist".to_string(), "right_hand".to_string())]
        );
    }

    #[test]
    fn any_spelling_maps_to_the_canonical_name() {
        for spelling in [
            "HandRight",
            "HAND_RIGHT",
            "hand_right",
            "right_hand",
            "Right-Hand",
        ] {
            assert_eq!(canonical_name(spelling), Some("right_hand"), "{spelling}");
        }
        assert_eq!(canonical_name("SpineBase"), Some("spine_base"));
        assert_eq!(canonical_name("HANDTIP_LEFT"), Some("left_hand_tip"));
        assert_eq!(canonical_name("tail"), None);
    }
}
