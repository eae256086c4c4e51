//! Output files are written to a temporary file beside the target and renamed into place on success,
//! so a failed or interrupted run never leaves a half-written file, and no tool overwrites its input.
//! A run with several outputs holds them in a [`RunOutputs`] so that they appear together, once every one
//! is complete, or not at all.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};
use thiserror::Error;

/// Temporary files of the outputs being written in this process. Ctrl-C (SIGINT) or SIGTERM kills the
/// process without running destructors, leaving `.partial` files behind; a program that handles the
/// signal (cdsp's tools do, through `cdsp-cli`) calls [`remove_partial_outputs`] before it exits. Commit
/// renames while holding the lock, so an interrupt either removes the temporary file or finds the output
/// complete in place, never half of each.
static LIVE_TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Set once outputs have been renamed into place, so that a late interrupt does not claim none was written.
static RENAMED_ANY: AtomicBool = AtomicBool::new(false);

fn live_temps() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves the list itself intact.
    LIVE_TEMPS.lock().unwrap_or_else(|e| e.into_inner())
}

/// What [`remove_partial_outputs`] left: the outputs of this process are frozen while it is held.
#[must_use = "outputs stay frozen only while this is held; an interrupt handler exits holding it"]
pub struct PartialOutputsRemoved {
    _frozen: MutexGuard<'static, Vec<PathBuf>>,
    completed_any: bool,
}

impl PartialOutputsRemoved {
    /// Whether some outputs of this process had been renamed into place before (they stay: they are
    /// complete).
    pub fn completed_any(&self) -> bool {
        self.completed_any
    }
}

/// Removes the temporary file of every output this process is writing, for a handler of SIGINT/SIGTERM
/// about to exit. Until the returned value is dropped, no output is renamed into place and no new one
/// starts, so a handler that exits while holding it leaves each output either complete or absent.
pub fn remove_partial_outputs() -> PartialOutputsRemoved {
    let temps = live_temps();
    for path in temps.iter() {
        let _ = std::fs::remove_file(path);
    }
    PartialOutputsRemoved {
        _frozen: temps,
        completed_any: RENAMED_ANY.load(Ordering::SeqCst),
    }
}

fn forget_temp(path: &Path) {
    live_temps().retain(|p| p != path);
}

/// Why an output could not be written; no file appears at its path.
#[derive(Debug, Error)]
pub enum OutputError {
    /// The output path names (after resolving links) one of the run's inputs.
    #[error("output {output} is the same file as the input {input}; choose another output path")]
    SameAsInput {
        /// The output path as given.
        output: PathBuf,
        /// The input it would overwrite.
        input: PathBuf,
    },
    /// The output's directory does not exist (cdsp does not create it).
    #[error("cannot write {path}: the directory {dir} does not exist")]
    NoDirectory {
        /// The output path.
        path: PathBuf,
        /// Its missing directory.
        dir: PathBuf,
    },
    /// The output path is an existing directory.
    #[error("cannot write {path}: it is a directory")]
    IsDirectory {
        /// The output path.
        path: PathBuf,
    },
    /// Creating, writing, syncing or renaming the file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The output path.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
}

/// A file being written; it appears at its path only when [`AtomicOutput::commit`] succeeds.
pub struct AtomicOutput {
    target: PathBuf,
    sink: Sink,
}

/// Where an output's bytes go.
enum Sink {
    /// A file: written under a temporary name beside it, renamed into place on commit.
    Temp {
        file: BufWriter<tempfile::NamedTempFile>,
        _live: LiveTemp,
    },
    /// An existing device, pipe or socket (`-o /dev/null`): written in place. It holds no file to leave
    /// half-written, and renaming over it would replace it (run as root, `/dev/null` itself) with a file.
    Special(BufWriter<File>),
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

impl AtomicOutput {
    /// Starts writing `target`, refusing if it is one of `inputs`.
    pub fn create(target: &Path, inputs: &[&Path]) -> Result<Self, OutputError> {
        for input in inputs {
            if same_file(target, input) {
                return Err(OutputError::SameAsInput {
                    output: target.into(),
                    input: input.to_path_buf(),
                });
            }
        }
        if target.is_dir() {
            return Err(OutputError::IsDirectory {
                path: target.into(),
            });
        }
        let io = |source| OutputError::Io {
            path: target.into(),
            source,
        };
        if std::fs::metadata(target).is_ok_and(|m| !m.is_file()) {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .open(target)
                .map_err(io)?;
            return Ok(Self {
                target: target.into(),
                sink: Sink::Special(BufWriter::with_capacity(1 << 20, file)),
            });
        }
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(OutputError::NoDirectory {
                path: target.into(),
                dir,
            });
        }
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        // Listed while the list is locked, so that an interrupt removes the file or comes before it exists.
        let mut temps = live_temps();
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".partial")
            .tempfile_in(&dir)
            .map_err(io)?;
        temps.push(tmp.path().to_path_buf());
        drop(temps);
        let live = LiveTemp(tmp.path().to_path_buf());
        Ok(Self {
            target: target.into(),
            sink: Sink::Temp {
                file: BufWriter::with_capacity(1 << 20, tmp),
                _live: live,
            },
        })
    }

    /// The path the file appears at once committed.
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Flushes, syncs and renames the file into place; while a [`RunOutputs`] holds this run's outputs,
    /// the rename waits for [`RunOutputs::commit`].
    pub fn commit(self) -> Result<(), OutputError> {
        let complete = match self.sink {
            Sink::Temp { file, _live } => complete(self.target, file, _live)?,
            Sink::Special(mut file) => {
                return file.flush().map_err(|source| OutputError::Io {
                    path: self.target,
                    source,
                })
            }
        };
        let mut held = held();
        match held.as_mut() {
            Some(outputs) => {
                outputs.push(complete);
                Ok(())
            }
            None => {
                drop(held);
                rename_all(vec![complete])
            }
        }
    }
}

