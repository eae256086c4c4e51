//! The arguments of `cdsp-ingest` (their doc comments are its `--help`), the settings they give, and which
//! of the three modes (one file, one file per recording, one merged file) they ask for.

use anyhow::Result;
use clap::Parser;
use ingest::pipeline::{RestThresholds, Settings, Smoothing, Window};
use ingest::sources::joint_state::{self, JointStateRequest};
use ingest::sources::SourceOptions;
use std::path::PathBuf;
use std::str::FromStr;

/// Turn a recording of human reaching motions into demonstrations (demos.mcap) for `cdsp-learn`.
///
/// Reads a ROS 1 bag (openni_tracker or kinect2_tracker /tf, or a PointStamped / PoseStamped /
/// TransformStamped topic), a rosbag2 bag (MCAP or sqlite3 storage, or its directory), a Kinect v2 CSV or
/// NTU RGB+D .skeleton export, an Azure Kinect body-tracking JSON, or a LASA handwriting .mat file. It
/// picks one joint of one person, splits the track at tracking loss, smooths it (Savitzky–Golay on the
/// real, uneven time stamps), cuts it into motions from rest to rest, keeps the motions that end at the
/// common goal, and writes positions and central-difference velocities per demonstration, with a
/// `cdsp.ingest` record of the source's SHA-256 and every setting. It prints a report of what it kept,
/// dropped and why. The format of each channel is described in docs/contract.md.
///
/// Kinesthetic teaching: --joint-state TOPIC reads sensor_msgs/JointState messages instead (ROS 1 bags and
/// rosbag2), of the joints named by --joints (in that order) or --arm (Baxter's seven arm joints); the
/// demonstrations are joint configurations, speeds in rad/s and distances in rad.
///
/// Batch use (docs/pipeline.md): give several recordings or directories (searched recursively for
/// recordings of the known formats, skipping *.demos.mcap outputs; a directory holding metadata.yaml is one
/// rosbag2 bag) and either
/// `-o DIR/` for one demos file per recording, named <stem>.demos.mcap, or `-o merged.mcap --merge` for one
/// file with the demonstrations of every recording. Recordings are read in parallel; the output does not
/// depend on the number of threads.
#[derive(Debug, Parser)]
#[command(
    name = "cdsp-ingest",
    version,
    verbatim_doc_comment,
    after_help = "Exit status: 0 when every recording was ingested; 1 when any failed (bad input, no \
demonstration, unwritable output; with several recordings each failure is reported with its file name, the \
others' outputs are written, and --merge writes nothing); 2 for invalid options; 130 when interrupted \
(no output is left behind)."
)]
pub struct Cli {
    /// The recording(s) to read: files (format detected from their first bytes and extension), rosbag2
    /// bag directories, or directories to search recursively for recordings.
    #[arg(value_name = "RECORDING", required = true)]
    pub inputs: Vec<PathBuf>,

