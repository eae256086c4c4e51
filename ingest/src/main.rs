//! `cdsp-ingest`: a recording (ROS bag, skeleton export, LASA .mat) in, `demos.mcap` out.
//! A thin CLI over the library: `sources::open` → `pipeline::run` → `write_demos`.
// The doc comments of a CLI are its --help text (clap), written for a terminal, not rustdoc.
#![allow(
    rustdoc::broken_intra_doc_links,
    rustdoc::invalid_html_tags,
    rustdoc::bare_urls
)]

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use cli::progress::ProgressBar;
use contract::{AtomicOutput, Ros2McapWriter};
use ingest::pipeline::select::DEFAULT_JOINT;
use ingest::pipeline::{tracking, RestThresholds, Settings, Smoothing, Window};
use ingest::sources::{self, SourceOptions};
use ingest::{IngestRecord, Outcome, Recording, SourceRef};
use rayon::prelude::*;
use serde_json::json;
use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::str::FromStr;
use std::sync::mpsc::RecvTimeoutError;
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
struct Cli {
    /// The recording(s) to read: files (format detected from their first bytes and extension), rosbag2
    /// bag directories, or directories to search recursively for recordings.
    #[arg(value_name = "RECORDING", required = true)]
    inputs: Vec<PathBuf>,

    /// Where to write demos.mcap (written to a temporary file and renamed, never over the input). With
    /// several recordings: a directory (an existing one, or a path ending in /) for one file per
    /// recording, or the merged file with --merge.
    #[arg(
        short,
        long,
        value_name = "DEMOS.MCAP|DIR/",
        required_unless_present_any = ["list", "output_dir"]
    )]
    output: Option<PathBuf>,

    /// Write one demos file per recording into DIR (created if missing), named after the recording:
    /// a.bag -> DIR/a.demos.mcap, a rosbag2 directory d/ -> DIR/d.demos.mcap. Two recordings that would
    /// get the same name are an error before anything is read.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "merge", "list"])]
    output_dir: Option<PathBuf>,

    /// Write the demonstrations of every recording into the one file given by -o, in the order the
    /// recordings are found (arguments in order, directories sorted by name); its cdsp.ingest record lists
    /// every recording with its sha256. The recordings must agree on joint, frame and dimension.
    #[arg(long, requires = "output")]
    merge: bool,

    /// Recordings read at the same time in batch use (default: one per CPU core).
    #[arg(short, long, value_name = "N")]
    jobs: Option<usize>,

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

    #[command(flatten)]
    log: cli::LogArgs,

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

fn main() -> ExitCode {
    let cli = Cli::parse();
    cli.log.init();
    cli::exit_status(run(&cli))
}

fn run(cli: &Cli) -> Result<ExitCode> {
    if cli.list {
        let [input] = cli.inputs.as_slice() else {
            bail!("--list shows one recording; give just one");
        };
        let recording = read(input, &cli.source_options())?;
        print_listing(input, &recording, cli.json)?;
        return Ok(ExitCode::SUCCESS);
    }
    match cli.mode()? {
        Mode::Single { input, output } => single(cli, &input, &output).map(|()| ExitCode::SUCCESS),
        Mode::PerInput { dir } => per_input(cli, &dir),
        Mode::Merge { output } => merge(cli, &output).map(|()| ExitCode::SUCCESS),
    }
}

/// What the command line asks for.
enum Mode {
    /// One recording into one file: the original behaviour, with the report table (or --json) on stdout.
    Single { input: PathBuf, output: PathBuf },
    /// One demos file per recording in `dir`.
    PerInput { dir: PathBuf },
    /// Every recording's demonstrations in one file.
    Merge { output: PathBuf },
}

/// One recording read and cut into demonstrations.
struct Ingested {
    source: SourceRef,
    dim: usize,
    settings: Settings,
    outcome: Outcome,
    /// Kept only when the skeleton is written or a viewer shown; recordings can be large.
    recording: Option<Recording>,
}

impl Cli {
    fn source_options(&self) -> SourceOptions {
        SourceOptions {
            topic: self.topic.clone(),
            ..SourceOptions::default()
        }
    }

