//! ROS 1 and rosbag2 sources against bags written by Python `rosbags` (an independent implementation):
//! `tests/py/make_bags.py` writes the bags and, beside them, the joint positions and stamps cdsp must read
//! (kinect2 chains composed in Python). Bad-input tests damage copies of those bags.

use ingest::listing::TrackSummary;
use ingest::sources::{self, SourceError, SourceOptions};
use ingest::{NaturalSegmentation, Recording};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The bags of one test, in a directory of its own (tests run in parallel, and other test processes may
/// run this file at the same time), removed when the test ends.
struct Fixtures {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
    expected: Value,
}

fn fixtures() -> Fixtures {
    let tmp = tempfile::Builder::new()
        .prefix("cdsp-bags-")
        .tempdir()
        .unwrap();
    let dir = tmp.path().join("bags");
    let script = testkit::workspace_root().join("ingest/tests/py/make_bags.py");
    testkit::run_python(&script, &[dir.to_str().unwrap()]);
    let expected =
        serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap()).unwrap();
    Fixtures {
        _tmp: tmp,
        dir,
        expected,
    }
}

fn open(path: &Path, topic: Option<&str>) -> Result<Recording, SourceError> {
    sources::open(
        path,
        &SourceOptions {
            topic: topic.map(str::to_owned),
            ..SourceOptions::default()
        },
    )
}

/// Checks every expected topic of bag `name` (opened at `path`): tracks, stamps (exact), positions (1e-9).
fn check_bag(fx: &Fixtures, name: &str, path: &Path, format: &str) {
    let expected = &fx.expected[name];
    let tracks = expected["tracks"].as_object().unwrap();
    assert!(!tracks.is_empty());
    for (topic, want) in tracks {
        let rec = open(path, (topic != "/tf").then_some(topic.as_str()))
            .unwrap_or_else(|e| panic!("{name} {topic}: {e}"));
        assert_eq!(rec.format.name(), format);
        assert_eq!(rec.dim, 3);
        assert_eq!(rec.segmentation, NaturalSegmentation::Continuous);
        let want = want.as_array().unwrap();
        assert_eq!(
            rec.tracks.len(),
            want.len(),
            "{name} {topic}: number of tracks"
        );
        let mut compared = 0;
        for (track, want) in rec.tracks.iter().zip(want) {
            let what = format!("{name} {topic} {}/{:?}", track.joint, track.user);
            assert_eq!(track.joint, want["joint"].as_str().unwrap(), "{what}");
            assert_eq!(track.user.as_deref(), want["user"].as_str(), "{what}");
            assert_eq!(track.frame_id, want["frame"].as_str().unwrap(), "{what}");
            let stamps: Vec<u64> = want["stamps"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s.as_u64().unwrap())
                .collect();
            let got: Vec<u64> = track.samples.iter().map(|s| s.stamp_ns).collect();
            assert_eq!(got, stamps, "{what}: stamps");
            for (sample, p) in track
                .samples
                .iter()
                .zip(want["positions"].as_array().unwrap())
            {
                match (sample.position, p.as_array()) {
                    (None, None) => {}
                    (Some(got), Some(p)) => {
                        for k in 0..3 {
                            let d = (got[k] - p[k].as_f64().unwrap()).abs();
                            assert!(d <= 1e-9, "{what} at {}: {got:?} vs {p:?}", sample.stamp_ns);
                        }
                        compared += 1;
                    }
                    (got, p) => {
                        panic!("{what} at {}: got {got:?}, expected {p:?}", sample.stamp_ns)
                    }
                }
            }
        }
        assert!(compared > 0);
        for (topic, info) in expected["topics"].as_object().unwrap() {
            let got = rec
                .topics
                .get(topic)
                .unwrap_or_else(|| panic!("{name}: topic {topic} not listed"));
            assert_eq!(
                got.type_name,
                info["type"].as_str().unwrap(),
                "{name} {topic}"
            );
            assert_eq!(
                got.messages,
                info["messages"].as_u64().unwrap(),
                "{name} {topic}"
            );
        }
        assert_eq!(
            rec.topics.len(),
            expected["topics"].as_object().unwrap().len(),
            "{name}: topics"
        );
    }
}

#[test]
fn ros1_bags_with_every_chunk_compression_match_rosbags() {
    let fx = fixtures();
    for name in [
        "openni_none.bag",
        "openni_bz2.bag",
        "openni_lz4.bag",
        "kinect2_lz4.bag",
    ] {
        check_bag(&fx, name, &fx.dir.join(name), "ros1-bag");
    }
}

