//! [`Recording`]: what every source reader produces — time series of joint positions, per person,
//! before demonstrations are cut out of them. Sources only parse; cleaning and segmentation happen later.
//! A recording's tracks hold every sample, or for `--list` only a summary of them ([`SampleStore`]).

use nalgebra::Vector3;
use std::collections::BTreeMap;

/// The format a recording was read from (defined with the files' provenance, below the stages).
pub use formats::Format;

/// One sample of one joint. `None` means the source reported the joint as not tracked at that time
/// (tracking state 0, a missing transform, an all-zero position); it is kept so that gaps stay visible.
///
/// `V` is the position's type: a 3-D position for skeleton trackers and benchmarks, a joint
/// configuration ([`formats::Point`]) for joint states ([`JointRecording`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSample<V = Vector3<f64>> {
    /// When the sample was taken, in nanoseconds (the source's clock: message stamp or frame time).
    pub stamp_ns: u64,
    /// The joint's position in the track's frame (metres for skeleton trackers, LASA's own units for
    /// LASA); `None` when not tracked.
    pub position: Option<V>,
}

/// Where a source puts each track's samples: all of them, in order (`Vec<TrackSample>`, what the
/// pipeline needs), or only what `--list` shows of them ([`crate::listing::TrackSummary`]), so that
/// listing a bag of gigabytes does not keep its samples.
pub trait SampleStore: Default + std::fmt::Debug + Send {
    /// Adds the next sample.
    fn push(&mut self, sample: TrackSample);
    /// Adds the next samples, in order.
    fn extend_from_slice(&mut self, samples: &[TrackSample]);
    /// For a track that keeps only its earliest sample (its joint's samples are left out,
    /// [`crate::sources::SourceOptions::only_joint`]): keeps `sample` if it is the first or earlier
    /// than the one kept.
    fn keep_earliest(&mut self, sample: TrackSample);
    /// Makes room for the samples still to come if the recording goes on as it did, `done` (a
    /// fraction) of it having been read: growing by doubling would touch twice the memory.
    fn reserve_for_the_rest(&mut self, done: f64);
    /// The store of samples read into a `Vec` (by sources that read whole files at once).
    fn of_samples(samples: Vec<TrackSample>) -> Self;
}

impl SampleStore for Vec<TrackSample> {
    fn push(&mut self, sample: TrackSample) {
        Vec::push(self, sample);
    }

    fn extend_from_slice(&mut self, samples: &[TrackSample]) {
        Vec::extend_from_slice(self, samples);
    }

    fn keep_earliest(&mut self, sample: TrackSample) {
        match self.first_mut() {
            Some(first) if first.stamp_ns <= sample.stamp_ns => {}
            Some(first) => *first = sample,
            None => Vec::push(self, sample),
        }
    }

    fn reserve_for_the_rest(&mut self, done: f64) {
        if done > 0.0 && done < 1.0 {
            let expected = (self.len() as f64 / done * 1.02) as usize;
            self.reserve_exact(expected.saturating_sub(self.len()));
        }
    }

    fn of_samples(samples: Vec<TrackSample>) -> Self {
        samples
    }
}

/// The positions of one joint of one person, in one frame, in time order as the source gave them
/// (the pipeline checks ordering and duplicates; sources do not silently sort).
#[derive(Debug, Clone, PartialEq)]
pub struct Track<S = Vec<TrackSample>> {
    /// Canonical joint name in openni_tracker style: `right_hand`, `left_elbow`, `head`, ...
    /// (sources map their own names, e.g. Kinect v2 `HandRight` or Azure `HAND_RIGHT`, to these).
    pub joint: String,
    /// The person: openni user number, Kinect body id, ...; `None` for single-person sources.
    pub user: Option<String>,
    /// The frame positions are in (after composing chains), without a leading `/`.
    pub frame_id: String,
    /// Index of the episode in files that hold several separate recordings (LASA's 7 demos); 0 otherwise.
    pub episode: usize,
    /// The samples, in the order the source gave them (or their summary).
    pub samples: S,
}

