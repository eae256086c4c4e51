//! Child processes with a deadline: no test waits for a child forever. A child that outlives its deadline (or
//! the [`Child`] that owns it) is stopped with SIGTERM and, after [`GRACE`], SIGKILL, and the test fails saying
//! which command hung and what it had printed.
//!
//! Every child starts in a process group of its own, so that stopping it also stops what it started (`make`'s
//! tools, `script`'s shell, the importers the `rerun` viewer runs), with its standard input at `/dev/null` (a
//! process outside the terminal's foreground group that reads from the terminal would be stopped) and with
//! SIGINT at its default action: a background job of a non-interactive shell (`(setsid nohup scripts/test.sh
//! &)`, some CI runners) starts with SIGINT ignored and every child would inherit that, so a test that
//! interrupts a child as Ctrl-C does would wait for nothing. On Linux a child also gets SIGTERM when the test
//! that started it dies (a Ctrl-C of the test command does not reach the child's own process group).

use nix::sys::signal::{self, SaFlags, SigAction, SigHandler, SigSet, Signal};
use nix::unistd::Pid;
use std::io::Read;
use std::os::unix::process::CommandExt;
use std::process::{Command, ExitStatus, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long [`output`] and [`status`] wait: far longer than any tool run of the tests takes (the slowest, fits
/// in the test profile, take a minute or two on two cores), short enough that a hung one ends the run.
pub const DEADLINE: Duration = Duration::from_secs(600);

/// Between SIGTERM and SIGKILL: time to remove temporary outputs and exit.
pub const GRACE: Duration = Duration::from_secs(5);

/// Runs `cmd` to its end with stdout and stderr captured, as `Command::output` does, within [`DEADLINE`].
///
/// # Panics
/// When it cannot start, or is still running at the deadline (it is then stopped).
pub fn output(cmd: &mut Command) -> Output {
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    Child::spawn(cmd, DEADLINE).wait()
}

/// Runs `cmd` to its end with stdout and stderr where `cmd` sends them (inherited unless set), as
/// `Command::status` does, within [`DEADLINE`].
///
/// # Panics
/// As [`output`].
pub fn status(cmd: &mut Command) -> ExitStatus {
    status_within(cmd, DEADLINE)
}

/// [`status`] with another deadline.
pub fn status_within(cmd: &mut Command, within: Duration) -> ExitStatus {
    Child::spawn(cmd, within).wait().status
}

/// A child that ran past its deadline and was stopped.
#[derive(Debug)]
pub struct TimedOut {
    /// The command line.
    pub command: String,
    /// How long it was given.
    pub within: Duration,
    /// What it printed before it was stopped, and how it ended (by SIGTERM or SIGKILL).
    pub output: Output,
}

impl std::fmt::Display for TimedOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}` was still running after {:?} and was stopped ({}).\nstdout:\n{}\nstderr:\n{}",
            self.command,
            self.within,
            self.output.status,
            String::from_utf8_lossy(&self.output.stdout),
            String::from_utf8_lossy(&self.output.stderr)
        )
    }
}

/// A running child process with a deadline, counted from its start. Dropping it stops the child if it is
/// still running, so a test that fails half-way leaves nothing behind.
pub struct Child {
    child: std::process::Child,
    command: String,
    started: Instant,
    within: Duration,
    stdout: Option<Pipe>,
    stderr: Option<Pipe>,
    reaped: Option<ExitStatus>,
}

/// A captured output stream, read on a thread of its own (a child blocks when a pipe it writes fills up)
/// into a buffer that can be taken whole or, when a process keeps the pipe open, as far as it got.
struct Pipe {
    data: Arc<Mutex<Vec<u8>>>,
    reader: JoinHandle<()>,
}

impl Pipe {
    fn read(mut from: impl Read + Send + 'static) -> Self {
        let data = Arc::new(Mutex::new(Vec::new()));
        let sink = data.clone();
        let reader = std::thread::spawn(move || {
            let mut buf = [0u8; 8192];
            while let Ok(n @ 1..) = from.read(&mut buf) {
                sink.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .extend_from_slice(&buf[..n]);
            }
        });
        Self { data, reader }
    }

    fn take(&self) -> Vec<u8> {
        std::mem::take(&mut *self.data.lock().unwrap_or_else(|p| p.into_inner()))
    }
}

fn command_line(cmd: &Command) -> String {
    std::iter::once(cmd.get_program())
        .chain(cmd.get_args())
        .map(|a| a.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Sets up the child between fork and exec (see the module documentation).
fn prepare(cmd: &mut Command) {
    cmd.stdin(Stdio::null()).process_group(0);
    #[allow(unsafe_code)]
    // SAFETY: the closure runs in the forked child before exec. It only calls sigaction(2) and prctl(2), both
    // async-signal-safe, with values built on the stack: no allocation, no lock.
    unsafe {
        cmd.pre_exec(|| {
            let default = SigAction::new(SigHandler::SigDfl, SaFlags::empty(), SigSet::empty());
            signal::sigaction(Signal::SIGINT, &default)?;
            #[cfg(target_os = "linux")]
            nix::sys::prctl::set_pdeathsig(Signal::SIGTERM)?;
            Ok(())
        });
    }
}

impl Child {
    /// Starts `cmd` (set up as the module documentation says); `within` counts from now. Piped stdout and
    /// stderr are collected for [`Child::wait`].
    ///
    /// # Panics
    /// When it cannot start.
    pub fn spawn(cmd: &mut Command, within: Duration) -> Self {
        prepare(cmd);
        let command = command_line(cmd);
        let mut child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start `{command}`: {e}"));
        let stdout = child.stdout.take().map(Pipe::read);
        let stderr = child.stderr.take().map(Pipe::read);
        Self {
            child,
            command,
            started: Instant::now(),
            within,
            stdout,
            stderr,
            reaped: None,
        }
    }

    /// Sends `sig` to the child itself (not to what it started), e.g. SIGINT as Ctrl-C does.
    ///
    /// # Panics
    /// When the child has already been waited for, or the signal cannot be sent.
    pub fn signal(&self, sig: Signal) {
        assert!(
            self.reaped.is_none(),
            "`{}` has already ended: no {sig} for it",
            self.command
        );
        signal::kill(self.pid(), sig)
            .unwrap_or_else(|e| panic!("cannot send {sig} to `{}`: {e}", self.command));
    }

    /// Its exit status if it has ended, without waiting.
    pub fn try_wait(&mut self) -> Option<ExitStatus> {
        if self.reaped.is_none() {
            self.reaped = self
                .child
                .try_wait()
                .unwrap_or_else(|e| panic!("cannot wait for `{}`: {e}", self.command));
        }
        self.reaped
    }

    /// Waits for the end of the child and of its output.
    ///
    /// # Panics
    /// At the deadline, after stopping it (with what it printed).
    pub fn wait(self) -> Output {
        self.wait_or_stop().unwrap_or_else(|e| panic!("{e}"))
    }

    /// Waits for the end of the child and of its output; at the deadline stops it and says so.
    pub fn wait_or_stop(mut self) -> Result<Output, TimedOut> {
        let deadline = self.started + self.within;
        let mut pause = Duration::from_millis(1);
        loop {
            if self.try_wait().is_some() && !self.pipes_open() {
                return Ok(self.collect());
            }
            if Instant::now() >= deadline {
                self.stop();
                return Err(TimedOut {
                    command: self.command.clone(),
                    within: self.within,
                    output: self.collect(),
                });
            }
            std::thread::sleep(pause.min(deadline.saturating_duration_since(Instant::now())));
            pause = (pause * 2).min(Duration::from_millis(50));
        }
    }

    fn pid(&self) -> Pid {
        Pid::from_raw(self.child.id() as i32)
    }

    /// Whether a captured stream is still open: the child, or something it started, can still write to it.
    fn pipes_open(&self) -> bool {
        [&self.stdout, &self.stderr]
            .into_iter()
            .flatten()
            .any(|p| !p.reader.is_finished())
    }

    /// SIGTERM, then SIGKILL, to the process group; returns once the child is reaped and its pipes are closed
    /// (or, when something outside the group holds them, after another grace period).
    fn stop(&mut self) {
        let group = self.pid();
        // While a member of the group lives the id cannot be reused, and the child is one until it is reaped;
        // after that, the group is signalled only while its pipes are open, i.e. while members remain.
        for sig in [Signal::SIGTERM, Signal::SIGKILL] {
            if self.try_wait().is_some() && !self.pipes_open() {
                return;
            }
            let _ = signal::killpg(group, sig);
            let until = Instant::now() + GRACE;
            while Instant::now() < until && (self.try_wait().is_none() || self.pipes_open()) {
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        if self.reaped.is_none() {
            // SIGKILL cannot be refused: this returns at once.
            self.reaped = self.child.wait().ok();
        }
    }

    fn collect(&mut self) -> Output {
        Output {
            status: self.reaped.expect("collected after the child ended"),
            stdout: self.stdout.as_ref().map(Pipe::take).unwrap_or_default(),
            stderr: self.stderr.as_ref().map(Pipe::take).unwrap_or_default(),
        }
    }
}

impl Drop for Child {
    fn drop(&mut self) {
        if self.reaped.is_none() {
            self.stop();
        }
    }
}

/// Runs the test `name` of the running test binary again as a background job of a non-interactive shell runs
/// it: with SIGINT ignored (`trap '' INT`, inherited by the binary), within [`DEADLINE`]. For tests that
/// interrupt a child as Ctrl-C does, which must pass there too.
///
/// # Panics
/// When the test fails, does not exist (nothing ran), or hangs.
pub fn passes_with_sigint_ignored(name: &str) {
    let exe = std::env::current_exe().expect("the test knows its own path");
    let out = output(
        Command::new("bash")
            .args(["-c", "trap '' INT; exec \"$@\"", "sigint-ignored"])
            .arg(exe)
            .args(["--exact", name, "--test-threads", "1"]),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("test result: ok. 1 passed"),
        "{name} with SIGINT ignored: {}\nstdout:\n{stdout}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs `work` on a thread of its own and waits for it at most `within` (an in-process wait on a socket, say).
///
/// # Panics
/// When `work` panics, or has not finished at the deadline (naming `what`; the thread is left behind).
pub fn finishes_within<T: Send + 'static>(
    what: &str,
    within: Duration,
    work: impl FnOnce() -> T + Send + 'static,
) -> T {
    let (done, result) = std::sync::mpsc::channel();
    let worker = std::thread::spawn(move || {
        let _ = done.send(work());
    });
    match result.recv_timeout(within) {
        Ok(value) => value,
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
            panic!("{what} did not finish within {within:?}")
        }
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            // The sender is gone without a value: `work` panicked; show its panic.
            match worker.join() {
                Err(panic) => std::panic::resume_unwind(panic),
                Ok(()) => unreachable!("the worker sends before it returns"),
            }
        }
    }
}
