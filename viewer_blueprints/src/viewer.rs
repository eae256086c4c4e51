//! Where a tool's recording goes: an `.rrd` file (written to a temporary file and renamed when the
//! tool finishes, so a failed run leaves no partial file), a viewer spawned for it, a running viewer,
//! or stdout (for the data-loader plugin). The layout's blueprint is sent first in every case.

use crate::layouts::Layout;
use crate::name::RecordingName;
use contract::{AtomicOutput, OutputError};
use re_sdk::external::re_log_encoding::{CrateVersion, EncodeError, Encoder, EncodingOptions};
use re_sdk::sink::{LogSink, SinkFlushError};
use re_sdk::{RecordingStream, RecordingStreamBuilder, RecordingStreamError, SpawnError};
use std::net::{TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use thiserror::Error;

/// The exit code by which an external importer tells the Rerun viewer that it does not handle a file, so
/// that the viewer tries the others: Rerun's importer protocol, `rerun::EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE`
/// (the `rerun` umbrella crate is not a dependency of cdsp, see the workspace's Cargo.toml).
pub const EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE: i32 = 66;

/// The `rerun-sdk` release whose viewer matches the `rerun` crate cdsp is built with.
pub const RERUN_SDK_PIP: &str = "pip install rerun-sdk==0.36.3";

/// Where to send a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Write an `.rrd` file.
    Rrd(PathBuf),
    /// Start a viewer (`rerun` on PATH) and stream to it.
    Spawn,
    /// Stream to a running viewer, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    Connect(String),
    /// Stream an `.rrd` to standard output (Rerun's external data-loader protocol).
    Stdout,
}

/// Why a recording could not be opened, sent or written.
#[derive(Debug, Error)]
pub enum ViewerError {
    /// The `.rrd` path cannot be written (it is an input, a directory, ...).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// `--spawn` was asked for but there is no `rerun` executable on PATH.
    #[error("cannot start the Rerun viewer: `rerun` is not on PATH. Install the matching viewer with `{RERUN_SDK_PIP}`")]
    RerunNotInstalled,
    /// `rerun` is on PATH but could not be started.
    #[error("cannot start the Rerun viewer: {0}")]
    Spawn(SpawnError),
    /// The `--connect` URL is not a Rerun proxy address, or its host does not resolve.
    #[error(
        "`{url}` is not a Rerun viewer address (expected e.g. `{}`): {reason}",
        re_sdk::DEFAULT_CONNECT_URL
    )]
    BadUrl {
        /// The URL given.
        url: String,
        /// Why it is not usable.
        reason: String,
    },
    /// Nothing accepts a connection at the `--connect` address (checked before any work is done).
    #[error("no Rerun viewer is listening at {url} ({reason}); start one with `rerun` (install: `{RERUN_SDK_PIP}`)")]
    NoViewer {
        /// The URL given.
        url: String,
        /// The last connection error.
        reason: String,
    },
    /// The Rerun SDK could not set up or log to the recording stream.
    #[error("cannot set up the Rerun recording: {0}")]
    Recording(#[from] RecordingStreamError),
    /// Encoding the `.rrd` file failed; the file does not appear.
    #[error("cannot write the Rerun recording {path}: {source}")]
    Encode {
        /// The `.rrd` path.
        path: PathBuf,
        /// What the encoder said.
        source: EncodeError,
    },
    /// Flushing the stream at the end failed: a viewer did not receive everything.
    #[error("the Rerun viewer did not receive all data: {0}")]
    Flush(SinkFlushError),
}

/// An open recording. Log through [`Viewer::stream`], then call [`Viewer::finish`]; dropping it
/// without finishing discards an `.rrd` that was being written.
pub struct Viewer {
    stream: RecordingStream,
    file: Option<Arc<RrdFileSink>>,
}

impl Viewer {
    /// Opens `target` for a recording shown with `layout`, with a fixed id (reruns do not depend on random
    /// ids) and a name for the viewer's sources panel (see [`RecordingName`]). `inputs` are the tool's
    /// input files, which an `.rrd` target must not overwrite.
    pub fn open(
        target: &Target,
        layout: Layout,
        name: &RecordingName,
        inputs: &[&Path],
    ) -> Result<Self, ViewerError> {
        let builder =
            RecordingStreamBuilder::new(layout.application_id()).recording_id(name.id.as_str());
        let (stream, file) = match target {
            Target::Rrd(path) => {
                let sink = Arc::new(RrdFileSink::create(path, inputs)?);
                let stream = builder.buffered()?;
                stream.set_sink(Box::new(SharedSink(sink.clone())));
                (stream, Some(sink))
            }
            Target::Spawn => {
                re_sdk::spawn(&re_sdk::SpawnOptions::default()).map_err(|e| match e {
                    SpawnError::ExecutableNotFoundInPath { .. } => ViewerError::RerunNotInstalled,
                    other => ViewerError::Spawn(other),
                })?;
                (
                    builder.connect_grpc_opts(re_sdk::DEFAULT_CONNECT_URL)?,
                    None,
                )
            }
            Target::Connect(url) => {
                probe_viewer(url)?;
                (builder.connect_grpc_opts(url.as_str())?, None)
            }
            Target::Stdout => (builder.stdout()?, None),
        };
        // With an explicit id the SDK sends no recording properties; the name alone is deterministic.
        stream.send_recording_name(name.name.as_str())?;
        layout.send(
            &stream,
            re_sdk::blueprint::BlueprintActivation {
                make_active: true,
                make_default: false,
            },
        )?;
        Ok(Self { stream, file })
    }