    fn mode(&self) -> Result<Mode> {
        if let Some(dir) = &self.output_dir {
            return Ok(Mode::PerInput { dir: dir.clone() });
        }
        let output = self
            .output
            .clone()
            .ok_or_else(|| anyhow!("--output is required"))?;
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
            _ => bail!(
                "{} recordings but one output file {}: give -o DIR/ for one demos file per recording, or --merge \
                 to write all their demonstrations into {}",
                self.inputs.len(),
                output.display(),
                output.display()
            ),
        }
    }

    /// Options that apply to one recording at a time cannot be combined with several.
    fn check_batch(&self, recordings: usize) -> Result<()> {
        if recordings > 1 && !self.segments.is_empty() {
            bail!("--segment windows are times in one recording; give one recording with them");
        }
        if self.viewer.target().is_some() {
            bail!("--rrd/--spawn/--connect show one recording; run cdsp-ingest per recording to view it");
        }
        Ok(())
    }
}

/// Reads `input`, cuts it into demonstrations and hashes it.
fn ingest_one(
    cli: &Cli,
    input: &Path,
    content: &Path,
    keep_recording: bool,
    spinner: bool,
) -> Result<Ingested> {
    let options = SourceOptions {
        // Without a skeleton to write or show, only the samples of the joint learnt from are needed.
        only_joint: (!keep_recording).then(|| {
            cli.joint
                .clone()
                .unwrap_or_else(|| DEFAULT_JOINT.to_owned())
        }),
        ..cli.source_options()
    };
    // Hashing a large bag takes about as long as reading it: it runs beside the reading and the pipeline,
    // as a task of the same thread pool, so that the hash and the decoding share the cores rather than
    // three threads two.
    let (sha256, cut) = rayon::join(
        || contract::sha256_file(content),
        || -> Result<_> {
            let recording = if spinner {
                read(input, &options)?
            } else {
                sources::open(input, &options)?
            };
            let settings = cli.settings(recording.dim)?;
            // The pipeline's errors do not name the file (the source readers' do).
            let outcome = ingest::run_pipeline(&recording, &settings)
                .with_context(|| input.display().to_string())?;
            Ok((recording, settings, outcome))
        },
    );
    let (recording, settings, outcome) = cut?;
    let sha256 = sha256.with_context(|| format!("hashing {}", content.display()))?;
    Ok(Ingested {
        source: SourceRef {
            path: input.display().to_string(),
            sha256,
            format: recording.format,
        },
        dim: recording.dim,
        settings,
        outcome,
        recording: keep_recording.then_some(recording),
    })
}

impl Ingested {
    fn settings_json(&self, cli: &Cli) -> Result<serde_json::Value> {
        let mut settings = serde_json::to_value(&self.settings)?;
        settings["topic"] = json!(cli.topic);
        settings["skeleton"] = json!(cli.skeleton);
        Ok(settings)
    }

    /// The `cdsp.ingest` record of a file holding this recording's demonstrations alone.
    fn record(&self, cli: &Cli) -> Result<IngestRecord> {
        let report = &self.outcome.report;
        Ok(IngestRecord {
            tool_version: contract::TOOL_VERSION.into(),
            sources: vec![self.source.clone()],
            joint: report.joint.clone(),
            user: report.user.clone(),
            frame_id: report.frame_id.clone(),
            dim: self.dim,
            settings: self.settings_json(cli)?,
            summary: serde_json::to_value(report)?,
        })
    }

    /// Writes the demonstrations (and with --skeleton the chosen person's raw skeleton) to `output`.
    fn write(&self, cli: &Cli, output: AtomicOutput) -> Result<()> {
        let mut writer = Ros2McapWriter::new(output)?;
        ingest::write_demos(&mut writer, &self.outcome.demos, &self.record(cli)?)?;
        if let (true, Some(recording)) = (cli.skeleton, &self.recording) {
            let person: Vec<&ingest::Track> = recording
                .tracks
                .iter()
                .filter(|t| t.user == self.outcome.report.user)
                .collect();
            ingest::write_skeleton(&mut writer, &person)?;
        }
        writer.finish()?.commit()?;
        Ok(())
    }
}

