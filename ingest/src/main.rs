//! `cdsp-ingest`: a recording (ROS bag, skeleton export, LASA .mat) in, `demos.mcap` out.
//! A thin CLI over the library: `sources::open` → `pipeline::run` → `write_demos`.

use anyhow::{anyhow, Context, Result};
use clap::Parser;
use contract::{AtomicOutput, Ros2McapWriter};
use indicatif::{ProgressBar, ProgressStyle};
use ingest::pipeline::{tracking, RestThresholds, Settings, Smoothing, Window};
use ingest::sources::{self, SourceOptions};
use ingest::{IngestRecord, Recording, SourceRef};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::{Duration, Instant};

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
#[derive(Debug, Parser)]
#[command(name = "cdsp-ingest", version, verbatim_doc_comment)]
struct Cli {
    /// The recording to read. Its format is detected from its first bytes and extension.
    input: PathBuf,

    /// Where to write demos.mcap (written to a temporary file and renamed, never over the input).
    #[arg(
        short,
        long,
        value_name = "DEMOS.MCAP",
        required_unless_present = "list"
    )]
    output: Option<PathBuf>,

    /// Print what the recording holds (topics with type and message count, frames, users, joints,
    /// each track's time span and tracked samples) and exit without writing anything.
    #[arg(long)]
    list: bool,

    /// Joint to learn from, by its canonical name (openni_tracker style: right_hand, left_elbow, ...).
    /// Default: right_hand, or the only joint of a single-joint recording (LASA's pen).
    #[arg(long)]
    joint: Option<String>,

    /// Person to learn from (the tracker's user number or body id). Default: the only user, or the one
    /// whose joint is tracked in the most samples (the report says which).
    #[arg(long)]
    user: Option<String>,

    /// Read this topic instead of /tf (ROS bags only): geometry_msgs PointStamped, PoseStamped,
    /// TransformStamped, or a TF message topic.
    #[arg(long)]
    topic: Option<String>,

    /// Use this window, in seconds since the recording's first sample, as one demonstration instead of
    /// cutting at rest (repeatable: --segment 1.5:3.2 --segment 5:7). Windows must lie inside continuous
    /// tracking.
    #[arg(long = "segment", value_name = "T0:T1")]
    segments: Vec<Window>,

    /// Keep every motion, also those that do not end at the common goal (by default the strokes back to
    /// the next start are dropped, and the report lists them).
    #[arg(long)]
    keep_all: bool,

    /// Smoothing before differentiation: WINDOW,ORDER of a Savitzky–Golay fit (odd window in samples,
    /// polynomial order below it, fitted on the real time stamps), or `none`.
    #[arg(long, value_name = "WINDOW,ORDER|none", default_value_t = Settings::defaults_for(3).smoothing)]
    smooth: Smoothing,

    /// Speed (units/s, m/s for 3-D data) below which the joint is at rest; motions end at the first
    /// sample below it.
    #[arg(long, value_name = "SPEED", default_value_t = RestThresholds::default().rest_speed)]
    rest_speed: f64,

    /// Speed a motion must reach somewhere to count as a motion rather than tracking noise.
    #[arg(long, value_name = "SPEED", default_value_t = RestThresholds::default().move_speed)]
    move_speed: f64,

    /// Motions shorter than this many seconds are dropped.
    #[arg(long, value_name = "SECONDS", default_value_t = RestThresholds::default().min_duration_s)]
    min_duration: f64,

    /// Fastest believable joint speed (units/s); faster steps are tracking jumps: an isolated spike is
    /// dropped, a lasting jump splits the track. `none` disables the check. Default: 5 (m/s) for 3-D
    /// data, none for 2-D benchmarks whose units are not metres.
    #[arg(long, value_name = "SPEED|none")]
    max_speed: Option<SpeedLimit>,

    /// Longest stretch without a tracked sample (seconds) that a demonstration may span; longer gaps
    /// split the track. Nothing is ever interpolated.
    #[arg(long, value_name = "SECONDS", default_value_t = Settings::defaults_for(3).max_gap_s)]
    max_gap: f64,

    /// End points within this distance (units, m for 3-D data) of the centre of the dominant cluster of
    /// end points reach the goal.
    #[arg(long, value_name = "DISTANCE", default_value_t = Settings::defaults_for(3).goal_radius)]
    goal_radius: f64,

    /// Also write the chosen person's raw skeleton (every tracked joint, unsmoothed) on /tf
    /// (tf2_msgs/msg/TFMessage), so that viewers show the person beside the demonstrations.
    #[arg(long)]
    skeleton: bool,

    /// Print a machine-readable JSON summary on stdout instead of the report table.
    #[arg(long)]
    json: bool,

    /// More log output on stderr (-v debug, -vv trace); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,

    #[command(flatten)]
    viewer: viewer_blueprints::ViewerArgs,
}

