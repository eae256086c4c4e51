//! Bag ingest throughput: cdsp's ROS 1 reader (`sources::open` → `Recording`, everything the CLI does
//! before the pipeline) against Python `rosbags` reading and deserializing the same `/tf` messages.
//!
//! Run (release build; generates the bag on first use, about a minute, into /tmp, never committed):
//!
//! ```text
//! cargo bench -p cdsp-ingest --bench bag_throughput
//! CDSP_BENCH_BAG=/path/to/big.bag cargo bench -p cdsp-ingest --bench bag_throughput   # another bag
//! CDSP_BENCH_COMPRESSION=lz4 cargo bench -p cdsp-ingest --bench bag_throughput        # lz4 chunks
//! ```
//!
//! The generated bag is openni_tracker `/tf` at 30 Hz, 6 users × 15 joints, one transform per message,
//! ≥ 200 MB (`scripts/bench_ingest.py generate`). cdsp is timed three times (the best and the median are
//! printed); Python once, as its run takes minutes.

use ingest::sources::{self, SourceOptions};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --all-targets` runs this binary without it, and a
    // test run must not generate 200 MB.
    if !std::env::args().any(|a| a == "--bench") {
        println!("bag_throughput: skipped outside `cargo bench`");
        return;
    }
    let compression = std::env::var("CDSP_BENCH_COMPRESSION").unwrap_or_else(|_| "none".into());
    let bag = std::env::var_os("CDSP_BENCH_BAG")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(format!("/tmp/cdsp-bench/openni_tf_200mb_{compression}.bag"))
        });
    let script = testkit::workspace_root().join("scripts/bench_ingest.py");
    if !bag.exists() {
        std::fs::create_dir_all(bag.parent().expect("bag path has a directory"))
            .expect("create bench directory");
        eprintln!("generating {} with Python rosbags ...", bag.display());
        testkit::run_python(
            &script,
            &[
                "generate",
                bag.to_str().expect("UTF-8 path"),
                "--mb",
                "200",
                "--compression",
                &compression,
            ],
        );
    }
    let bytes = std::fs::metadata(&bag).expect("bag exists").len() as f64;

    let mut times = Vec::new();
    let mut messages = 0;
    let mut samples = 0;
    for _ in 0..3 {
        let start = Instant::now();
        let rec = sources::open(&bag, &SourceOptions::default()).expect("cdsp reads the bench bag");
        times.push(start.elapsed().as_secs_f64());
        messages = rec.topics["/tf"].messages;
        samples = rec.tracks.iter().map(|t| t.samples.len()).sum::<usize>();
    }
    times.sort_by(f64::total_cmp);
    let (best, median) = (times[0], times[1]);

    let out = testkit::run_python(&script, &["read", bag.to_str().expect("UTF-8 path")]);
    let py: serde_json::Value =
        serde_json::from_str(out.trim()).expect("bench_ingest.py prints JSON");
    let py_seconds = py["seconds"].as_f64().expect("seconds");
    assert_eq!(
        py["messages"].as_u64(),
        Some(messages),
        "both readers see the same /tf messages"
    );
    assert_eq!(
        py["transforms"].as_u64(),
        Some(samples as u64),
        "every transform becomes one sample"
    );

    let mb = bytes / 1e6;
    println!(
        "bag: {} ({mb:.1} MB, {messages} /tf messages, {compression} chunks)",
        bag.display()
    );
    println!(
        "{:<28} {:>10} {:>10} {:>14}",
        "reader", "seconds", "MB/s", "messages/s"
    );
    for (name, s) in [
        ("cdsp (best of 3)", best),
        ("cdsp (median of 3)", median),
        ("Python rosbags", py_seconds),
    ] {
        println!(
            "{name:<28} {s:>10.3} {:>10.1} {:>14.0}",
            mb / s,
            messages as f64 / s
        );
    }
    println!(
        "speed-up (best / median): {:.1}x / {:.1}x",
        py_seconds / best,
        py_seconds / median
    );
}