    /// Where to write demos.mcap (written to a temporary file and renamed, never over the input). With
    /// several recordings: a directory (an existing one, or a path ending in /) for one file per
    /// recording, or the merged file with --merge.
    #[arg(
        short,
        long,
        value_name = "DEMOS.MCAP|DIR/",
        required_unless_present_any = ["list", "output_dir"]
    )]
    pub output: Option<PathBuf>,

    /// Write one demos file per recording into DIR (created if missing), named after the recording:
    /// a.bag -> DIR/a.demos.mcap, a rosbag2 directory d/ -> DIR/d.demos.mcap. Two recordings that would
    /// get the same name are an error before anything is read.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "merge", "list"])]
    pub output_dir: Option<PathBuf>,

    /// Write the demonstrations of every recording into the one file given by -o, in the order the
    /// recordings are found (arguments in order, directories sorted by name); its cdsp.ingest record lists
    /// every recording with its sha256. The recordings must agree on joint, frame and dimension.
    #[arg(long, requires = "output")]
    pub merge: bool,

    /// Batch use: recordings read at the same time (default: one per CPU core).
    #[arg(short, long, value_name = "N")]
    pub jobs: Option<usize>,

    /// Print what the recording holds (topics with type and message count, frames, users, joints,
    /// each track's time span and tracked samples) and exit without writing anything. Only --topic and
    /// --json apply; the options of ingesting are refused with it.
    #[arg(long)]
    pub list: bool,

    /// Joint to learn from, by its canonical name (openni_tracker style: right_hand, left_elbow, ...).
    /// Default: right_hand, or the only joint of a single-joint recording (LASA's pen).
    #[arg(long)]
    pub joint: Option<String>,

    /// Person to learn from (the tracker's user number or body id). Default: the only user, or the one
    /// whose joint is tracked in the most samples (the report says which).
    #[arg(long)]
    pub user: Option<String>,

    /// Read this topic instead of /tf (ROS bags only): geometry_msgs PointStamped, PoseStamped,
    /// TransformStamped, or a TF message topic.
    #[arg(long)]
    pub topic: Option<String>,

    /// Read joint states (sensor_msgs/JointState) from this topic instead of a skeleton: kinesthetic
    /// demonstrations in joint space, of the joints chosen with --joints or --arm. Messages that lack a
    /// chosen joint (Baxter's gripper messages on /robot/joint_states) are no sample; revolute joints are
    /// unwrapped (a step of more than π between readings is a wrap); the speeds of --rest-speed and --move-speed are
    /// in rad/s and --goal-radius in rad.
    #[arg(long, value_name = "TOPIC")]
    pub joint_state: Option<String>,

    /// With --joint-state: the joints to learn from, by name, in the order of the state's coordinates
    /// (2 to 8 joints).
    #[arg(long, value_name = "J1,J2,...", value_delimiter = ',', num_args = 1..)]
    pub joints: Vec<String>,

    /// With --joint-state: Baxter's seven joints of this arm, <arm>_s0, <arm>_s1, <arm>_e0, <arm>_e1,
    /// <arm>_w0, <arm>_w1, <arm>_w2.
    #[arg(long, value_parser = ["left", "right"])]
    pub arm: Option<String>,

    /// With --joint-state: these of the chosen joints are prismatic (positions in metres, speeds in m/s, never
    /// unwrapped); every other joint is revolute (radians). A JointState message does not say which is which.
    #[arg(long, value_name = "J1,J2,...", value_delimiter = ',', num_args = 1..)]
    pub prismatic: Vec<String>,

    /// Use this window, in seconds since the recording's first sample, as one demonstration instead of
    /// cutting at rest (repeatable: --segment 1.5:3.2 --segment 5:7). Windows must lie inside continuous
    /// tracking.
    #[arg(long = "segment", value_name = "T0:T1")]
    pub segments: Vec<Window>,

    /// Keep every motion, also those that do not end at the common goal (by default the strokes back to
    /// the next start are dropped, and the report lists them).
    #[arg(long)]
    pub keep_all: bool,

    /// Smoothing before differentiation: WINDOW,ORDER of a Savitzky–Golay fit (odd window in samples,
    /// polynomial order below it, fitted on the real time stamps), or `none`.
    #[arg(long, value_name = "WINDOW,ORDER|none", default_value_t = Settings::defaults_for(3).smoothing)]
    pub smooth: Smoothing,

    /// Cutting at rest (not with --segment): speed (units/s, m/s for 3-D data) below which the joint is
    /// at rest; motions end at the first sample below it.
    #[arg(long, value_name = "SPEED", default_value_t = RestThresholds::default().rest_speed)]
    pub rest_speed: f64,

    /// Cutting at rest: speed a motion must reach somewhere to count as a motion rather than tracking
    /// noise.
    #[arg(long, value_name = "SPEED", default_value_t = RestThresholds::default().move_speed)]
    pub move_speed: f64,

    /// Cutting at rest: motions shorter than this many seconds are dropped.
    #[arg(long, value_name = "SECONDS", default_value_t = RestThresholds::default().min_duration_s)]
    pub min_duration: f64,

    /// Fastest believable joint speed (units/s); faster steps are tracking jumps: an isolated spike is
    /// dropped, a lasting jump splits the track. `none` disables the check. Default: 5 (m/s) for 3-D
    /// data, none for 2-D benchmarks whose units are not metres.
    #[arg(long, value_name = "SPEED|none")]
    pub max_speed: Option<SpeedLimit>,

    /// Longest stretch without a tracked sample (seconds) that a demonstration may span; longer gaps
    /// split the track. Nothing is ever interpolated.
    #[arg(long, value_name = "SECONDS", default_value_t = Settings::defaults_for(3).max_gap_s)]
    pub max_gap: f64,

    /// End points within this distance (units, m for 3-D data) of the centre of the dominant cluster of
    /// end points reach the goal.
    #[arg(long, value_name = "DISTANCE", default_value_t = Settings::defaults_for(3).goal_radius)]
    pub goal_radius: f64,

    /// Also write the chosen person's raw skeleton (every tracked joint, unsmoothed) on /tf
    /// (tf2_msgs/msg/TFMessage), so that viewers show the person beside the demonstrations.
    #[arg(long)]
    pub skeleton: bool,

    /// Print a machine-readable JSON summary on stdout instead of the report table.
    #[arg(long)]
    pub json: bool,

    #[command(flatten)]
    pub log: cli::LogArgs,

    #[command(flatten)]
    pub viewer: viewer_blueprints::ViewerArgs,
}

