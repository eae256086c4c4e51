//! One recording through the library as `cdsp-ingest` runs it, in each of its three modes: read, cut into
//! demonstrations and hashed at the same time ([`Job::ingest`], [`Job::ingest_into`]), and the `cdsp.ingest`
//! record of the file it gives ([`Ingested::record`]), or of a file merging several ([`merged_record`], which
//! checks first that they can be merged). What the tool prints about it is [`crate::summary`]'s.

use crate::pipeline::select::DEFAULT_JOINT;
use crate::pipeline::{Dropped, PipelineError, Settings};
use crate::recording::{Recording, SampleStore, Track};
use crate::sources::{self, SourceError, SourceOptions};
use crate::{write_demo_messages, write_demos, write_ingest_record, write_skeleton, Outcome};
use contract::{AtomicOutput, OutputError, Ros2McapWriter, WriterError};
use formats::merge::{self, Origin, Part};
use formats::{
    Demonstration, Format, IngestRecord, IngestSettings, IngestSummary, Joint, JointUnit,
    SourceRef, StateSpace,
};
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

/// Why a recording gave no demos file, or recordings no merged one.
#[derive(Debug, Error)]
pub enum JobError {
    /// The recording could not be read.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// A source reader panicked: a bug, reported as this recording's failure rather than the run's.
    #[error("the reader of {} crashed", path.display())]
    ReaderCrashed {
        /// The recording.
        path: PathBuf,
    },
    /// The options give no usable settings for the recording's dimension.
    #[error("{0}")]
    Settings(String),
    /// The pipeline found no demonstrations, or could not run (its errors do not name the file; this does).
    #[error("{}", input.display())]
    Pipeline {
        /// The recording.
        input: PathBuf,
        /// What the pipeline found.
        source: PipelineError,
    },
    /// The recording could not be hashed.
    #[error("hashing {}", path.display())]
    Hash {
        /// The file hashed (a rosbag2 directory's storage file).
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The demos file could not be written.
    #[error(transparent)]
    Write(#[from] WriterError),
    /// The demos file could not be created or renamed into place.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Two recordings to be merged give different joints, frames or state spaces.
    #[error("cannot merge: {first} gives {what} {a:?} but {other} gives {b:?}")]
    Mismatch {
        /// `joint`, `frame` or `state space`.
        what: &'static str,
        /// The first recording.
        first: String,
        /// Its joint or frame.
        a: String,
        /// The recording that differs.
        other: String,
        /// Its joint or frame.
        b: String,
    },
    /// Two recordings to be merged are of different dimensions.
    #[error("cannot merge: {first} is {a}-D but {other} is {b}-D")]
    Dimension {
        /// The first recording.
        first: String,
        /// Its dimension.
        a: usize,
        /// The recording that differs.
        other: String,
        /// Its dimension.
        b: usize,
    },
    /// There was nothing to merge.
    #[error("no recordings to merge")]
    NothingToMerge,
}

impl JobError {
    /// The segments a recording that gave no demonstration was cut into ([`PipelineError::NothingLeft`]).
    pub fn dropped(&self) -> Option<&Dropped> {
        match self {
            Self::Pipeline {
                source: PipelineError::NothingLeft(dropped),
                ..
            } => Some(dropped),
            _ => None,
        }
    }
}

/// The settings of the pipeline for data of a dimension (their defaults depend on it:
/// [`Settings::defaults_for`]), or why the options give none.
pub type SettingsFor<'a> = &'a (dyn Fn(usize) -> Result<Settings, String> + Sync);

/// What every recording of a run is read and cut with, and what its demos file holds beside the
/// demonstrations.
pub struct Job<'a> {
    /// What to read (`--topic`).
    pub source: SourceOptions,
    /// The joint asked for (`--joint`); without it the pipeline's default.
    pub joint: Option<String>,
    /// Also write the chosen person's raw skeleton (`--skeleton`).
    pub skeleton: bool,
    /// The pipeline's settings.
    pub settings: SettingsFor<'a>,
    /// Several recordings are ingested: each one's reading is logged at debug level only (the run logs a
    /// line per recording itself).
    pub batch: bool,
}

/// One recording read and cut into demonstrations.
pub struct Ingested {
    /// The recording, with its hash and format.
    pub source: SourceRef,
    /// Its dimension.
    pub dim: usize,
    /// The settings it was cut with.
    pub settings: Settings,
    /// The demonstrations and the report.
    pub outcome: Outcome,
    /// Kept only when the skeleton is written or a viewer shown; recordings can be large.
    pub recording: Option<Recording>,
}

/// A recording's demos file whose demonstrations are written, not yet its `cdsp.ingest` record
/// ([`Ingested::finish`]).
pub struct DemosOutput(Ros2McapWriter<AtomicOutput>);

/// Reads a whole recording into `S` (every sample, or for `--list` a summary of each track), logging how long
/// it took. A reader that panics is reported as [`JobError::ReaderCrashed`].
pub fn read<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
) -> Result<Recording<S>, JobError> {
    read_logged(path, options, true)
}

