//! `remove_partial_outputs`, what an interrupt handler calls: the temporary files of outputs being written
//! go, outputs already in place stay. (Its own test binary: it removes every live temporary of the process.)

use contract::output::remove_partial_outputs;
use contract::{AtomicOutput, RunOutputs};
use std::io::Write;

fn names(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn partial_outputs_are_removed_and_complete_ones_stay() {
    let dir = tempfile::tempdir().unwrap();
    let done = dir.path().join("done.mcap");
    let mut out = AtomicOutput::create(&done, &[]).unwrap();
    out.write_all(b"complete").unwrap();
    out.commit().unwrap();

    let mut writing = AtomicOutput::create(&dir.path().join("writing.mcap"), &[]).unwrap();
    writing.write_all(b"half").unwrap();
    // Written in full but held back by its run: not in place yet, so it goes too.
    let run = RunOutputs::hold();
    let mut held = AtomicOutput::create(&dir.path().join("held.png"), &[]).unwrap();
    held.write_all(b"png").unwrap();
    held.commit().unwrap();
    let partials = names(dir.path())
        .iter()
        .filter(|n| n.ends_with(".partial"))
        .count();
    assert_eq!(partials, 2, "{:?}", names(dir.path()));

    let removed = remove_partial_outputs();
    assert!(removed.completed_any(), "done.mcap was renamed into place");
    assert_eq!(names(dir.path()), ["done.mcap"]);
    assert_eq!(std::fs::read(&done).unwrap(), b"complete");
    drop(removed);
    // The process goes on here (a handler would exit): dropping what is left finds nothing to delete.
    drop(writing);
    drop(run);
    assert_eq!(names(dir.path()), ["done.mcap"]);
}
