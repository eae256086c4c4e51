//! `--spawn` without `rerun` on PATH names the fix. (Its own test binary: it changes PATH.)

use viewer_blueprints::{Layout, RecordingName, Target, Viewer, ViewerError};

#[test]
fn spawn_without_rerun_on_path_says_how_to_install_it() {
    let empty = tempfile::tempdir().unwrap();
    std::env::set_var("PATH", empty.path());
    let err = Viewer::open(
        &Target::Spawn,
        Layout::Replay,
        &RecordingName::new("t", "t"),
        &[],
    )
    .err()
    .expect("no rerun");
    assert!(matches!(err, ViewerError::RerunNotInstalled), "{err}");
    assert!(
        err.to_string().contains("pip install rerun-sdk==0.36.3"),
        "{err}"
    );
}
