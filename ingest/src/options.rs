//! The options of reading and cutting a recording, by name, with their defaults: what `cdsp-ingest` takes on
//! its command line (`--keep-all`) and `cdsp.ingest` as keywords (`keep_all=True`), made into the
//! [`SourceOptions`] and pipeline [`Settings`] of a [`Job`] in one place, with the rules of which go together.
// The fields' doc comments are `cdsp-ingest`'s --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

use crate::job::{Job, SettingsFor};
use crate::pipeline::{RestThresholds, Settings, Smoothing, Window};
use crate::sources::joint_state::{self, JointStateRequest};
use crate::sources::SourceOptions;
use std::str::FromStr;

/// Every option of reading and cutting a recording. The doc comments are `cdsp-ingest`'s `--help`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct IngestOptions {
    /// Joint to learn from, by its canonical name (openni_tracker style: right_hand, left_elbow, ...).
    /// Default: right_hand, or the only joint of a single-joint recording (LASA's pen).
    #[cfg_attr(feature = "cli", arg(long))]
    pub joint: Option<String>,

    /// Person to learn from (the tracker's user number or body id). Default: the only user, or the one
    /// whose joint is tracked in the most samples (the report says which).
    #[cfg_attr(feature = "cli", arg(long))]
    pub user: Option<String>,

    /// Read this topic instead of /tf (ROS bags only): geometry_msgs PointStamped, PoseStamped,
    /// TransformStamped, or a TF message topic.
    #[cfg_attr(feature = "cli", arg(long))]
    pub topic: Option<String>,

    /// Read joint states (sensor_msgs/JointState) from this topic instead of a skeleton: kinesthetic
    /// demonstrations in joint space, of the joints chosen with --joints or --arm. Messages that lack a
    /// chosen joint (Baxter's gripper messages on /robot/joint_states) are no sample; revolute joints are
    /// unwrapped (a step of more than π between readings is a wrap); the speeds of --rest-speed and --move-speed are
    /// in rad/s and --goal-radius in rad.
    #[cfg_attr(feature = "cli", arg(long, value_name = "TOPIC"))]
    pub joint_state: Option<String>,

    /// With --joint-state: the joints to learn from, by name, in the order of the state's coordinates
    /// (2 to 8 joints).
    #[cfg_attr(feature = "cli", arg(long, value_name = "J1,J2,...", value_delimiter = ',', num_args = 1..))]
    pub joints: Vec<String>,

    /// With --joint-state: Baxter's seven joints of this arm, <arm>_s0, <arm>_s1, <arm>_e0, <arm>_e1,
    /// <arm>_w0, <arm>_w1, <arm>_w2.
    #[cfg_attr(feature = "cli", arg(long, value_parser = ["left", "right"]))]
    pub arm: Option<String>,

    /// With --joint-state: these of the chosen joints are prismatic (positions in metres, speeds in m/s, never
    /// unwrapped); every other joint is revolute (radians). A JointState message does not say which is which.
    #[cfg_attr(feature = "cli", arg(long, value_name = "J1,J2,...", value_delimiter = ',', num_args = 1..))]
    pub prismatic: Vec<String>,

    /// Use this window, in seconds since the recording's first sample, as one demonstration instead of
    /// cutting at rest (repeatable: --segment 1.5:3.2 --segment 5:7). Windows must lie inside continuous
    /// tracking.
    #[cfg_attr(feature = "cli", arg(long = "segment", value_name = "T0:T1"))]
    pub segments: Vec<Window>,

    /// Keep every motion, also those that do not end at the common goal (by default the strokes back to
    /// the next start are dropped, and the report lists them).
    #[cfg_attr(feature = "cli", arg(long))]
    pub keep_all: bool,

    /// Smoothing before differentiation: WINDOW,ORDER of a Savitzky–Golay fit (odd window in samples,
    /// polynomial order below it, fitted on the real time stamps), or `none`.
    #[cfg_attr(feature = "cli", arg(long, value_name = "WINDOW,ORDER|none", default_value_t = Settings::defaults_for(3).smoothing))]
    pub smooth: Smoothing,

    /// Cutting at rest (not with --segment): speed (units/s, m/s for 3-D data) below which the joint is
    /// at rest; motions end at the first sample below it.
    #[cfg_attr(feature = "cli", arg(long, value_name = "SPEED", default_value_t = RestThresholds::default().rest_speed))]
    pub rest_speed: f64,

    /// Cutting at rest: speed a motion must reach somewhere to count as a motion rather than tracking
    /// noise.
    #[cfg_attr(feature = "cli", arg(long, value_name = "SPEED", default_value_t = RestThresholds::default().move_speed))]
    pub move_speed: f64,

    /// Cutting at rest: motions shorter than this many seconds are dropped.
    #[cfg_attr(feature = "cli", arg(long, value_name = "SECONDS", default_value_t = RestThresholds::default().min_duration_s))]
    pub min_duration: f64,

    /// Fastest believable joint speed (units/s); faster steps are tracking jumps: an isolated spike is
    /// dropped, a lasting jump splits the track. `none` disables the check. Default: 5 (m/s) for 3-D
    /// data, none for 2-D benchmarks whose units are not metres.
    #[cfg_attr(feature = "cli", arg(long, value_name = "SPEED|none"))]
    pub max_speed: Option<SpeedLimit>,

    /// Longest stretch without a tracked sample (seconds) that a demonstration may span; longer gaps
    /// split the track. Nothing is ever interpolated.
    #[cfg_attr(feature = "cli", arg(long, value_name = "SECONDS", default_value_t = Settings::defaults_for(3).max_gap_s))]
    pub max_gap: f64,

    /// End points within this distance (units, m for 3-D data) of the centre of the dominant cluster of
    /// end points reach the goal.
    #[cfg_attr(feature = "cli", arg(long, value_name = "DISTANCE", default_value_t = Settings::defaults_for(3).goal_radius))]
    pub goal_radius: f64,

    /// Also write the chosen person's raw skeleton (every tracked joint, unsmoothed) on /tf
    /// (tf2_msgs/msg/TFMessage), so that viewers show the person beside the demonstrations.
    #[cfg_attr(feature = "cli", arg(long))]
    pub skeleton: bool,
}