/// `--max-speed`: a number, or `none`.
#[derive(Debug, Clone, Copy)]
struct SpeedLimit(Option<f64>);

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
    fn settings(&self, dim: usize) -> Result<Settings> {
        let defaults = Settings::defaults_for(dim);
        let rest = RestThresholds {
            rest_speed: self.rest_speed,
            move_speed: self.move_speed,
            min_duration_s: self.min_duration,
        };
        if !(rest.rest_speed > 0.0 && rest.move_speed >= rest.rest_speed) {
            return Err(anyhow!(
                "--rest-speed must be positive and at most --move-speed (got {} and {})",
                rest.rest_speed,
                rest.move_speed
            ));
        }
        for (name, v) in [
            ("--min-duration", self.min_duration),
            ("--max-gap", self.max_gap),
            ("--goal-radius", self.goal_radius),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(anyhow!("{name} must be a non-negative number, got {v}"));
            }
        }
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

fn main() -> Result<()> {
    let cli = Cli::parse();
    let level = ["info", "debug", "trace"][usize::from(cli.verbose.min(2))];
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| level.into()),
        )
        .init();

    let options = SourceOptions {
        topic: cli.topic.clone(),
    };
    if cli.list {
        let recording = read(&cli.input, &options)?;
        print_listing(&cli.input, &recording, cli.json)?;
        return Ok(());
    }
    let output_path = cli
        .output
        .as_deref()
        .ok_or_else(|| anyhow!("--output is required"))?;

    // Refuse a bad output before the (possibly long) read; a rosbag2 directory's storage file is an input too.
    let storage = if cli.input.is_dir() {
        Some(sources::find_rosbag2_storage(&cli.input)?)
    } else {
        None
    };
    let content = storage.clone().unwrap_or_else(|| cli.input.clone());
    let output = AtomicOutput::create(output_path, &[cli.input.as_path(), content.as_path()])?;
    // Opened before the work so that a missing viewer or a bad --rrd path fails fast.
    let viewer = cli
        .viewer
        .target()
        .map(|t| {
            let id = format!("cdsp-ingest:{}", cli.input.display());
            viewer_blueprints::Viewer::open(
                &t,
                viewer_blueprints::Layout::Ingest,
                &id,
                &[cli.input.as_path(), content.as_path(), output_path],
            )
        })
        .transpose()?;

    let recording = read(&cli.input, &options)?;
    let settings = cli.settings(recording.dim)?;
    let outcome = ingest::run_pipeline(&recording, &settings)
        .map_err(|e| anyhow!("{}: {e}", cli.input.display()))?;

    let sha256 = contract::sha256_file(&content)
        .with_context(|| format!("hashing {}", content.display()))?;
    let source = SourceRef {
        path: cli.input.display().to_string(),
        sha256,
        format: recording.format.clone(),
    };
    let mut settings_json = serde_json::to_value(&settings)?;
    settings_json["topic"] = json!(cli.topic);
    settings_json["skeleton"] = json!(cli.skeleton);
    let record = IngestRecord {
        tool_version: contract::TOOL_VERSION.into(),
        sources: vec![source.clone()],
        joint: outcome.report.joint.clone(),
        user: outcome.report.user.clone(),
        frame_id: outcome.report.frame_id.clone(),
        dim: recording.dim,
        settings: settings_json,
        summary: serde_json::to_value(&outcome.report)?,
    };
    let mut writer = Ros2McapWriter::new(output)?;
    ingest::write_demos(&mut writer, &outcome.demos, &record)?;
    if cli.skeleton {
        let person: Vec<&ingest::Track> = recording
            .tracks
            .iter()
            .filter(|t| t.user == outcome.report.user)
            .collect();
        ingest::write_skeleton(&mut writer, &person)?;
    }
    writer.finish()?.commit()?;
    tracing::info!(
        "wrote {} demonstrations to {}",
        outcome.demos.len(),
        output_path.display()
    );
    if let Some(viewer) = viewer {
        ingest::viewer::log_ingest(viewer.stream(), &recording, &outcome)?;
        viewer.finish()?;
        tracing::info!("sent the Rerun recording");
    }

    if cli.json {
        let summary = json!({ "output": output_path.display().to_string(), "source": source, "report": outcome.report });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{}", outcome.report);
    }
    Ok(())
}

