//! Entry points of cdsp's fuzz targets, one function per target, each taking the raw fuzz input.
//!
//! They live here, in a normal workspace member, rather than in `fuzz/` (which needs nightly flags), so
//! that two runners call the very same code: the `cargo fuzz` targets in `fuzz/fuzz_targets/`, and the
//! plain `#[test]` in `tests/fuzz_seeds.rs` that replays every saved seed and crash input in
//! `fuzz/corpus-seeds/<target>/` on stable Rust in CI. A target "fails" only by panicking (or by an
//! allocation the fuzzer's memory limit catches); any `Err` is the correct answer to bad input.

pub mod targets;

/// A fuzz target's entry point: takes the raw input, fails only by panicking.
pub type Target = fn(&[u8]);

/// Every target: its name (the directory under `fuzz/corpus-seeds/` and the `cargo fuzz` target name)
/// and its entry point.
pub const TARGETS: &[(&str, Target)] = &[
    ("ros1_bag", targets::ros1_bag),
    ("ros1_messages", targets::ros1_messages),
    ("cdr_messages", targets::cdr_messages),
    ("rosbag2_mcap", targets::rosbag2_mcap),
    ("rosbag2_sqlite_file", targets::rosbag2_sqlite_file),
    ("rosbag2_sqlite_rows", targets::rosbag2_sqlite_rows),
    ("kinect_csv", targets::kinect_csv),
    ("azure_json", targets::azure_json),
    ("ntu_skeleton", targets::ntu_skeleton),
    ("matfile", targets::matfile),
    ("lasa_mat", targets::lasa_mat),
    ("pipeline", targets::pipeline),
    ("demos_mcap", targets::demos_mcap),
    ("model_json", targets::model_json),
    ("scene_toml", targets::scene_toml),
    ("task_toml", targets::task_toml),
];