/// How a source is naturally divided into demonstrations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NaturalSegmentation {
    /// A continuous recording of several reaches: cut at rest (speed threshold).
    Continuous,
    /// Each episode is one demonstration (LASA).
    OnePerEpisode,
}

/// Everything one input file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording<S = Vec<TrackSample>> {
    /// Detected format.
    pub format: Format,
    /// 2 for planar data (z is 0), else 3.
    pub dim: usize,
    /// Every joint track of every person in the file.
    pub tracks: Vec<Track<S>>,
    /// How the recording divides into demonstrations.
    pub segmentation: NaturalSegmentation,
    /// Topics (or tables/sections) in the file with their type and message count, for `--list`.
    pub topics: BTreeMap<String, TopicInfo>,
    /// Bones between joints (pairs of canonical joint names) for drawing the skeleton.
    pub bones: Vec<(String, String)>,
}

/// One topic (or table/section) of a file, as `--list` shows it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TopicInfo {
    /// The message type (e.g. `tf2_msgs/TFMessage`), or for exports a description of the content.
    pub type_name: String,
    /// How many messages the topic holds.
    pub messages: u64,
    /// For a `sensor_msgs/JointState` topic read for its names ([`crate::sources::SourceOptions`]): every
    /// joint name its messages carry, in the order first seen; empty otherwise.
    pub joints: Vec<String>,
}

/// The joint states of one `sensor_msgs/JointState` topic, for the joints chosen by name
/// (`--joint-state TOPIC --joints …`): one sample per message, the chosen joints' positions in the order
/// they were chosen (a [`formats::Point`], padded with zeros). A message that lacks one of the chosen
/// joints (Baxter publishes its grippers on the same topic, in messages of their own) gives a sample
/// without a position, like a lost skeleton joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRecording {
    /// Detected format.
    pub format: Format,
    /// Topics in the file with their type and message count.
    pub topics: BTreeMap<String, TopicInfo>,
    /// The topic read.
    pub topic: String,
    /// The header frame of its first message (robots usually leave it empty).
    pub frame_id: String,
    /// The joints chosen, in the state's order.
    pub chosen: Vec<String>,
    /// Every joint name the topic's messages carry, in the order first seen (for errors that list
    /// them).
    pub names: Vec<String>,
    /// One sample per message, in file order.
    pub samples: Vec<TrackSample<formats::Point>>,
    /// Messages that lacked at least one chosen joint.
    pub lacking: usize,
}

impl Recording {
    /// The same recording with its samples in another store.
    pub fn into_store<T: SampleStore>(self) -> Recording<T> {
        let tracks = (self.tracks.into_iter())
            .map(|t| Track {
                joint: t.joint,
                user: t.user,
                frame_id: t.frame_id,
                episode: t.episode,
                samples: T::of_samples(t.samples),
            })
            .collect();
        Recording {
            format: self.format,
            dim: self.dim,
            tracks,
            segmentation: self.segmentation,
            topics: self.topics,
            bones: self.bones,
        }
    }
}

impl<S> Recording<S> {
    /// Tracks of `joint` for `user` (any user when `None`).
    pub fn tracks_of<'a>(
        &'a self,
        joint: &'a str,
        user: Option<&'a str>,
    ) -> impl Iterator<Item = &'a Track<S>> + 'a {
        self.tracks
            .iter()
            .filter(move |t| t.joint == joint && (user.is_none() || t.user.as_deref() == user))
    }

    /// Distinct joint names, sorted.
    pub fn joints(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.tracks.iter().map(|t| t.joint.as_str()).collect();
        v.sort();
        v.dedup();
        v
    }

    /// Distinct users, sorted.
    pub fn users(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self
            .tracks
            .iter()
            .filter_map(|t| t.user.as_deref())
            .collect();
        v.sort();
        v.dedup();
        v
    }
}