/// Reads the recording on a worker thread, showing a spinner (on a terminal) if it takes over a second.
/// The source readers report no byte progress, so the spinner shows the file size and elapsed time.
fn read(path: &Path, options: &SourceOptions) -> Result<Recording> {
    let started = Instant::now();
    let recording = std::thread::scope(|scope| {
        let worker = scope.spawn(|| sources::open(path, options));
        let mut spinner: Option<ProgressBar> = None;
        while !worker.is_finished() {
            std::thread::sleep(Duration::from_millis(20));
            if spinner.is_none() && started.elapsed() > Duration::from_secs(1) {
                let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
                let bar = ProgressBar::new_spinner()
                    .with_elapsed(started.elapsed())
                    .with_message(format!(
                        "reading {} ({:.1} MB)",
                        path.display(),
                        size as f64 / 1e6
                    ));
                if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} [{elapsed}]") {
                    bar.set_style(style);
                }
                bar.enable_steady_tick(Duration::from_millis(100));
                spinner = Some(bar);
            }
        }
        if let Some(bar) = spinner {
            bar.finish_and_clear();
        }
        worker
            .join()
            .map_err(|_| anyhow!("the reader of {} crashed", path.display()))
    })??;
    tracing::info!(
        "read {} ({}, {} tracks) in {:.2} s",
        path.display(),
        recording.format,
        recording.tracks.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(recording)
}

fn print_listing(path: &Path, recording: &Recording, as_json: bool) -> Result<()> {
    let origin = recording
        .tracks
        .iter()
        .flat_map(|t| t.samples.iter().map(|s| s.stamp_ns))
        .min()
        .unwrap_or(0);
    let end = recording
        .tracks
        .iter()
        .flat_map(|t| t.samples.iter().map(|s| s.stamp_ns))
        .max()
        .unwrap_or(0);
    let secs = |ns: u64| ns.saturating_sub(origin) as f64 * 1e-9;
    let zero_is_untracked = Settings::defaults_for(recording.dim).zero_is_untracked;
    let mut frames: Vec<&str> = recording
        .tracks
        .iter()
        .map(|t| t.frame_id.as_str())
        .collect();
    frames.sort();
    frames.dedup();
    let tracks: Vec<serde_json::Value> = recording
        .tracks
        .iter()
        .map(|t| {
            let tracked = t.samples.iter().filter(|s| tracking::tracked(s, zero_is_untracked).is_some()).count();
            let (first, last) = (t.samples.first().map_or(0, |s| s.stamp_ns), t.samples.last().map_or(0, |s| s.stamp_ns));
            json!({"joint": t.joint, "user": t.user, "episode": t.episode, "frame": t.frame_id, "samples": t.samples.len(),
                   "tracked": tracked, "start_s": secs(first), "end_s": secs(last)})
        })
        .collect();
    if as_json {
        let topics: serde_json::Map<String, serde_json::Value> = recording
            .topics
            .iter()
            .map(|(k, v)| {
                (
                    k.clone(),
                    json!({"type": v.type_name, "messages": v.messages}),
                )
            })
            .collect();
        let listing = json!({"input": path.display().to_string(), "format": recording.format, "dim": recording.dim,
            "duration_s": secs(end), "topics": topics, "frames": frames, "users": recording.users(), "joints": recording.joints(), "tracks": tracks});
        println!("{}", serde_json::to_string_pretty(&listing)?);
        return Ok(());
    }
    println!(
        "{}: {} ({}-D), {:.3} s",
        path.display(),
        recording.format,
        recording.dim,
        secs(end)
    );
    println!("topics:");
    for (name, info) in &recording.topics {
        println!(
            "  {name:<40} {:<40} {:>8} messages",
            info.type_name, info.messages
        );
    }
    println!("frames: {}", frames.join(", "));
    println!(
        "users: {}",
        if recording.users().is_empty() {
            "-".to_string()
        } else {
            recording.users().join(", ")
        }
    );
    println!("joints: {}", recording.joints().join(", "));
    println!(
        "{:<16} {:>6} {:>4} {:>8} {:>8} {:>9} {:>9}  frame",
        "joint", "user", "ep", "samples", "tracked", "start_s", "end_s"
    );
    for t in &tracks {
        println!(
            "{:<16} {:>6} {:>4} {:>8} {:>8} {:>9.3} {:>9.3}  {}",
            t["joint"].as_str().unwrap_or(""),
            t["user"].as_str().unwrap_or("-"),
            t["episode"].as_u64().unwrap_or(0),
            t["samples"].as_u64().unwrap_or(0),
            t["tracked"].as_u64().unwrap_or(0),
            t["start_s"].as_f64().unwrap_or(0.0),
            t["end_s"].as_f64().unwrap_or(0.0),
            t["frame"].as_str().unwrap_or("")
        );
    }
    Ok(())
}