/// Everything but the rename: the bytes are on disk under the temporary name.
fn complete(
    target: PathBuf,
    file: BufWriter<tempfile::NamedTempFile>,
    live: LiveTemp,
) -> Result<Complete, OutputError> {
    let io = |source| OutputError::Io {
        path: target.clone(),
        source,
    };
    let tmp = file.into_inner().map_err(|e| io(e.into_error()))?;
    tmp.as_file().sync_all().map_err(io)?;
    // Temp files are created 0600; outputs are ordinary files.
    set_default_permissions(tmp.as_file()).map_err(io)?;
    Ok(Complete {
        tmp,
        target,
        _live: live,
    })
}

/// An output written in full, waiting under its temporary name to be renamed into place.
struct Complete {
    tmp: tempfile::NamedTempFile,
    target: PathBuf,
    _live: LiveTemp,
}

/// Renames `outputs` into place, holding the list of live temporaries so that an interrupt sees either
/// the temporary files or the outputs. If one rename fails, the outputs already renamed are removed again
/// and the rest deleted: none of them is left.
fn rename_all(outputs: Vec<Complete>) -> Result<(), OutputError> {
    let mut temps = live_temps();
    let mut renamed: Vec<PathBuf> = Vec::new();
    // `LiveTemp`s take the lock to forget themselves: they are dropped after it is released.
    let mut lives: Vec<LiveTemp> = Vec::new();
    let mut failure = None;
    let mut rest = outputs.into_iter();
    for Complete { tmp, target, _live } in rest.by_ref() {
        lives.push(_live);
        let temp_path = tmp.path().to_path_buf();
        match tmp.persist(&target) {
            Ok(_) => {
                temps.retain(|p| p != &temp_path);
                RENAMED_ANY.store(true, Ordering::SeqCst);
                renamed.push(target);
            }
            Err(e) => {
                failure = Some(OutputError::Io {
                    path: target,
                    source: e.error,
                });
                break;
            }
        }
    }
    if failure.is_some() {
        for target in &renamed {
            let _ = std::fs::remove_file(target);
        }
    }
    drop(temps);
    drop(rest);
    drop(lives);
    failure.map_or(Ok(()), Err)
}

/// Outputs whose rename waits for [`RunOutputs::commit`]; `None` when no run holds its outputs.
static HELD: Mutex<Option<Vec<Complete>>> = Mutex::new(None);

fn held() -> MutexGuard<'static, Option<Vec<Complete>>> {
    HELD.lock().unwrap_or_else(|e| e.into_inner())
}

/// The outputs of one run, made to appear together. From [`RunOutputs::hold`] until
/// [`RunOutputs::commit`], every [`AtomicOutput::commit`] in this process writes its file completely but
/// leaves it under its temporary name; `commit` then renames them all. Dropping the guard instead (an
/// error on the way out) deletes them, so a run whose last output fails (a full disk, say) leaves none of
/// the others behind, and a pipeline step never looks done when it is not. For the binaries: one run at
/// a time per process.
#[must_use = "outputs appear only when the RunOutputs is committed"]
pub struct RunOutputs(());

impl RunOutputs {
    /// Starts holding this run's outputs: until [`RunOutputs::commit`], [`AtomicOutput::commit`] only
    /// completes a file and keeps it back.
    ///
    /// # Panics
    /// If another `RunOutputs` of this process is still holding (a bug of the caller, not of the data).
    pub fn hold() -> Self {
        let previous = held().replace(Vec::new());
        assert!(previous.is_none(), "a run's outputs are already held");
        Self(())
    }

    /// Renames every output committed since [`RunOutputs::hold`] into place (all of them, or none).
    pub fn commit(self) -> Result<(), OutputError> {
        let outputs = held().take().unwrap_or_default();
        rename_all(outputs)
    }
}