fn single(cli: &Cli, input: &Path, output_path: &Path) -> Result<()> {
    // Refuse a bad output before the (possibly long) read; a rosbag2 directory's storage file is an input too.
    let content = sources::content_file(input)?;
    let run = contract::RunOutputs::hold();
    let output = AtomicOutput::create(output_path, &[input, content.as_path()])?;
    let with_viewer = cli.viewer.target().is_some();
    let item = ingest_one(cli, input, &content, cli.skeleton || with_viewer, true)
        .map_err(|e| nothing_left(cli, input, e))?;
    // Opened once the input is hashed: the recording's id follows its contents (reading is quick).
    let layout = viewer_blueprints::Layout::Ingest;
    let name = viewer_blueprints::RecordingName::of_inputs(layout, &[(input, &item.source.sha256)]);
    let viewer = cli
        .viewer
        .open(layout, &name, &[input, content.as_path(), output_path])?;
    item.write(cli, output)?;
    let outcome = &item.outcome;
    if let Some(viewer) = viewer {
        let recording = item.recording.as_ref().expect("kept for the viewer");
        ingest::viewer::log_ingest(viewer.stream(), recording, outcome)?;
        viewer.finish()?;
        tracing::info!("sent the Rerun recording");
    }
    // demos.mcap and the .rrd appear together, once both are complete.
    run.commit()?;
    tracing::info!(
        "wrote {} demonstrations to {}",
        outcome.demos.len(),
        output_path.display()
    );

    if cli.json {
        let summary = json!({ "output": output_path.display().to_string(), "source": item.source, "report": outcome.report });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{}", outcome.report);
    }
    Ok(())
}

/// A recording that gave no demonstration may have been cut into thousands of segments; the error
/// summarises them. With --json every one is printed on stdout, beside the error; without, the message says
/// so.
fn nothing_left(cli: &Cli, input: &Path, e: anyhow::Error) -> anyhow::Error {
    let Some(ingest::PipelineError::NothingLeft(dropped)) = e.downcast_ref() else {
        return e;
    };
    if cli.json {
        let failed = json!({ "input": input.display().to_string(), "ok": false,
            "error": cli::error_text(&e), "dropped": dropped.segments });
        println!("{failed:#}");
        e
    } else if dropped.segments.len() > ingest::pipeline::Dropped::FIRST {
        let n = dropped.segments.len();
        anyhow!(
            "{}\n  `cdsp-ingest --json` lists all {n} dropped segments",
            cli::error_text(&e)
        )
    } else {
        e
    }
}

/// The error of a failed recording of a batch, naming the recording once (most errors name it already).
fn failure(input: &Path, e: &anyhow::Error) -> String {
    let text = cli::error_text(e);
    let name = input.display().to_string();
    if text.contains(&name) {
        text
    } else {
        format!("{name}: {text}")
    }
}

/// The recordings the arguments name: files and rosbag2 bags as given, directories searched recursively
/// (entries sorted by name) for files whose format is detected and for rosbag2 bags. `skip` (the output
/// directory) and files named like batch outputs (`*.demos.mcap`) are left out, so that a rerun does not
/// read earlier outputs as recordings.
fn discover(inputs: &[PathBuf], skip: Option<&Path>) -> Result<Vec<PathBuf>> {
    fn is_bag_dir(dir: &Path) -> bool {
        dir.join("metadata.yaml").is_file()
    }
    fn walk(dir: &Path, skip: Option<&Path>, found: &mut Vec<PathBuf>) -> Result<()> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read directory {}", dir.display()))?
            .map(|e| e.map(|e| e.path()))
            .collect::<std::io::Result<_>>()
            .with_context(|| format!("cannot read directory {}", dir.display()))?;
        entries.sort();
        for path in entries {
            if skip.is_some_and(|s| path.canonicalize().is_ok_and(|p| p == s)) {
                continue;
            }
            if path.is_dir() {
                if is_bag_dir(&path) {
                    found.push(path);
                } else {
                    walk(&path, skip, found)?;
                }
            } else if sources::detect(&path).is_ok() && !is_batch_output(&path) {
                found.push(path);
            }
        }
        Ok(())
    }
    let skip = skip.and_then(|s| s.canonicalize().ok());
    let mut found = Vec::new();
    for input in inputs {
        if input.is_dir() && !is_bag_dir(input) {
            let before = found.len();
            walk(input, skip.as_deref(), &mut found)?;
            if found.len() == before {
                bail!("{} holds no recording of a known format (ROS 1 bag, rosbag2 bag, Kinect CSV/JSON/.skeleton export, LASA .mat)", input.display());
            }
        } else if input.exists() {
            found.push(input.clone());
        } else {
            bail!("{} does not exist", input.display());
        }
    }
    // The same file named twice (directly and through a directory, say) would be ingested twice.
    let mut seen = BTreeMap::new();
    for path in &found {
        let key = path.canonicalize().unwrap_or_else(|_| path.clone());
        if let Some(first) = seen.insert(key, path) {
            bail!(
                "{} and {} are the same recording; name it once",
                first.display(),
                path.display()
            );
        }
    }
    Ok(found)
}

/// What batch ingest names its outputs, so that searching a directory skips earlier runs' outputs.
const OUTPUT_SUFFIX: &str = ".demos.mcap";

fn is_batch_output(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.ends_with(OUTPUT_SUFFIX))
}

