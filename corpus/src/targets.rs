//! One function per fuzz target. Readers that take a path get the input through a scratch file (in
//! `/dev/shm` when it exists, so that a fuzzing run does not wear the disk); readers that take bytes or
//! text get it directly. After a successful parse each target also uses the result the way the tools
//! do next (evaluate a model, measure clearance to obstacles), because a value that parses but panics
//! when used is the same bug.

use contract::msgs::cdsp::{ReplayEvent, TrainingProgress};
use contract::msgs::visualization::{Marker, MarkerArray};
use contract::msgs::{
    JointState, PointStamped, PoseStamped, RosMessage, StringMsg, TfMessage, TransformStamped,
    Vector3Stamped,
};
use contract::topics;
use ingest::listing::TrackSummary;
use ingest::pipeline::Settings;
use ingest::recording::{NaturalSegmentation, Recording, Track, TrackSample};
use ingest::sources::{self, ros1, SourceError, SourceOptions};
use nalgebra::Vector3;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

thread_local! {
    static SCRATCH: RefCell<Option<tempfile::TempDir>> = const { RefCell::new(None) };
}

/// Writes `data` to a scratch file named `input.<ext>` and passes its path to `f`.
fn with_file<T>(ext: &str, data: &[u8], f: impl FnOnce(&Path) -> T) -> T {
    let path: PathBuf = SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        let dir = s.get_or_insert_with(|| {
            let shm = Path::new("/dev/shm");
            let builder = tempfile::Builder::new()
                .prefix("cdsp-fuzz.")
                .tempdir_in(shm);
            builder
                .or_else(|_| tempfile::tempdir())
                .expect("a scratch directory")
        });
        dir.path().join(format!("input.{ext}"))
    });
    std::fs::write(&path, data).expect("the scratch file is writable");
    let out = f(&path);
    // Readers must not hold on to (or have replaced) their input.
    let _ = std::fs::remove_file(&path);
    out
}

/// A ROS 1 bag read like `cdsp-ingest` reads it (`/tf`, every message decoded), and like `--list` does.
pub fn ros1_bag(data: &[u8]) {
    with_file("bag", data, |p| {
        let options = SourceOptions::default();
        summaries_agree(ros1::open(p, &options), ros1::open(p, &options));
    });
}

/// A bag read with every sample and read into summaries (`--list`) must give the same tracks, or the
/// same error.
fn summaries_agree(
    full: Result<Recording, SourceError>,
    summarised: Result<Recording<TrackSummary>, SourceError>,
) {
    match (full, summarised) {
        (Ok(full), Ok(summarised)) => assert_eq!(full.into_store::<TrackSummary>(), summarised),
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("the two readings disagree: {:?} vs {:?}", a.err(), b.err()),
    }
}

/// The ROS 1 message decoders; the first byte picks the type.
pub fn ros1_messages(data: &[u8]) {
    let Some((&which, msg)) = data.split_first() else {
        return;
    };
    match which % 4 {
        0 => {
            let _ = ros1::wire::for_each_transform(msg, |_| {});
        }
        1 => {
            let _ = ros1::wire::point_stamped(msg);
        }
        2 => {
            let _ = ros1::wire::pose_stamped(msg);
        }
        _ => {
            let _ = ros1::wire::transform_stamped(msg);
        }
    }
}

/// Decodes as `M`; what decodes must re-encode to bytes that decode to the same encoding again.
fn cdr_round_trip<M: RosMessage>(data: &[u8]) {
    if let Ok(m) = M::from_cdr(data) {
        let once = m.to_cdr();
        let again = M::from_cdr(&once)
            .unwrap_or_else(|e| panic!("{}: own encoding does not decode: {e}", M::TYPE_NAME));
        assert_eq!(
            again.to_cdr(),
            once,
            "{}: encoding is not stable",
            M::TYPE_NAME
        );
    }
}

/// Every CDR message type of the contract; the first byte picks the type.
pub fn cdr_messages(data: &[u8]) {
    let Some((&which, msg)) = data.split_first() else {
        return;
    };
    match which % 11 {
        0 => cdr_round_trip::<PointStamped>(msg),
        1 => cdr_round_trip::<Vector3Stamped>(msg),
        2 => cdr_round_trip::<PoseStamped>(msg),
        3 => cdr_round_trip::<TransformStamped>(msg),
        4 => cdr_round_trip::<TfMessage>(msg),
        5 => cdr_round_trip::<JointState>(msg),
        6 => cdr_round_trip::<StringMsg>(msg),
        7 => cdr_round_trip::<Marker>(msg),
        8 => cdr_round_trip::<MarkerArray>(msg),
        9 => cdr_round_trip::<TrainingProgress>(msg),
        _ => cdr_round_trip::<ReplayEvent>(msg),
    }
}