impl Default for IngestOptions {
    fn default() -> Self {
        let (settings, rest) = (Settings::defaults_for(3), RestThresholds::default());
        IngestOptions {
            joint: None,
            user: None,
            topic: None,
            joint_state: None,
            joints: Vec::new(),
            arm: None,
            prismatic: Vec::new(),
            segments: Vec::new(),
            keep_all: false,
            smooth: settings.smoothing,
            rest_speed: rest.rest_speed,
            move_speed: rest.move_speed,
            min_duration: rest.min_duration_s,
            max_speed: None,
            max_gap: settings.max_gap_s,
            goal_radius: settings.goal_radius,
            skeleton: false,
        }
    }
}

/// `--max-speed`: a number, or `none`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimit(pub Option<f64>);

impl FromStr for SpeedLimit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("none") {
            return Ok(Self(None));
        }
        match s.parse::<f64>() {
            Ok(v) if v > 0.0 && v.is_finite() => Ok(Self(Some(v))),
            _ => Err(format!("{s:?} is neither a positive speed nor `none`")),
        }
    }
}

/// What reading joint states (`--joint-state`) has no use for: the options that choose a skeleton.
const NOT_JOINT_STATES: [&str; 4] = ["topic", "joint", "user", "skeleton"];

/// The thresholds of cutting at rest, which `--segment` windows replace.
const REST_OPTIONS: [&str; 3] = ["rest_speed", "move_speed", "min_duration"];

/// How a front end names an option (`--joint-state`, `joint_state`) in messages.
pub type Flag<'a> = &'a dyn Fn(&str) -> String;

impl IngestOptions {
    /// Every option's name but `skeleton` (which writes beside a demos file): what `cdsp.ingest` takes as
    /// keywords.
    pub const NAMES: [&'static str; 16] = [
        "joint",
        "user",
        "topic",
        "joint_state",
        "joints",
        "arm",
        "prismatic",
        "segments",
        "keep_all",
        "smooth",
        "rest_speed",
        "move_speed",
        "min_duration",
        "max_speed",
        "max_gap",
        "goal_radius",
    ];