/// `--max-speed`: a number, or `none`.
#[derive(Debug, Clone, Copy)]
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

impl Cli {
    /// The values no recording can be ingested with (a usage error: they do not depend on the data).
    fn check_values(&self) -> Result<(), String> {
        if !(self.rest_speed > 0.0 && self.move_speed >= self.rest_speed) {
            return Err(format!(
                "--rest-speed must be positive and at most --move-speed (got {} and {})",
                self.rest_speed, self.move_speed
            ));
        }
        for (name, v) in [
            ("--min-duration", self.min_duration),
            ("--max-gap", self.max_gap),
            ("--goal-radius", self.goal_radius),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a non-negative number, got {v}"));
            }
        }
        Ok(())
    }

    /// The pipeline settings for `dim`-D data (joint states with --joint-state), checked.
    pub fn settings(&self, dim: usize) -> Result<Settings> {
        self.check_values().map_err(cli::usage)?;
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
        Ok(Settings {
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
        })
    }
}

/// What `--list` does not use: the options of ingesting and of its outputs.
const NOT_LISTED: [&str; 22] = [
    "joint_state",
    "joints",
    "arm",
    "prismatic",
    "output",
    "merge",
    "jobs",
    "joint",
    "user",
    "segments",
    "keep_all",
    "smooth",
    "rest_speed",
    "move_speed",
    "min_duration",
    "max_speed",
    "max_gap",
    "goal_radius",
    "skeleton",
    "rrd",
    "spawn",
    "connect",
];

/// What reading joint states (`--joint-state`) has no use for: the options that choose and show a skeleton.
const NOT_JOINT_STATES: [&str; 7] = [
    "topic", "joint", "user", "skeleton", "rrd", "spawn", "connect",
];

/// The thresholds of cutting at rest, which `--segment` windows replace.
const REST_OPTIONS: [&str; 3] = ["rest_speed", "move_speed", "min_duration"];

impl cli::CheckedArgs for Cli {
    /// Options that have no effect in the mode chosen are refused, naming what they belong to. (Those that
    /// need one recording are checked once directories are searched: [`Cli::check_batch`].)
    fn check(&self, given: &cli::Given) -> Result<(), String> {
        if self.list {
            return given.only_for(&NOT_LISTED, false, "ingesting (-o)", "--list");
        }
        self.check_values()?;
        self.check_joint_states(given)?;
        let at_rest = self.segments.is_empty();
        given.only_for(
            &REST_OPTIONS,
            at_rest,
            "cutting at rest",
            "--segment windows",
        )?;
        let mode = self.mode().map_err(|e| e.to_string())?;
        let one_file = matches!(mode, Mode::Single { .. });
        let to = "batch ingest (-o DIR/, --output-dir or --merge)";
        given.only_for(&["jobs"], !one_file, to, "one recording into one file")
    }
}