/// `a.bag` -> `a.demos.mcap`, a rosbag2 directory `run_1/` -> `run_1.demos.mcap`.
fn output_name(input: &Path) -> Result<String> {
    let stem = if input.is_dir() {
        input.file_name()
    } else {
        input.file_stem()
    };
    let stem = stem
        .and_then(|s| s.to_str())
        .ok_or_else(|| anyhow!("cannot name an output after {}", input.display()))?;
    Ok(format!("{stem}{OUTPUT_SUFFIX}"))
}

fn thread_pool(cli: &Cli) -> Result<rayon::ThreadPool> {
    if cli.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    Ok(rayon::ThreadPoolBuilder::new()
        .num_threads(cli.jobs.unwrap_or(0))
        .build()?)
}

fn batch_bar(len: usize) -> ProgressBar {
    cli::progress::bar(
        len as u64,
        "{spinner} [{bar:30}] {pos}/{len} recordings [{elapsed}] {msg}",
    )
}

/// One demos file per recording. Every recording is attempted; each failure is reported with its file
/// name, and the exit status is 1 if any failed.
fn per_input(cli: &Cli, dir: &Path) -> Result<ExitCode> {
    let recordings = discover(&cli.inputs, Some(dir))?;
    cli.check_batch(recordings.len())?;
    let mut by_name: BTreeMap<String, &PathBuf> = BTreeMap::new();
    let mut jobs = Vec::new();
    for input in &recordings {
        let name = output_name(input)?;
        if let Some(other) = by_name.insert(name.clone(), input) {
            bail!(
                "{} and {} would both be written to {}; ingest them into different directories or rename one",
                other.display(),
                input.display(),
                dir.join(&name).display()
            );
        }
        jobs.push((input, dir.join(name)));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;

    let bar = batch_bar(jobs.len());
    let results: Vec<Result<Ingested>> = thread_pool(cli)?.install(|| {
        jobs.par_iter()
            .map(|(input, output)| {
                let result = (|| {
                    let content = sources::content_file(input)?;
                    let out = AtomicOutput::create(output, &[input.as_path(), content.as_path()])?;
                    let item = ingest_one(cli, input, &content, cli.skeleton, false)?;
                    item.write(cli, out)?;
                    Ok(item)
                })();
                bar.inc(1);
                result
            })
            .collect()
    });
    bar.finish_and_clear();

    let mut files = Vec::new();
    let mut failed = 0;
    for ((input, output), result) in jobs.iter().zip(&results) {
        match result {
            Ok(item) => {
                tracing::info!(
                    "{} -> {}: {} demonstrations",
                    input.display(),
                    output.display(),
                    item.outcome.demos.len()
                );
                files.push(json!({ "input": input.display().to_string(), "output": output.display().to_string(),
                    "ok": true, "source": item.source, "demos": item.outcome.demos.len() }));
            }
            Err(e) => {
                failed += 1;
                tracing::error!("{}", failure(input, e));
                files.push(json!({ "input": input.display().to_string(), "output": output.display().to_string(),
                    "ok": false, "error": failure(input, e) }));
            }
        }
    }
    if cli.json {
        let summary = json!({ "mode": "per-input", "files": files, "succeeded": jobs.len() - failed, "failed": failed });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        for ((input, output), result) in jobs.iter().zip(&results) {
            match result {
                Ok(item) => println!(
                    "ok      {} -> {} ({} demonstrations)",
                    input.display(),
                    output.display(),
                    item.outcome.demos.len()
                ),
                Err(e) => println!("FAILED  {}", failure(input, e)),
            }
        }
        println!(
            "{} of {} recordings ingested",
            jobs.len() - failed,
            jobs.len()
        );
    }
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// Every recording's demonstrations in one file; any failure writes nothing.
fn merge(cli: &Cli, output_path: &Path) -> Result<()> {
    if cli.skeleton {
        bail!("--skeleton cannot be combined with --merge: the recordings' skeletons would overlap in time on one /tf");
    }
    let recordings = discover(&cli.inputs, None)?;
    cli.check_batch(recordings.len())?;
    let contents = recordings
        .iter()
        .map(|r| sources::content_file(r))
        .collect::<Result<Vec<_>, _>>()?;
    let inputs: Vec<&Path> = recordings
        .iter()
        .chain(&contents)
        .map(PathBuf::as_path)
        .collect();
    let output = AtomicOutput::create(output_path, &inputs)?;

    let bar = batch_bar(recordings.len());
    let results: Vec<Result<Ingested>> = thread_pool(cli)?.install(|| {
        recordings
            .par_iter()
            .zip(&contents)
            .map(|(input, content)| {
                let r = ingest_one(cli, input, content, false, false);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut items = Vec::new();
    let mut errors = Vec::new();
    for (input, result) in recordings.iter().zip(results) {
        match result {
            Ok(item) => items.push(item),
            Err(e) => {
                tracing::error!("{}", failure(input, &e));
                errors.push(failure(input, &e));
            }
        }
    }
    if !errors.is_empty() {
        bail!(
            "{} of {} recordings failed, so {} was not written:\n  {}",
            errors.len(),
            recordings.len(),
            output_path.display(),
            errors.join("\n  ")
        );
    }

    let record = merged_record(cli, &items)?;
    let demos: Vec<ingest::Demonstration> = items
        .iter()
        .flat_map(|i| i.outcome.demos.iter().cloned())
        .collect();
    let mut writer = Ros2McapWriter::new(output)?;
    ingest::write_demos(&mut writer, &demos, &record)?;
    writer.finish()?.commit()?;
    tracing::info!(
        "wrote {} demonstrations from {} recordings to {}",
        demos.len(),
        items.len(),
        output_path.display()
    );
    if cli.json {
        let summary = json!({ "mode": "merged", "output": output_path.display().to_string(), "sources": record.sources,
            "demos": demos.len(), "inputs": record.summary["merged"] });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        let mut first = 0;
        for item in &items {
            let n = item.outcome.demos.len();
            println!(
                "{:>4}..{:<4} {} ({} demonstrations)",
                first,
                first + n,
                item.source.path,
                n
            );
            first += n;
        }
        println!(
            "{} demonstrations from {} recordings in {}",
            demos.len(),
            items.len(),
            output_path.display()
        );
    }
    Ok(())
}

/// The `cdsp.ingest` record of a merged file (`formats::merge`), after checking that the recordings give the
/// same joint, frame and dimension.
fn merged_record(cli: &Cli, items: &[Ingested]) -> Result<IngestRecord> {
    let first = items
        .first()
        .ok_or_else(|| anyhow!("no recordings to merge"))?;
    let r0 = &first.outcome.report;
    for item in &items[1..] {
        let r = &item.outcome.report;
        for (what, a, b) in [
            ("joint", &r0.joint, &r.joint),
            ("frame", &r0.frame_id, &r.frame_id),
        ] {
            if a != b {
                bail!(
                    "cannot merge: {} gives {what} {a:?} but {} gives {b:?}",
                    first.source.path,
                    item.source.path
                );
            }
        }
        if item.dim != first.dim {
            bail!(
                "cannot merge: {} is {}-D but {} is {}-D",
                first.source.path,
                first.dim,
                item.source.path,
                item.dim
            );
        }
    }
    let records = items
        .iter()
        .map(|i| i.record(cli))
        .collect::<Result<Vec<_>>>()?;
    let parts: Vec<formats::merge::Part> = items
        .iter()
        .zip(&records)
        .map(|(i, record)| formats::merge::Part {
            origin: formats::merge::Origin::Recording(i.source.clone()),
            demos: i.outcome.demos.len(),
            record,
        })
        .collect();
    formats::merge::merge(&parts).ok_or_else(|| anyhow!("no recordings to merge"))
}

/// Reads the recording on a worker thread, showing a spinner (on a terminal) if it takes over a second.
/// The source readers report no byte progress, so the spinner shows the file size and elapsed time.
fn read(path: &Path, options: &SourceOptions) -> Result<Recording> {
    let started = Instant::now();
    // The reading runs on this thread (its decoding on the thread pool); a second thread shows the
    // spinner if it takes over a second, and is told at once when the reading is done.
    let recording = std::thread::scope(|scope| {
        let (done, finished) = std::sync::mpsc::channel::<()>();
        scope.spawn(move || {
            if let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(Duration::from_secs(1)) {
                let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
                let bar = cli::progress::spinner("{spinner} {msg} [{elapsed}]")
                    .with_elapsed(started.elapsed())
                    .with_message(format!(
                        "reading {} ({:.1} MB)",
                        path.display(),
                        size as f64 / 1e6
                    ));
                bar.enable_steady_tick(Duration::from_millis(100));
                let _ = finished.recv();
                bar.finish_and_clear();
            }
        });
        let recording = std::panic::catch_unwind(AssertUnwindSafe(|| sources::open(path, options)))
            .map_err(|_| anyhow!("the reader of {} crashed", path.display()));
        drop(done);
        recording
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
