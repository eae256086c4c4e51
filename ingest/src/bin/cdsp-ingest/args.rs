//! The arguments of `cdsp-ingest` (their doc comments are its `--help`), the settings they give, and which
//! of the three modes (one file, one file per recording, one merged file) they ask for.

use anyhow::Result;
use clap::Parser;
use ingest::options::IngestOptions;
use std::path::PathBuf;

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

    #[command(flatten)]
    pub options: IngestOptions,

    /// Print a machine-readable JSON summary on stdout instead of the report table.
    #[arg(long)]
    pub json: bool,

    #[command(flatten)]
    pub log: cli::LogArgs,

    #[command(flatten)]
    pub viewer: viewer_blueprints::ViewerArgs,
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

/// The viewer's options, which show a skeleton: joint states (`--joint-state`) have none to show.
const VIEWER_OPTIONS: [&str; 3] = ["rrd", "spawn", "connect"];

impl cli::CheckedArgs for Cli {
    /// Options that have no effect in the mode chosen are refused, naming what they belong to. (Those that
    /// need one recording are checked once directories are searched: [`Cli::check_batch`].)
    fn check(&self, given: &cli::Given) -> Result<(), String> {
        if self.list {
            return given.only_for(&NOT_LISTED, false, "ingesting (-o)", "--list");
        }
        let flag = |id: &str| given.flag(id);
        self.options.check_values(&flag)?;
        let skeleton = self.options.joint_state.is_none();
        given.only_for(&VIEWER_OPTIONS, skeleton, "skeletons", "--joint-state")?;
        self.options.check_combination(&|id| given.has(id), &flag)?;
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
        if recordings > 1 && !self.options.segments.is_empty() {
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