#[test]
fn rosbag2_mcap_and_sqlite3_match_rosbags_as_directory_and_as_file() {
    let fx = fixtures();
    for (name, ext, format) in [
        ("openni_mcap", "mcap", "rosbag2-mcap"),
        ("openni_sqlite3", "db3", "rosbag2-sqlite3"),
        ("kinect2_mcap", "mcap", "rosbag2-mcap"),
    ] {
        let dir = fx.dir.join(name);
        check_bag(&fx, name, &dir, format);
        check_bag(&fx, name, &dir.join(format!("{name}.{ext}")), format);
    }
}

#[test]
fn skeletons_carry_their_bones_and_users() {
    let fx = fixtures();
    let openni = open(&fx.dir.join("openni_bz2.bag"), None).unwrap();
    assert_eq!(openni.users(), vec!["1", "2"]);
    assert_eq!(openni.joints().len(), 15);
    assert!(openni
        .bones
        .contains(&("right_elbow".to_owned(), "right_hand".to_owned())));
    assert_eq!(openni.bones.len(), 14);
    let kinect2 = open(&fx.dir.join("kinect2_lz4.bag"), None).unwrap();
    assert_eq!(kinect2.users(), vec!["1", "3"]);
    // kinect2 bones come from the chain itself: every joint but the torso has one parent.
    assert_eq!(kinect2.bones.len(), 14);
    assert!(kinect2
        .bones
        .contains(&("right_elbow".to_owned(), "right_hand".to_owned())));
    assert!(kinect2
        .tracks
        .iter()
        .all(|t| t.frame_id == "camera_depth_frame"));
}

fn index_pos(bag: &[u8]) -> usize {
    let at = bag.windows(10).position(|w| w == b"index_pos=").unwrap() + 10;
    u64::from_le_bytes(bag[at..at + 8].try_into().unwrap()) as usize
}

