//! Output files are written to a temporary file beside the target and renamed into place on success,
//! so a failed or interrupted run never leaves a half-written file, and no tool overwrites its input.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, Once};
use thiserror::Error;

/// Exit status after an interrupt (128 + SIGINT), what shells report for a process killed by Ctrl-C.
pub const INTERRUPTED_EXIT_CODE: i32 = 130;

/// Temporary files of the outputs being written in this process. Ctrl-C (SIGINT) or SIGTERM would kill
/// the process without running destructors, leaving `.partial` files behind; the handler installed by
/// the first [`AtomicOutput::create`] removes every file listed here and exits with
/// [`INTERRUPTED_EXIT_CODE`]. Commit renames while holding the lock, so an interrupt either removes the
/// temporary file or finds the output complete in place, never half of each.
static LIVE_TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static INSTALL_HANDLER: Once = Once::new();

fn live_temps() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves the list itself intact.
    LIVE_TEMPS.lock().unwrap_or_else(|e| e.into_inner())
}

fn install_interrupt_handler() {
    INSTALL_HANDLER.call_once(|| {
        // Fails only if the program installed its own handler; then that handler is in charge.
        let _ = ctrlc::set_handler(|| {
            let temps = live_temps();
            for path in temps.iter() {
                let _ = std::fs::remove_file(path);
            }
            eprintln!("interrupted: no output was written");
            std::process::exit(INTERRUPTED_EXIT_CODE);
        });
    });
}

fn forget_temp(path: &Path) {
    live_temps().retain(|p| p != path);
}

#[derive(Debug, Error)]
pub enum OutputError {
    #[error("output {output} is the same file as the input {input}; choose another output path")]
    SameAsInput { output: PathBuf, input: PathBuf },
    #[error("cannot write {path}: the directory {dir} does not exist")]
    NoDirectory { path: PathBuf, dir: PathBuf },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// A file being written; it appears at its path only when [`AtomicOutput::commit`] succeeds.
pub struct AtomicOutput {
    target: PathBuf,
    file: BufWriter<tempfile::NamedTempFile>,
    _live: LiveTemp,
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
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".partial")
            .tempfile_in(&dir)
            .map_err(|source| OutputError::Io {
                path: target.into(),
                source,
            })?;
        install_interrupt_handler();
        live_temps().push(tmp.path().to_path_buf());
        let live = LiveTemp(tmp.path().to_path_buf());
        Ok(Self {
            target: target.into(),
            file: BufWriter::with_capacity(1 << 20, tmp),
            _live: live,
        })
    }

    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(self) -> Result<(), OutputError> {
        let target = self.target;
        let io = |source| OutputError::Io {
            path: target.clone(),
            source,
        };
        let tmp = self.file.into_inner().map_err(|e| io(e.into_error()))?;
        tmp.as_file().sync_all().map_err(io)?;
        // Temp files are created 0600; outputs are ordinary files.
        set_default_permissions(tmp.as_file()).map_err(io)?;
        let temp_path = tmp.path().to_path_buf();
        let mut temps = live_temps();
        let persisted = tmp.persist(&target);
        temps.retain(|p| p != &temp_path);
        drop(temps);
        persisted.map_err(|e| io(e.error))?;
        Ok(())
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
        self.file.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl std::io::Seek for AtomicOutput {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_appears_until_commit() {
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
    }
}