/// A rosbag2 MCAP storage file (`/tf`), with every sample and into summaries.
pub fn rosbag2_mcap(data: &[u8]) {
    with_file("mcap", data, |p| {
        let options = SourceOptions::default();
        let full = sources::rosbag2::open_mcap(p, &options);
        summaries_agree(full, sources::rosbag2::open_mcap(p, &options));
    });
}

/// A whole rosbag2 sqlite3 storage file (`/tf`): damaged pages, schemas and rows; with every sample and
/// into summaries.
pub fn rosbag2_sqlite_file(data: &[u8]) {
    with_file("db3", data, |p| {
        let options = SourceOptions::default();
        let full = sources::rosbag2::open_sqlite(p, &options);
        summaries_agree(full, sources::rosbag2::open_sqlite(p, &options));
    });
}

/// The message types the rows of [`rosbag2_sqlite_rows`] can claim, with the topic they are read from.
const ROW_TYPES: [(&str, &str); 4] = [
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/hand", "geometry_msgs/msg/PointStamped"),
    ("/hand", "geometry_msgs/msg/PoseStamped"),
    ("/hand", "geometry_msgs/msg/TransformStamped"),
];

/// A well-formed rosbag2 sqlite3 file whose message rows are fuzzed: the row decoder (CDR by topic
/// type, timestamps) without sqlite's page format in the way. Input: a type byte, then rows of
/// `[timestamp selector u8][length u16 LE][data]`.
pub fn rosbag2_sqlite_rows(data: &[u8]) {
    let Some((&which, mut rest)) = data.split_first() else {
        return;
    };
    let (topic, type_name) = ROW_TYPES[which as usize % ROW_TYPES.len()];
    let mut rows: Vec<(i64, &[u8])> = Vec::new();
    while rest.len() >= 3 {
        let ts_sel = rest[0];
        let len = (u16::from_le_bytes([rest[1], rest[2]]) as usize).min(rest.len() - 3);
        let body = &rest[3..3 + len];
        rest = &rest[3 + len..];
        let k = rows.len() as i64;
        // 255: a negative timestamp; 254: the largest; else 30 Hz with jitter.
        let timestamp = match ts_sel {
            255 => -1 - k,
            254 => i64::MAX,
            j => k * 33_333_333 + j as i64 * 1000,
        };
        rows.push((timestamp, body));
    }
    let dir = tempfile::tempdir().expect("a scratch directory");
    let path = dir.path().join("rows.db3");
    {
        let db = rusqlite::Connection::open(&path).expect("sqlite opens");
        db.execute_batch(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
             serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
             timestamp INTEGER NOT NULL, data BLOB NOT NULL);",
        )
        .expect("schema");
        db.execute(
            "INSERT INTO topics VALUES (1, ?1, ?2, 'cdr', '')",
            (topic, type_name),
        )
        .expect("topic row");
        let mut insert = db
            .prepare("INSERT INTO messages(topic_id, timestamp, data) VALUES (1, ?1, ?2)")
            .expect("insert");
        for (timestamp, body) in rows {
            insert.execute((timestamp, body)).expect("message row");
        }
    }
    let options = SourceOptions {
        topic: Some(topic.to_string()),
        ..SourceOptions::default()
    };
    let _ = sources::rosbag2::open_sqlite::<Vec<TrackSample>>(&path, &options);
}

/// A Kinect for Windows v2 CSV export.
pub fn kinect_csv(data: &[u8]) {
    let _ = with_file("csv", data, sources::kinect_csv::read);
}

/// An Azure Kinect body-tracking JSON export.
pub fn azure_json(data: &[u8]) {
    let _ = with_file("json", data, sources::azure_json::read);
}

/// An NTU RGB+D `.skeleton` export.
pub fn ntu_skeleton(data: &[u8]) {
    let _ = with_file("skeleton", data, sources::ntu_skeleton::read);
}

/// The MATLAB level-5 MAT-file parser alone.
pub fn matfile(data: &[u8]) {
    if let Ok(arrays) = sources::matfile::parse(data) {
        for a in &arrays {
            let _ = a.describe();
            let _ = a.numel();
        }
    }
}

/// A LASA data set file: MAT-file parsing plus the `demos{1,k}.pos/.t` layout checks.
pub fn lasa_mat(data: &[u8]) {
    let _ = with_file("mat", data, sources::lasa_mat::read);
}

/// Joint names the [`pipeline`] target's tracks use: two people's right hands and a left hand.
const PIPELINE_TRACKS: [(&str, Option<&str>); 3] = [
    ("right_hand", Some("1")),
    ("right_hand", Some("2")),
    ("left_hand", Some("1")),
];