fn write_case(fx: &Fixtures, name: &str, bytes: &[u8]) -> PathBuf {
    let dir = fx.dir.join("damaged");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// What check_chunks found out of bounds in a damaged rosbag2 MCAP file.
fn mcap_damage(result: Result<Recording, SourceError>, what: &str) -> contract::Damage {
    match result {
        Err(SourceError::DamagedMcap { source, .. }) => source,
        Err(other) => panic!("{what}: expected a DamagedMcap error, got {other}"),
        Ok(_) => panic!("{what}: a damaged bag was read without error"),
    }
}

fn corrupt_detail(result: Result<Recording, SourceError>, what: &str) -> String {
    match result {
        Err(SourceError::Corrupt { detail, .. }) => detail,
        Err(other) => panic!("{what}: expected a Corrupt error, got {other}"),
        Ok(_) => panic!("{what}: a damaged bag was read without error"),
    }
}

#[test]
fn truncated_ros1_bags_are_errors() {
    let fx = fixtures();
    for name in ["openni_none.bag", "openni_bz2.bag", "openni_lz4.bag"] {
        let bag = std::fs::read(fx.dir.join(name)).unwrap();
        let index = index_pos(&bag);
        for cut in [
            0,
            13,
            40,
            4096,
            4200,
            5000,
            bag.len() / 3,
            bag.len() / 2,
            index - 1,
            index,
            index + 7,
            bag.len() - 30,
            bag.len() - 1,
        ] {
            let path = write_case(&fx, &format!("cut{cut}-{name}"), &bag[..cut]);
            let what = format!("{name} cut at {cut} of {}", bag.len());
            match open(&path, None) {
                Err(SourceError::UnknownFormat { .. }) if cut < 13 => {}
                result => {
                    let detail = corrupt_detail(result, &what);
                    assert!(
                        detail.contains("truncated")
                            || detail.contains("incomplete")
                            || detail.contains("index position"),
                        "{what}: {detail}"
                    );
                }
            }
        }
    }
}

/// Offset of the first compressed stream (found by its magic) in the bag.
fn stream_start(bag: &[u8], magic: &[u8]) -> usize {
    bag.windows(magic.len()).position(|w| w == magic).unwrap()
}

#[test]
fn corrupt_compressed_chunks_are_errors() {
    let fx = fixtures();
    // bz2 streams start with `BZh9`, LZ4 frames with the magic 0x184D2204.
    for (name, magic) in [
        ("openni_bz2.bag", &b"BZh9"[..]),
        ("openni_lz4.bag", &[0x04, 0x22, 0x4d, 0x18][..]),
    ] {
        let bag = std::fs::read(fx.dir.join(name)).unwrap();
        let start = stream_start(&bag, magic);
        for (at, len) in [(start + 4, 1), (start + 60, 8), (start + 400, 32)] {
            let mut damaged = bag.clone();
            damaged[at..at + len].iter_mut().for_each(|b| *b = !*b);
            let what = format!("{name} with bytes {at}..{} inverted", at + len);
            let detail = corrupt_detail(
                open(
                    &write_case(&fx, &format!("flip{at}-{name}"), &damaged),
                    None,
                ),
                &what,
            );
            assert!(
                detail.contains("corrupt") && detail.contains("chunk"),
                "{what}: {detail}"
            );
        }
    }
}

#[test]
fn unknown_chunk_compression_is_named() {
    let fx = fixtures();
    let bag = std::fs::read(fx.dir.join("openni_lz4.bag")).unwrap();
    let text = b"compression=lz4";
    let mut damaged = bag.clone();
    let at = stream_start(&bag, text);
    damaged[at..at + text.len()].copy_from_slice(b"compression=zst");
    match open(&write_case(&fx, "zst.bag", &damaged), None) {
        Err(e @ SourceError::Unsupported { .. }) => assert!(e.to_string().contains("`zst`"), "{e}"),
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn files_that_are_not_bags_are_rejected() {
    let fx = fixtures();
    let text = write_case(
        &fx,
        "notes.bag",
        b"these are not the bags you are looking for\n",
    );
    assert!(matches!(
        open(&text, None),
        Err(SourceError::UnknownFormat { .. })
    ));
    let fake = write_case(
        &fx,
        "fake.bag",
        b"#ROSBAG V2.0\n\x05\x00\x00\x00garbage and more garbage",
    );
    corrupt_detail(open(&fake, None), "garbage after the bag magic");
    let mut mcap = std::fs::read(fx.dir.join("openni_mcap/openni_mcap.mcap")).unwrap();
    mcap.truncate(mcap.len() / 2);
    let damage = mcap_damage(
        open(&write_case(&fx, "half.mcap", &mcap), None),
        "truncated MCAP",
    );
    assert!(
        matches!(damage, contract::Damage::RecordPastEnd { .. }),
        "{damage}"
    );
    let db = fx.dir.join("damaged/other.db3");
    let _ = std::fs::remove_file(&db);
    let conn = rusqlite::Connection::open(&db).unwrap();
    conn.execute_batch("CREATE TABLE people (name TEXT); INSERT INTO people VALUES ('ada');")
        .unwrap();
    drop(conn);
    let detail = corrupt_detail(open(&db, None), "sqlite3 file that is not a rosbag2");
    assert!(detail.contains("topics"), "{detail}");
}

#[test]
fn missing_tf_or_topic_lists_the_topics_that_exist() {
    let fx = fixtures();
    for (path, topic) in [
        (fx.dir.join("no_tf.bag"), None),
        (fx.dir.join("openni_sqlite3"), Some("/right_hand")),
        (fx.dir.join("openni_mcap"), Some("/right_hand")),
    ] {
        match open(&path, topic) {
            Err(e @ SourceError::NoSuchTopic { .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(&format!("no topic {}", topic.unwrap_or("/tf"))),
                    "{msg}"
                );
                assert!(
                    msg.contains("/hand_point (geometry_msgs/")
                        && msg.contains("20 messages")
                        && msg.contains("/hand_pose"),
                    "{msg}"
                );
            }
            other => panic!("{}: expected NoSuchTopic, got {other:?}", path.display()),
        }
    }
}

#[test]
fn tf_without_skeleton_frames_names_the_frames_it_has() {
    let fx = fixtures();
    match open(&fx.dir.join("camera_tf.bag"), None) {
        Err(e @ SourceError::Unsupported { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("no openni_tracker")
                    && msg.contains("camera_link, openni_depth_frame"),
                "{msg}"
            );
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn transform_topic_reads_as_one_track_named_after_it() {
    let fx = fixtures();
    let rec = open(&fx.dir.join("openni_none.bag"), Some("/hand_tf")).unwrap();
    // Topic names are global; `--topic hand_tf` means the same topic.
    let unslashed = open(&fx.dir.join("openni_none.bag"), Some("hand_tf")).unwrap();
    assert_eq!(rec.tracks, unslashed.tracks);
    assert_eq!(rec.tracks.len(), 1);
    assert_eq!(rec.tracks[0].joint, "hand_tf");
    assert_eq!(rec.tracks[0].user, None);
    assert_eq!(rec.tracks[0].frame_id, "openni_depth_frame");
    assert!(rec.bones.is_empty());
}

#[test]
fn damaged_bytes_anywhere_never_panic() {
    let fx = fixtures();
    // Deterministic positions (an LCG), one inverted byte each: reading may fail or, where the damage
    // hits uncompressed payload, succeed with other numbers; it must never panic.
    for name in [
        "openni_none.bag",
        "openni_bz2.bag",
        "openni_lz4.bag",
        "kinect2_lz4.bag",
        "openni_mcap/openni_mcap.mcap",
        "openni_sqlite3/openni_sqlite3.db3",
    ] {
        let bag = std::fs::read(fx.dir.join(name)).unwrap();
        let ext = Path::new(name).extension().unwrap().to_str().unwrap();
        let mut state = 12345u64;
        let mut failures = 0;
        for i in 0..200 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let at = (state >> 33) as usize % bag.len();
            let mut damaged = bag.clone();
            damaged[at] = !damaged[at];
            let path = write_case(&fx, &format!("random{i}.{ext}"), &damaged);
            failures += open(&path, None).is_err() as usize;
        }
        assert!(failures > 0, "{name}: 200 damaged copies and not one error");
    }
}

#[test]
fn mcap_chunk_record_longer_than_its_chunk_is_an_error() {
    let fx = fixtures();
    // `mcap` 0.26 panics on this (an unchecked subtraction); cdsp checks the framing first.
    let mut mcap = std::fs::read(fx.dir.join("openni_mcap/openni_mcap.mcap")).unwrap();
    let u64_at =
        |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
    let mut pos = 8;
    while mcap[pos] != 0x06 {
        pos += 9 + u64_at(&mcap, pos + 1);
    }
    let compression_len =
        u32::from_le_bytes(mcap[pos + 9 + 28..pos + 9 + 32].try_into().unwrap()) as usize;
    assert_eq!(
        compression_len, 0,
        "rosbags writes uncompressed MCAP chunks"
    );
    let first_inner = pos + 9 + 40;
    mcap[first_inner + 1 + 3] = 0x7f; // the first inner record now claims about 2 GB
    let damage = mcap_damage(
        open(&write_case(&fx, "long_inner.mcap", &mcap), None),
        "MCAP chunk record past its chunk",
    );
    assert!(
        matches!(
            damage,
            contract::Damage::InnerRecordPastEnd { offset: 0, .. }
        ),
        "{damage}"
    );
    assert!(
        damage.to_string().contains("more than the chunk holds"),
        "{damage}"
    );
}

fn open_only(path: &Path, joint: &str) -> Recording {
    sources::open(
        path,
        &SourceOptions {
            only_joint: Some(joint.to_owned()),
            ..SourceOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `full` read with every sample, `part` with only `joint`'s (openni skeletons): the same tracks, the
/// others cut to their earliest sample.
fn check_left_out(what: &str, full: &Recording, part: &Recording, joint: &str) {
    assert_eq!(full.topics, part.topics, "{what}: topics");
    assert_eq!(full.bones, part.bones, "{what}: bones");
    assert_eq!(full.tracks.len(), part.tracks.len(), "{what}: tracks");
    for (f, p) in full.tracks.iter().zip(&part.tracks) {
        let track = format!("{what} {}/{:?}", f.joint, f.user);
        assert_eq!(
            (&f.joint, &f.user, &f.frame_id),
            (&p.joint, &p.user, &p.frame_id),
            "{track}"
        );
        if f.joint == joint {
            assert_eq!(f.samples, p.samples, "{track}: every sample");
        } else {
            let earliest = f.samples.iter().min_by_key(|s| s.stamp_ns).copied();
            assert_eq!(
                p.samples,
                earliest.into_iter().collect::<Vec<_>>(),
                "{track}"
            );
        }
    }
}

#[test]
fn leaving_other_joints_out_gives_the_same_demonstrations() {
    let fx = fixtures();
    // Bags with reaches in them (the sample recording and both layouts of the benchmark, all written
    // by Python rosbags), and the fixtures (random motion: the pipeline's verdict must agree too).
    let script = testkit::workspace_root().join("scripts/perf_side_by_side.py");
    let mut bags = vec![testkit::workspace_root().join("sample_logs/kinect_reach.bag")];
    for layout in ["openni", "grouped"] {
        let bag = fx.dir.join(format!("{layout}.bag"));
        let (path, layout) = (bag.to_str().unwrap(), layout);
        testkit::run_python(
            &script,
            &["generate-bag", path, "--mb", "2", "--layout", layout],
        );
        bags.push(bag);
    }
    let reaching = bags.len();
    for name in [
        "openni_none.bag",
        "openni_bz2.bag",
        "openni_lz4.bag",
        "kinect2_lz4.bag",
    ] {
        bags.push(fx.dir.join(name));
    }
    for (i, bag) in bags.iter().enumerate() {
        let what = bag.file_name().unwrap().to_string_lossy();
        let full = open(bag, None).unwrap();
        let part = open_only(bag, "right_hand");
        if what.starts_with("kinect2") {
            // Chains place every joint: none is left out.
            assert_eq!(full, part, "{what}");
        } else {
            check_left_out(&what, &full, &part, "right_hand");
        }
        let settings = ingest::Settings::defaults_for(3);
        let (a, b) = (
            ingest::run_pipeline(&full, &settings),
            ingest::run_pipeline(&part, &settings),
        );
        assert_eq!(a, b, "{what}: the pipeline's outcome");
        if i < reaching {
            assert!(!a.unwrap().demos.is_empty(), "{what}: demonstrations");
        }
    }
}

#[test]
fn a_single_other_joint_is_read_in_full() {
    // The pipeline would learn from head, the only joint: its samples must all be there.
    let fx = fixtures();
    let bag = fx.dir.join("head_only.bag");
    let part = open_only(&bag, "right_hand");
    assert_eq!(part, open(&bag, None).unwrap());
    assert_eq!(part.tracks[0].samples.len(), 30);
    check_bag(&fx, "head_only.bag", &bag, "ros1-bag");
}

#[test]
fn any_window_of_chunks_reads_the_same() {
    // The fixtures have small chunks (8 KiB): with a window of one chunk, every merge follows one decode.
    let fx = fixtures();
    for name in ["openni_none.bag", "openni_bz2.bag", "kinect2_lz4.bag"] {
        let path = fx.dir.join(name);
        let options = SourceOptions::default();
        let one = sources::ros1::open_with(&path, &options, 1).unwrap();
        assert_eq!(one, open(&path, None).unwrap(), "{name}");
    }
}

#[test]
fn summaries_gathered_while_reading_are_those_of_the_samples() {
    // `--list` reads bags into summaries (`TrackSummary`) instead of keeping every sample: with every
    // topic, with a joint's samples only, and (ROS 1) one chunk at a time, the summaries must be those
    // of the samples the same reading keeps.
    let fx = fixtures();
    let paths = [
        "openni_none.bag",
        "openni_bz2.bag",
        "kinect2_lz4.bag",
        "openni_mcap",
        "openni_sqlite3",
        "kinect2_mcap",
    ];
    let mut listed = 0;
    for name in paths {
        let path = fx.dir.join(name);
        let topics = fx.expected[name]["tracks"].as_object().unwrap();
        for topic in topics.keys() {
            for only_joint in [None, Some("left_hand")] {
                let options = SourceOptions {
                    topic: (topic != "/tf").then(|| topic.clone()),
                    only_joint: only_joint.map(str::to_owned),
                    ..SourceOptions::default()
                };
                let what = format!("{name} {topic} {only_joint:?}");
                let full = sources::open(&path, &options).unwrap_or_else(|e| panic!("{what}: {e}"));
                let summarised: Recording<TrackSummary> =
                    sources::open_into(&path, &options).unwrap();
                let samples = full.tracks.iter().map(|t| t.samples.len()).sum::<usize>();
                assert!(
                    samples > full.tracks.len(),
                    "{what}: too few samples to test"
                );
                assert_eq!(summarised, full.clone().into_store(), "{what}");
                if name.ends_with(".bag") {
                    let one_chunk: Recording<TrackSummary> =
                        sources::ros1::open_with(&path, &options, 1).unwrap();
                    assert_eq!(one_chunk, summarised, "{what}, one chunk at a time");
                }
                listed += 1;
            }
        }
    }
    assert!(listed >= 2 * paths.len());
}