    /// The values no recording can be ingested with (they do not depend on the data).
    pub fn check_values(&self, flag: Flag<'_>) -> Result<(), String> {
        if !(self.rest_speed > 0.0 && self.move_speed >= self.rest_speed) {
            return Err(format!(
                "{} must be positive and at most {} (got {} and {})",
                flag("rest_speed"),
                flag("move_speed"),
                self.rest_speed,
                self.move_speed
            ));
        }
        for (name, v) in [
            ("min_duration", self.min_duration),
            ("max_gap", self.max_gap),
            ("goal_radius", self.goal_radius),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "{} must be a non-negative number, got {v}",
                    flag(name)
                ));
            }
        }
        Ok(())
    }

    /// The options `given` (by field name) that go together: joint states need their joints (`joints` or
    /// `arm`, not both) and refuse a skeleton's options; `segments` replace the thresholds of cutting at rest.
    pub fn check_combination(
        &self,
        given: &dyn Fn(&str) -> bool,
        flag: Flag<'_>,
    ) -> Result<(), String> {
        let only_for = |ids: &[&str], applies: bool, to: &str, here: &str| match ids
            .iter()
            .find(|id| !applies && given(id))
        {
            Some(id) => Err(format!("{} applies only to {to}, not to {here}", flag(id))),
            None => Ok(()),
        };
        let reading = self.joint_state.is_some();
        only_for(
            &["joints", "arm", "prismatic"],
            reading,
            &flag("joint_state"),
            "a skeleton",
        )?;
        only_for(
            &NOT_JOINT_STATES,
            !reading,
            "skeletons",
            &flag("joint_state"),
        )?;
        only_for(
            &REST_OPTIONS,
            self.segments.is_empty(),
            "cutting at rest",
            &format!("{} windows", flag("segments")),
        )?;
        if reading {
            self.check_joints(flag)?;
        }
        Ok(())
    }

    /// The joints of `--joint-state`: given one way, 2 to 8, each once and named; the prismatic ones among them.
    fn check_joints(&self, flag: Flag<'_>) -> Result<(), String> {
        let joints = match (self.arm.is_some(), self.joints.is_empty()) {
            (true, false) => {
                return Err(format!(
                    "give the joints with {} or {}, not both",
                    flag("joints"),
                    flag("arm")
                ))
            }
            (false, true) => {
                return Err(format!(
                    "{} needs the joints to learn from: {} J1,J2,... or {} left|right",
                    flag("joint_state"),
                    flag("joints"),
                    flag("arm")
                ))
            }
            _ => self.chosen_joints(),
        };
        if !(2..=formats::MAX_DIM).contains(&joints.len()) {
            return Err(format!(
                "{} joints given; a joint-space state has 2 to {} joints",
                joints.len(),
                formats::MAX_DIM
            ));
        }
        if let Some((_, j)) = (joints.iter().enumerate()).find(|(i, j)| joints[..*i].contains(j)) {
            return Err(format!("joint {j} is given twice"));
        }
        if let Some(empty) = joints.iter().position(String::is_empty) {
            return Err(format!(
                "joint {} of {} has no name",
                empty + 1,
                flag("joints")
            ));
        }
        if let Some(p) = (self.prismatic.iter()).find(|p| !joints.contains(&p.trim().to_owned())) {
            return Err(format!(
                "{} {p} is not one of the chosen joints ({})",
                flag("prismatic"),
                joints.join(", ")
            ));
        }
        Ok(())
    }

    /// The joints `--joints` or `--arm` name, in order.
    pub fn chosen_joints(&self) -> Vec<String> {
        match &self.arm {
            Some(arm) => joint_state::baxter_arm(arm),
            None => self.joints.iter().map(|j| j.trim().to_owned()).collect(),
        }
    }

    /// What to read from the recording; `joint_names` for `--list`.
    pub fn source_options(&self, joint_names: bool) -> SourceOptions {
        SourceOptions {
            topic: self.topic.clone(),
            joint_state: (self.joint_state.clone()).map(|topic| JointStateRequest {
                topic,
                joints: self.chosen_joints(),
                prismatic: self.prismatic.iter().map(|j| j.trim().to_owned()).collect(),
            }),
            joint_names,
            ..SourceOptions::default()
        }
    }

    /// The pipeline settings for `dim`-D data (joint states with `joint_state`); the values are checked by
    /// [`IngestOptions::check_values`].
    pub fn settings(&self, dim: usize) -> Settings {
        let defaults = if self.joint_state.is_some() {
            Settings::defaults_for_joints()
        } else {
            Settings::defaults_for(dim)
        };
        let rest = RestThresholds {
            rest_speed: self.rest_speed,
            move_speed: self.move_speed,
            min_duration_s: self.min_duration,
        };
        Settings {
            joint: self.joint.clone(),
            user: self.user.clone(),
            smoothing: self.smooth,
            max_speed: self.max_speed.map_or(defaults.max_speed, |l| l.0),
            max_gap_s: self.max_gap,
            // Fixed by the kind of data: skeleton trackers report lost joints as zero (most sources already
            // mark those untracked themselves), benchmarks end exactly at the origin.
            zero_is_untracked: defaults.zero_is_untracked,
            windows: self.segments.clone(),
            rest,
            goal_radius: self.goal_radius,
            keep_all: self.keep_all,
        }
    }

    /// The job of these options: `settings` gives each recording's pipeline settings by its dimension.
    pub fn job<'a>(&self, settings: SettingsFor<'a>, batch: bool) -> Job<'a> {
        Job {
            source: self.source_options(false),
            joint: self.joint.clone(),
            skeleton: self.skeleton,
            settings,
            batch,
        }
    }
}