    /// The stream to log the recording's data to.
    pub fn stream(&self) -> &RecordingStream {
        &self.stream
    }

    /// Sends everything; an `.rrd` target gets its footer and appears at its path.
    pub fn finish(self) -> Result<(), ViewerError> {
        self.stream.flush_blocking().map_err(ViewerError::Flush)?;
        if let Some(file) = &self.file {
            file.finish()?;
        }
        Ok(())
    }
}

/// The gRPC sink only reports a missing viewer after a five-second flush timeout at the end
/// ("gRPC has been unable to connect for 5s"); checking the port first fails fast, before any work.
fn probe_viewer(url: &str) -> Result<(), ViewerError> {
    let bad = |reason: String| ViewerError::BadUrl {
        url: url.to_owned(),
        reason,
    };
    let uri: re_sdk::external::re_uri::ProxyUri = url
        .parse()
        .map_err(|e: re_sdk::external::re_uri::Error| bad(e.to_string()))?;
    let host = uri.origin.host.to_string();
    let addrs: Vec<_> = (host.as_str(), uri.origin.port)
        .to_socket_addrs()
        .map_err(|e| bad(format!("cannot resolve {host}: {e}")))?
        .collect();
    let mut last = String::from("no address");
    for addr in addrs {
        match TcpStream::connect_timeout(&addr, Duration::from_secs(2)) {
            Ok(_) => return Ok(()),
            Err(e) => last = e.to_string(),
        }
    }
    Err(ViewerError::NoViewer {
        url: url.to_owned(),
        reason: last,
    })
}

/// Encodes log messages into an [`AtomicOutput`]; [`RrdFileSink::finish`] writes the footer and
/// renames the file into place. (Rerun's own `FileSink` writes straight to the final path.)
pub(crate) struct RrdFileSink {
    path: PathBuf,
    state: Mutex<SinkState>,
}

struct SinkState {
    encoder: Option<Encoder<AtomicOutput>>,
    /// The first encoding error; `LogSink::send` cannot return it, so `finish` does.
    error: Option<EncodeError>,
}

impl RrdFileSink {
    pub(crate) fn create(path: &Path, inputs: &[&Path]) -> Result<Self, ViewerError> {
        let out = AtomicOutput::create(path, inputs)?;
        let encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            out,
        )
        .map_err(|source| ViewerError::Encode {
            path: path.into(),
            source,
        })?;
        Ok(Self {
            path: path.into(),
            state: Mutex::new(SinkState {
                encoder: Some(encoder),
                error: None,
            }),
        })
    }

    fn lock(&self) -> MutexGuard<'_, SinkState> {
        // A panic while encoding leaves nothing worth protecting: keep going with what is there.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub(crate) fn append(&self, msg: &re_sdk::log::LogMsg) {
        let mut state = self.lock();
        if state.error.is_some() {
            return;
        }
        if let Some(encoder) = state.encoder.as_mut() {
            if let Err(e) = encoder.append(msg) {
                state.error = Some(e);
            }
        }
    }

    pub(crate) fn finish(&self) -> Result<(), ViewerError> {
        let mut state = self.lock();
        let err = |source| ViewerError::Encode {
            path: self.path.clone(),
            source,
        };
        if let Some(e) = state.error.take() {
            state.encoder = None;
            return Err(err(e));
        }
        let Some(mut encoder) = state.encoder.take() else {
            return Ok(());
        };
        encoder.finish().map_err(err)?;
        encoder.into_inner().map_err(err)?.commit()?;
        Ok(())
    }
}

/// The stream owns its sink; the [`Viewer`] keeps a second handle to finish the file.
struct SharedSink(Arc<RrdFileSink>);

impl LogSink for SharedSink {
    fn send(&self, msg: re_sdk::log::LogMsg) {
        self.0.append(&msg);
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        let mut state = self.0.lock();
        if let Some(encoder) = state.encoder.as_mut() {
            encoder
                .flush_blocking()
                .map_err(|e| SinkFlushError::failed(e.to_string()))?;
        }
        Ok(())
    }
}
