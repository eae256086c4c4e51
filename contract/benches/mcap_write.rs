//! MCAP writing throughput: `Ros2McapWriter` writing N messages (half `geometry_msgs/msg/PointStamped`
//! positions, half `Vector3Stamped` velocities, as demos.mcap holds them) through an `AtomicOutput`,
//! the way every cdsp tool writes its files. `scripts/perf_side_by_side.sh` runs it beside Python `mcap` +
//! `mcap-ros2-support` writing the same messages (`scripts/perf_side_by_side.py write-mcap`) and prints
//! the ratio; both use zstd chunks of 1 MiB at the default level.
//!
//! ```text
//! cargo bench -p cdsp-contract --bench mcap_write -- --messages 1000000 --out /tmp/cdsp-write.mcap
//! ```
//!
//! Prints one JSON line: `{"seconds", "messages", "bytes"}`. The message values are a function of the
//! index only, identical to the Python side's, so both files hold the same messages.

use contract::msgs::{Header, PointStamped, Time, Vector3Stamped};
use contract::{AtomicOutput, Ros2McapWriter};
use std::path::PathBuf;
use std::time::Instant;

/// First stamp (ns) and spacing (30 Hz), as the Kinect recordings have them.
const START_NS: u64 = 1_700_000_000_000_000_000;
const STEP_NS: u64 = 33_333_333;
const POSITION: &str = "/cdsp/bench/position";
const VELOCITY: &str = "/cdsp/bench/velocity";
const FRAME: &str = "openni_depth_frame";

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // `cargo bench` passes `--bench`; `cargo test --all-targets` runs this binary without it, and a test
    // run must not write a million messages.
    if !args.iter().any(|a| a == "--bench") {
        println!("mcap_write: skipped outside `cargo bench`");
        return;
    }
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let messages: u64 = value("--messages")
        .map(|s| s.parse().expect("--messages takes a count"))
        .unwrap_or(1_000_000);
    let out = value("--out")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("cdsp-bench-mcap-write.mcap"));

    let start = Instant::now();
    let output = AtomicOutput::create(&out, &[]).expect("output can be created");
    let mut writer = Ros2McapWriter::new(output).expect("MCAP writer starts");
    // One message of each type, refilled for every sample (as ingest writes demonstrations).
    let mut position = PointStamped {
        header: Header::new(START_NS, FRAME),
        ..PointStamped::default()
    };
    let mut velocity = Vector3Stamped {
        header: Header::new(START_NS, FRAME),
        ..Vector3Stamped::default()
    };
    for i in 0..messages {
        // Message i is sample k = i / 2: its position (even i) or its velocity (odd i).
        let k = i / 2;
        let stamp = START_NS + k * STEP_NS;
        let phase = 0.001 * k as f64;
        if i % 2 == 0 {
            position.header.stamp = Time::from_nanos(stamp);
            position.point = [phase.sin(), phase.cos(), 0.5 + 1e-6 * k as f64];
            writer
                .write(POSITION, stamp, &position)
                .expect("write position");
        } else {
            velocity.header.stamp = Time::from_nanos(stamp);
            velocity.vector = [phase.cos(), -phase.sin(), 1e-6];
            writer
                .write(VELOCITY, stamp, &velocity)
                .expect("write velocity");
        }
    }
    writer
        .finish()
        .expect("MCAP summary written")
        .commit()
        .expect("output renamed into place");
    let seconds = start.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&out).expect("output exists").len();
    println!(
        "{}",
        serde_json::json!({ "seconds": seconds, "messages": messages, "bytes": bytes })
    );
}
