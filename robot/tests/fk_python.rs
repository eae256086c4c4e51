//! The Rust FK against an independent numpy implementation of the DH table (`tests/py/fk_check.py`), through the
//! same JSON interface the MCAP JointState check will use.

mod common;

use common::*;
use robot::baxter::{self, Side};
use serde_json::{json, Value};
use std::process::Command;

/// Joint states for both arms (names in a scrambled order, as a JointState may carry them) and the tip positions
/// the Rust chains compute for them.
fn samples(tip: &str, n: usize) -> Value {
    let urdf = baxter::bundled_urdf();
    let chain = |side: Side| match tip {
        "hand" => baxter::hand_chain(&urdf, side).unwrap(),
        _ => baxter::arm_chain(&urdf, side).unwrap(),
    };
    let (left, right) = (chain(Side::Left), chain(Side::Right));
    let ql = random_configs(&left, n, 77);
    let qr = random_configs(&right, n, 78);
    let samples: Vec<Value> = ql
        .iter()
        .zip(&qr)
        .enumerate()
        .map(|(k, (a, b))| {
            let mut named: Vec<(String, f64)> = Side::Right
                .joint_names()
                .into_iter()
                .zip(b.iter().copied())
                .chain(Side::Left.joint_names().into_iter().zip(a.iter().copied()))
                .collect();
            named.rotate_left(k % 14);
            let (name, position): (Vec<String>, Vec<f64>) = named.into_iter().unzip();
            let l = left.tip_pose(a).unwrap().translation.vector;
            let r = right.tip_pose(b).unwrap().translation.vector;
            json!({"name": name, "position": position,
                   "expected": {"left": [l.x, l.y, l.z], "right": [r.x, r.y, r.z]}})
        })
        .collect();
    json!({"tip": tip, "samples": samples})
}

fn script() -> std::path::PathBuf {
    workspace_root().join("robot/tests/py/fk_check.py")
}

#[test]
fn numpy_dh_fk_agrees_with_rust_fk_on_hand_and_gripper() {
    let dir = tempfile::tempdir().unwrap();
    for tip in ["hand", "gripper"] {
        let file = dir.path().join(format!("{tip}.json"));
        std::fs::write(&file, serde_json::to_string(&samples(tip, 500)).unwrap()).unwrap();
        let out = testkit::run_python(&script(), &[file.to_str().unwrap(), "--tol", "1e-9"]);
        let summary: Value = serde_json::from_str(out.trim()).unwrap();
        println!("{tip}: {summary}");
        assert_eq!(summary["checked"], 1000);
        assert!(summary["max_error"].as_f64().unwrap() < 1e-9);
    }
}

#[test]
fn the_python_check_fails_on_a_wrong_position() {
    let dir = tempfile::tempdir().unwrap();
    let mut data = samples("gripper", 20);
    // One joint off by 1 mrad: the tip moves by about a millimetre, which the check must catch.
    let q = &mut data["samples"][7]["position"][3];
    *q = json!(q.as_f64().unwrap() + 1e-3);
    let file = dir.path().join("bad.json");
    std::fs::write(&file, serde_json::to_string(&data).unwrap()).unwrap();
    let out = testkit::output(
        Command::new(testkit::python())
            .arg(script())
            .arg(&file)
            .args(["--tol", "1e-6"]),
    );
    assert!(
        !out.status.success(),
        "the check passed a perturbed joint state: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(summary["max_error"].as_f64().unwrap() > 1e-5);
}