/// The ingest pipeline (selection, tracking gaps, smoothing, segmentation, differentiation, goal) on a
/// fuzzed [`Recording`]. Input: a settings byte (bit 0: 3-D, bit 1: one demonstration per episode,
/// bit 2: keep all motions, bits 3–4: number of tracks − 1), then samples of 15 bytes each
/// (flags u8: bit 0 untracked, bit 1 time steps back; time step u16 LE in 0.1 ms; x, y, z as f32 LE),
/// dealt to the tracks in turn.
pub fn pipeline(data: &[u8]) {
    let Some((&settings_byte, rest)) = data.split_first() else {
        return;
    };
    let dim = if settings_byte & 1 == 1 { 3 } else { 2 };
    let per_episode = settings_byte & 2 != 0;
    let n_tracks = (((settings_byte >> 3) & 3) as usize).min(2) + 1;
    let mut tracks: Vec<Track> = PIPELINE_TRACKS[..n_tracks]
        .iter()
        .enumerate()
        .map(|(i, (joint, user))| Track {
            joint: joint.to_string(),
            user: user.map(str::to_string),
            frame_id: "fuzz".into(),
            episode: if per_episode { i } else { 0 },
            samples: Vec::new(),
        })
        .collect();
    let mut stamp: u64 = 1_000_000_000;
    for (i, s) in rest.chunks_exact(15).enumerate() {
        let flags = s[0];
        let step = u16::from_le_bytes([s[1], s[2]]) as u64 * 100_000;
        stamp = if flags & 2 != 0 {
            stamp.saturating_sub(step)
        } else {
            stamp.saturating_add(step)
        };
        let c = |k: usize| {
            f32::from_le_bytes(s[3 + 4 * k..7 + 4 * k].try_into().expect("4 bytes")) as f64
        };
        let z = if dim == 3 { c(2) } else { 0.0 };
        let position = (flags & 1 == 0).then(|| Vector3::new(c(0), c(1), z));
        tracks[i % n_tracks].samples.push(TrackSample {
            stamp_ns: stamp,
            position,
        });
    }
    let recording = Recording {
        // Any format: the pipeline does not look at it.
        format: ingest::Format::Ros1Bag,
        dim,
        tracks,
        segmentation: if per_episode {
            NaturalSegmentation::OnePerEpisode
        } else {
            NaturalSegmentation::Continuous
        },
        topics: BTreeMap::new(),
        bones: Vec::new(),
    };
    let mut settings = Settings::defaults_for(dim);
    settings.keep_all = settings_byte & 4 != 0;
    if let Ok(outcome) = ingest::run_pipeline(&recording, &settings) {
        for d in &outcome.demos {
            assert_eq!(
                d.positions.len(),
                d.velocities.len(),
                "a demonstration's velocities do not match its positions"
            );
            assert_eq!(
                d.positions.len(),
                d.stamps_ns.len(),
                "a demonstration's stamps do not match its positions"
            );
        }
    }
}

/// A `demos.mcap` read like `cdsp-learn` reads its input.
pub fn demos_mcap(data: &[u8]) {
    let _ = with_file("mcap", data, formats::read_demonstrations);
}

/// The model attachment (`cdsp-model.json`) of a `model.mcap`: deserialization, the consistency
/// checks, then what `cdsp-replay` does with a model it accepted (verify the certificate, evaluate the
/// field and its Jacobian near and far from the goal).
pub fn model_json(data: &[u8]) {
    let mut w = contract::Ros2McapWriter::new(Cursor::new(Vec::new())).expect("in-memory MCAP");
    w.attach(topics::MODEL_ATTACHMENT, "application/json", data)
        .expect("attachment");
    let file = w.finish().expect("in-memory MCAP").into_inner();
    let Ok(model) = with_file("mcap", &file, learn::Model::load) else {
        return;
    };
    let _ = model.verify();
    let n = model.dim();
    let goal = model.goal().to_vec();
    let mut v = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    for scale in [0.0, 1e-3, 1.0, 1e6] {
        let x: Vec<f64> = goal
            .iter()
            .enumerate()
            .map(|(i, g)| g + scale * (i as f64 + 1.0))
            .collect();
        model.velocity(&x, &goal, &mut v);
        model.jacobian(&x, &goal, &mut jac);
    }
}

/// An obstacle scene file (`--obstacles`), then the clearance of a few points from its obstacles.
pub fn scene_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scene) = replay::obstacles::Scene::parse(text, Path::new("scene.toml")) {
        for x in [[0.0, 0.0, 0.0], [1.0, -1.0, 0.5], [1e9, 0.0, -1e9]] {
            let _ = replay::obstacles::clearance(&scene.obstacles, &x);
            let _ = scene.containing(&x);
        }
    }
}

/// A task file (`--task`), for a 2-D and for a 3-D model.
pub fn task_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for dim in [2, 3] {
        let _ = replay::task::Task::parse(text, Path::new("task.toml"), dim);
    }
}