fn read_logged<S: SampleStore>(
    path: &Path,
    options: &SourceOptions,
    info: bool,
) -> Result<Recording<S>, JobError> {
    let started = Instant::now();
    let recording =
        std::panic::catch_unwind(AssertUnwindSafe(|| sources::open_into::<S>(path, options)))
            .map_err(|_| JobError::ReaderCrashed { path: path.into() })??;
    let (format, tracks) = (recording.format, recording.tracks.len());
    let seconds = started.elapsed().as_secs_f64();
    if info {
        tracing::info!(
            "read {} ({format}, {tracks} tracks) in {seconds:.2} s",
            path.display()
        );
    } else {
        tracing::debug!(
            "read {} ({format}, {tracks} tracks) in {seconds:.2} s",
            path.display()
        );
    }
    Ok(recording)
}

impl Job<'_> {
    /// Reads `input`, cuts it into demonstrations and hashes `content` (the file whose bytes it is:
    /// [`sources::content_file`]). `keep_recording`: keep the recording (for a skeleton or a viewer).
    pub fn ingest(
        &self,
        input: &Path,
        content: &Path,
        keep_recording: bool,
    ) -> Result<Ingested, JobError> {
        self.ingest_then(input, content, keep_recording, |_| Ok(()))
            .map(|(item, ())| item)
    }

    /// [`Job::ingest`], writing the demonstrations to `output` while the input is still being hashed (the
    /// hash of a large bag takes longer than reading and cutting it); [`Ingested::finish`] completes it.
    pub fn ingest_into(
        &self,
        input: &Path,
        content: &Path,
        keep_recording: bool,
        output: AtomicOutput,
    ) -> Result<(Ingested, DemosOutput), JobError> {
        self.ingest_then(input, content, keep_recording, |outcome| {
            let mut writer = Ros2McapWriter::new(output)?;
            write_demo_messages(&mut writer, &outcome.demos, &outcome.space)?;
            Ok(DemosOutput(writer))
        })
    }

    /// One recording into its own demos file `output` (the batch mode of one file per recording): the
    /// demonstrations, the record and, with a skeleton, the skeleton; `output` may be neither `input` nor
    /// the file whose bytes it is.
    pub fn write_demos_file(&self, input: &Path, output: &Path) -> Result<Ingested, JobError> {
        let content = sources::content_file(input)?;
        let out = AtomicOutput::create(output, &[input, content.as_path()])?;
        let (item, demos) = self.ingest_into(input, &content, self.skeleton, out)?;
        item.finish(self, demos)?;
        Ok(item)
    }

    /// Reads, cuts and hashes `input`, doing `then` with the demonstrations beside the hashing.
    fn ingest_then<T: Send>(
        &self,
        input: &Path,
        content: &Path,
        keep_recording: bool,
        then: impl FnOnce(&Outcome) -> Result<T, JobError> + Send,
    ) -> Result<(Ingested, T), JobError> {
        if let Some(request) = &self.source.joint_state {
            let space = StateSpace::Joints {
                // A JointState message does not say which joints are prismatic: the request does
                // (`--prismatic`), and the others are revolute.
                joints: (request.joints.iter())
                    .map(|name| Joint {
                        name: name.clone(),
                        unit: if request.prismatic.contains(name) {
                            JointUnit::Metre
                        } else {
                            JointUnit::Radian
                        },
                    })
                    .collect(),
            };
            return self.ingest_joints_then(input, content, &space, then);
        }
        let options = SourceOptions {
            // Without a skeleton to write or show, only the samples of the joint learnt from are needed.
            only_joint: (!keep_recording).then(|| {
                self.joint
                    .clone()
                    .unwrap_or_else(|| DEFAULT_JOINT.to_owned())
            }),
            ..self.source.clone()
        };
        self.cut_beside_hashing(input, content, || {
            let recording = read_logged(input, &options, !self.batch)?;
            let settings = (self.settings)(recording.dim).map_err(JobError::Settings)?;
            let outcome = crate::run_pipeline(&recording, &settings).map_err(|source| {
                JobError::Pipeline {
                    input: input.into(),
                    source,
                }
            })?;
            let done = then(&outcome)?;
            Ok(Cut {
                format: recording.format,
                dim: recording.dim,
                settings,
                outcome,
                recording: keep_recording.then_some(recording),
                done,
            })
        })
    }

    /// [`Job::ingest_then`] for the joint states of [`SourceOptions::joint_state`], in `space`.
    fn ingest_joints_then<T: Send>(
        &self,
        input: &Path,
        content: &Path,
        space: &StateSpace,
        then: impl FnOnce(&Outcome) -> Result<T, JobError> + Send,
    ) -> Result<(Ingested, T), JobError> {
        let dim = space.joints().len();
        self.cut_beside_hashing(input, content, || {
            let started = Instant::now();
            let recording = std::panic::catch_unwind(AssertUnwindSafe(|| {
                sources::open_joint_states(input, &self.source)
            }))
            .map_err(|_| JobError::ReaderCrashed { path: input.into() })??;
            tracing::debug!(
                "read {} ({}, {} joint states) in {:.2} s",
                input.display(),
                recording.format,
                recording.samples.len(),
                started.elapsed().as_secs_f64()
            );
            let settings = (self.settings)(dim).map_err(JobError::Settings)?;
            let outcome =
                crate::pipeline::run_joints(&recording, &settings, space).map_err(|source| {
                    JobError::Pipeline {
                        input: input.into(),
                        source,
                    }
                })?;
            let done = then(&outcome)?;
            Ok(Cut {
                format: recording.format,
                dim,
                settings,
                outcome,
                recording: None,
                done,
            })
        })
    }

    /// Runs `cut` (reading and cutting `input`) beside hashing `content`, and puts the two together.
    ///
    /// Hashing a large bag takes about as long as reading it: it runs beside the reading and the pipeline,
    /// as a task of the same thread pool, so that the hash and the decoding share the cores rather than
    /// three threads two.
    fn cut_beside_hashing<T: Send>(
        &self,
        input: &Path,
        content: &Path,
        cut: impl FnOnce() -> Result<Cut<T>, JobError> + Send,
    ) -> Result<(Ingested, T), JobError> {
        let (sha256, cut) = rayon::join(|| contract::sha256_file(content), cut);
        let cut = cut?;
        let sha256 = sha256.map_err(|source| JobError::Hash {
            path: content.into(),
            source,
        })?;
        let item = Ingested {
            source: SourceRef {
                path: input.display().to_string(),
                sha256,
                format: cut.format,
            },
            dim: cut.dim,
            settings: cut.settings,
            outcome: cut.outcome,
            recording: cut.recording,
        };
        Ok((item, cut.done))
    }
}