/// What the command line asks for.
pub enum Mode {
    /// One recording into one file: the original behaviour, with the report table (or --json) on stdout.
    Single { input: PathBuf, output: PathBuf },
    /// One demos file per recording in `dir`.
    PerInput { dir: PathBuf },
    /// Every recording's demonstrations in one file.
    Merge { output: PathBuf },
}

impl Cli {
    /// `--joint-state` needs its joints (`--joints` or `--arm`, not both), and they need it.
    fn check_joint_states(&self, given: &cli::Given) -> Result<(), String> {
        let reading = self.joint_state.is_some();
        given.only_for(
            &["joints", "arm", "prismatic"],
            reading,
            "--joint-state",
            "a skeleton",
        )?;
        given.only_for(&NOT_JOINT_STATES, !reading, "skeletons", "--joint-state")?;
        if !reading {
            return Ok(());
        }
        let joints = match (self.arm.is_some(), self.joints.is_empty()) {
            (true, false) => return Err("give the joints with --joints or --arm, not both".into()),
            (false, true) => {
                return Err("--joint-state needs the joints to learn from: --joints J1,J2,... or --arm left|right".into())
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
            return Err(format!("joint {} of --joints has no name", empty + 1));
        }
        if let Some(p) = (self.prismatic.iter()).find(|p| !joints.contains(&p.trim().to_owned())) {
            return Err(format!(
                "--prismatic {p} is not one of the chosen joints ({})",
                joints.join(", ")
            ));
        }
        Ok(())
    }

    /// The joints `--joints` or `--arm` name, in order.
    fn chosen_joints(&self) -> Vec<String> {
        match &self.arm {
            Some(arm) => joint_state::baxter_arm(arm),
            None => self.joints.iter().map(|j| j.trim().to_owned()).collect(),
        }
    }

    pub fn source_options(&self) -> SourceOptions {
        SourceOptions {
            topic: self.topic.clone(),
            joint_state: (self.joint_state.clone()).map(|topic| JointStateRequest {
                topic,
                joints: self.chosen_joints(),
                prismatic: self.prismatic.iter().map(|j| j.trim().to_owned()).collect(),
            }),
            joint_names: self.list,
            ..SourceOptions::default()
        }
    }

    pub fn mode(&self) -> Result<Mode> {
        if let Some(dir) = &self.output_dir {
            return Ok(Mode::PerInput { dir: dir.clone() });
        }
        // clap requires it without --output-dir and --list.
        let output = (self.output.clone()).ok_or_else(|| cli::usage("--output is required"))?;
        if self.merge {
            return Ok(Mode::Merge { output });
        }
        // `-o out/` or an existing directory: one file per recording.
        if output.is_dir() || output.as_os_str().to_string_lossy().ends_with('/') {
            return Ok(Mode::PerInput { dir: output });
        }
        match self.inputs.as_slice() {
            [input] => Ok(Mode::Single {
                input: input.clone(),
                output,
            }),
            _ => Err(cli::usage(format!(
                "{} recordings but one output file {}: give -o DIR/ for one demos file per recording, or --merge \
                 to write all their demonstrations into {}",
                self.inputs.len(),
                output.display(),
                output.display()
            ))),
        }
    }

    /// Options that apply to one recording at a time cannot be combined with several.
    pub fn check_batch(&self, recordings: usize) -> Result<()> {
        if recordings > 1 && !self.segments.is_empty() {
            return Err(cli::usage(
                "--segment windows are times in one recording; give one recording with them",
            ));
        }
        if self.viewer.target().is_some() {
            return Err(cli::usage(
                "--rrd/--spawn/--connect show one recording; run cdsp-ingest per recording to view it",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