impl Drop for RunOutputs {
    fn drop(&mut self) {
        // Deletes the temporary files of outputs never renamed (after `commit` nothing is left here).
        let outputs = held().take();
        drop(outputs);
    }
}

/// A temporary file's entry in [`LIVE_TEMPS`], removed when the output is committed or dropped (a
/// dropped `NamedTempFile` deletes its file itself).
struct LiveTemp(PathBuf);

impl Drop for LiveTemp {
    fn drop(&mut self) {
        forget_temp(&self.0);
    }
}

#[cfg(unix)]
fn set_default_permissions(file: &File) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    file.set_permissions(std::fs::Permissions::from_mode(0o644))
}
#[cfg(not(unix))]
fn set_default_permissions(_file: &File) -> std::io::Result<()> {
    Ok(())
}

impl Write for AtomicOutput {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.sink {
            Sink::Temp { file, .. } => file.write(buf),
            Sink::Special(file) => file.write(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Temp { file, .. } => file.flush(),
            Sink::Special(file) => file.flush(),
        }
    }
}

impl std::io::Seek for AtomicOutput {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match &mut self.sink {
            Sink::Temp { file, .. } => file.seek(pos),
            Sink::Special(file) => file.seek(pos),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_device_is_written_in_place_never_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let _one = RUN.lock().unwrap_or_else(|e| e.into_inner());
        let null = Path::new("/dev/null");
        let mut out = AtomicOutput::create(null, &[]).unwrap();
        out.write_all(b"discarded").unwrap();
        out.commit().unwrap();
        let kind = std::fs::metadata(null).unwrap().file_type();
        assert!(kind.is_char_device(), "/dev/null is now {kind:?}");
        assert!(std::fs::read_dir("/dev")
            .unwrap()
            .filter_map(|e| e.ok())
            .all(|e| !e.file_name().to_string_lossy().ends_with(".partial")));
    }

    #[test]
    fn nothing_appears_until_commit() {
        let _one = RUN.lock().unwrap_or_else(|e| e.into_inner());
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.mcap");
        let mut out = AtomicOutput::create(&target, &[]).unwrap();
        out.write_all(b"hello").unwrap();
        assert!(!target.exists());
        out.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"hello");
    }

    #[test]
    fn dropped_output_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.mcap");
        let mut out = AtomicOutput::create(&target, &[]).unwrap();
        out.write_all(b"partial").unwrap();
        drop(out);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    fn write(target: &Path, bytes: &[u8]) -> Result<(), OutputError> {
        let mut out = AtomicOutput::create(target, &[])?;
        out.write_all(bytes).unwrap();
        out.commit()
    }

    /// The held outputs live in process-wide state: one test at a time touches it.
    static RUN: Mutex<()> = Mutex::new(());

    /// Two outputs written while a run holds them.
    fn two_held(dir: &Path) -> (RunOutputs, PathBuf, PathBuf) {
        let (a, b) = (dir.join("a.mcap"), dir.join("b.png"));
        let run = RunOutputs::hold();
        write(&a, b"a").unwrap();
        write(&b, b"b").unwrap();
        (run, a, b)
    }

    #[test]
    fn held_outputs_appear_together_on_commit() {
        let _one = RUN.lock().unwrap_or_else(|e| e.into_inner());
        let dir = tempfile::tempdir().unwrap();
        let (run, a, b) = two_held(dir.path());
        assert!(!a.exists() && !b.exists());
        run.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"a");
        assert_eq!(std::fs::read(&b).unwrap(), b"b");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_run_that_fails_before_committing_leaves_nothing() {
        let _one = RUN.lock().unwrap_or_else(|e| e.into_inner());
        let dir = tempfile::tempdir().unwrap();
        {
            let _run = RunOutputs::hold();
            write(&dir.path().join("a.mcap"), b"a").unwrap();
            // The run fails here (an error returned before `commit`).
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_rename_that_fails_takes_back_the_ones_before_it() {
        let _one = RUN.lock().unwrap_or_else(|e| e.into_inner());
        let dir = tempfile::tempdir().unwrap();
        let (run, _, b) = two_held(dir.path());
        // Something takes the last output's path before the run ends: its rename fails.
        std::fs::create_dir(&b).unwrap();
        assert!(matches!(run.commit(), Err(OutputError::Io { path, .. }) if path == b));
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert_eq!(left, [b], "only the directory that blocked it");
    }

    #[test]
    fn refuses_to_overwrite_input() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.bag");
        std::fs::write(&input, b"bag").unwrap();
        let err = AtomicOutput::create(&dir.path().join("./in.bag"), &[&input])
            .err()
            .unwrap();
        assert!(matches!(err, OutputError::SameAsInput { .. }));
        assert!(AtomicOutput::create(Path::new("/nonexistent/dir/out.mcap"), &[]).is_err());
        assert!(matches!(
            AtomicOutput::create(dir.path(), &[]),
            Err(OutputError::IsDirectory { .. })
        ));
    }
}