/// What reading and cutting one recording gave, before its hash is known.
struct Cut<T> {
    format: Format,
    dim: usize,
    settings: Settings,
    outcome: Outcome,
    recording: Option<Recording>,
    done: T,
}

impl Ingested {
    /// The `cdsp.ingest` record of a file holding this recording's demonstrations alone.
    pub fn record(&self, job: &Job) -> IngestRecord {
        let report = &self.outcome.report;
        IngestRecord {
            tool_version: contract::TOOL_VERSION.into(),
            sources: vec![self.source.clone()],
            joint: report.joint.clone(),
            user: report.user.clone(),
            frame_id: report.frame_id.clone(),
            dim: self.dim,
            space: self.outcome.space.clone(),
            settings: IngestSettings {
                pipeline: self.settings.clone(),
                topic: (job.source.joint_state.as_ref())
                    .map(|r| r.topic.clone())
                    .or_else(|| job.source.topic.clone()),
                skeleton: job.skeleton,
            },
            summary: IngestSummary::Recording(Box::new(report.clone())),
        }
    }

    /// Completes `output` ([`Job::ingest_into`]): the record, and with a skeleton the chosen person's raw
    /// skeleton.
    pub fn finish(&self, job: &Job, output: DemosOutput) -> Result<(), JobError> {
        let DemosOutput(mut writer) = output;
        write_ingest_record(&mut writer, &self.record(job))?;
        if let (true, Some(recording)) = (job.skeleton, &self.recording) {
            let person: Vec<&Track> = recording
                .tracks
                .iter()
                .filter(|t| t.user == self.outcome.report.user)
                .collect();
            write_skeleton(&mut writer, &person)?;
        }
        writer.finish()?.commit()?;
        Ok(())
    }
}

