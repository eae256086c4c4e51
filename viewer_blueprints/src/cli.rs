//! The `--rrd` / `--spawn` / `--connect` options every cdsp tool shares (flatten into a clap parser).

use crate::layouts::Layout;
use crate::name::RecordingName;
use crate::viewer::{Target, Viewer, ViewerError};
use std::path::{Path, PathBuf};

/// Where a tool sends a Rerun recording of its run; at most one of the options.
#[derive(Debug, Clone, Default, clap::Args)]
#[group(multiple = false)]
pub struct ViewerArgs {
    /// Also write a Rerun recording of this run to PATH (`.rrd`, with the stage's viewer layout
    /// embedded; open it with `rerun PATH`). Written atomically: nothing appears if the run fails.
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    /// Also stream this run to a new Rerun viewer (needs `rerun` on PATH: `pip install rerun-sdk==0.36.3`).
    #[arg(long)]
    pub spawn: bool,
    /// Also stream this run to a running Rerun viewer at URL, e.g. `rerun+http://127.0.0.1:9876/proxy`
    /// (what a plain `rerun` listens on).
    #[arg(long, value_name = "URL")]
    pub connect: Option<String>,
}

impl ViewerArgs {
    /// Where to send the recording, if anywhere.
    pub fn target(&self) -> Option<Target> {
        match (&self.rrd, self.spawn, &self.connect) {
            (Some(path), _, _) => Some(Target::Rrd(path.clone())),
            (_, true, _) => Some(Target::Spawn),
            (_, _, Some(url)) => Some(Target::Connect(url.clone())),
            _ => None,
        }
    }

    /// Opens the recording the options ask for, if any (see [`Viewer::open`]). Tools call this before
    /// their main work (once their inputs are read and hashed: the recording's id comes from them), so that
    /// a missing viewer or a bad `--rrd` path fails fast.
    pub fn open(
        &self,
        layout: Layout,
        name: &RecordingName,
        not_these: &[&Path],
    ) -> Result<Option<Viewer>, ViewerError> {
        self.target()
            .map(|t| Viewer::open(&t, layout, name, not_these))
            .transpose()
    }
}
