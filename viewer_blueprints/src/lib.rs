//! Rerun viewer layouts (blueprints) for cdsp's recordings, the entity tree they point at, and the
//! sinks the tools log through (`--rrd`, `--spawn`, `--connect`).

pub mod cli;
pub mod entities;
pub mod layouts;
pub mod logging;
pub mod name;
pub mod rbl;
pub mod viewer;

pub use cli::ViewerArgs;
pub use layouts::Layout;
pub use name::RecordingName;
pub use rbl::write_rbl;
pub use viewer::{
    Target, Viewer, ViewerError, EXTERNAL_IMPORTER_INCOMPATIBLE_EXIT_CODE, RERUN_SDK_PIP,
};
