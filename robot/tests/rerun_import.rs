//! The bundled URDF through Rerun's own URDF importer (rerun-sdk 0.36.3): every visual arrives as a primitive.

use serde_json::Value;

#[test]
fn rerun_imports_every_visual_of_the_bundled_urdf_as_a_primitive() {
    let root = testkit::workspace_root();
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("baxter_urdf.rrd");
    let out = testkit::run_python(
        &root.join("robot/tests/py/rerun_urdf.py"),
        &[
            root.join("robot/urdf/baxter.urdf").to_str().unwrap(),
            rrd.to_str().unwrap(),
        ],
    );
    let summary: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(summary["problems"], Value::Array(vec![]), "{summary}");
    assert_eq!(summary["visuals"], 39);
    assert_eq!(summary["rendered"], 39);
}