/// The `cdsp.ingest` record of a file merging `items` in order (`formats::merge`), after checking that the
/// recordings give the same joint, frame and dimension.
pub fn merged_record(job: &Job, items: &[Ingested]) -> Result<IngestRecord, JobError> {
    let first = items.first().ok_or(JobError::NothingToMerge)?;
    let r0 = &first.outcome.report;
    for item in &items[1..] {
        let r = &item.outcome.report;
        for (what, a, b) in [
            ("joint", &r0.joint, &r.joint),
            ("frame", &r0.frame_id, &r.frame_id),
        ] {
            if a != b {
                return Err(JobError::Mismatch {
                    what,
                    first: first.source.path.clone(),
                    a: a.clone(),
                    other: item.source.path.clone(),
                    b: b.clone(),
                });
            }
        }
        if item.outcome.space != first.outcome.space {
            let names = |i: &Ingested| match &i.outcome.space {
                StateSpace::Cartesian => "Cartesian positions".to_owned(),
                space => space.joint_names().join(","),
            };
            return Err(JobError::Mismatch {
                what: "state space",
                first: first.source.path.clone(),
                a: names(first),
                other: item.source.path.clone(),
                b: names(item),
            });
        }
        if item.dim != first.dim {
            return Err(JobError::Dimension {
                first: first.source.path.clone(),
                a: first.dim,
                other: item.source.path.clone(),
                b: item.dim,
            });
        }
    }
    let records: Vec<IngestRecord> = items.iter().map(|i| i.record(job)).collect();
    let parts: Vec<Part> = items
        .iter()
        .zip(&records)
        .map(|(i, record)| Part {
            origin: Origin::Recording(i.source.clone()),
            demos: i.outcome.demos.len(),
            record,
        })
        .collect();
    merge::merge(&parts).ok_or(JobError::NothingToMerge)
}

/// Writes the demonstrations of `items`, in order, with their merged `record` ([`merged_record`]) to `output`;
/// returns how many there are.
pub fn write_merged(
    output: AtomicOutput,
    items: &[Ingested],
    record: &IngestRecord,
) -> Result<usize, JobError> {
    let demos: Vec<Demonstration> = items
        .iter()
        .flat_map(|i| i.outcome.demos.iter().cloned())
        .collect();
    let mut writer = Ros2McapWriter::new(output)?;
    write_demos(&mut writer, &demos, record)?;
    writer.finish()?.commit()?;
    Ok(demos.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::RestThresholds;

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    fn defaults(dim: usize) -> Result<Settings, String> {
        Ok(Settings::defaults_for(dim))
    }

    fn job(settings: SettingsFor) -> Job {
        Job {
            source: SourceOptions::default(),
            joint: None,
            skeleton: false,
            settings,
            batch: false,
        }
    }

    #[test]
    fn a_demos_file_holds_the_record_of_its_recording() {
        let job = job(&defaults);
        let bag = root().join("sample_logs/kinect_reach.bag");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("demos.mcap");
        let item = job.write_demos_file(&bag, &out).unwrap();
        let set = formats::read_demonstrations(&out).unwrap();
        assert_eq!(set.demos, item.outcome.demos);
        assert_eq!(set.record, item.record(&job));
        assert_eq!(set.record.settings.pipeline, Settings::defaults_for(3));
        assert_eq!(item.source.sha256, contract::sha256_file(&bag).unwrap());
    }

    #[test]
    fn recordings_merge_only_when_they_agree_and_a_recording_without_reaches_says_what_it_dropped()
    {
        let job = job(&defaults);
        let bag = root().join("sample_logs/kinect_reach.bag");
        let mat = root().join("fuzz/corpus-seeds/lasa_mat/lasa_like_plain.mat");
        let (reaches, lasa) = (
            job.ingest(&bag, &bag, false).unwrap(),
            job.ingest(&mat, &mat, false).unwrap(),
        );
        let n = reaches.outcome.demos.len();
        let twice = [job.ingest(&bag, &bag, false).unwrap(), reaches];
        let record = merged_record(&job, &twice).unwrap();
        assert_eq!(record.summary.part_of(n).map(|p| p.first_demo), Some(n));
        let [_, reaches] = twice;
        let err = merged_record(&job, &[reaches, lasa]).unwrap_err();
        assert!(
            matches!(err, JobError::Mismatch { what: "joint", .. }),
            "{err}"
        );
        assert!(matches!(
            merged_record(&job, &[]),
            Err(JobError::NothingToMerge)
        ));

        let never_long_enough = |dim| {
            Ok(Settings {
                rest: RestThresholds {
                    min_duration_s: 100.0,
                    ..RestThresholds::default()
                },
                ..Settings::defaults_for(dim)
            })
        };
        let err = self::job(&never_long_enough)
            .ingest(&bag, &bag, false)
            .err()
            .expect("no reach lasts 100 s");
        let dropped = err.dropped().expect("the pipeline left nothing");
        assert!(!dropped.segments.is_empty());
        assert!(err.to_string().contains("kinect_reach.bag"), "{err}");
    }
}
