//! scripts/perf_side_by_side.sh is a benchmark (minutes at full size), not a test; its `--smoke` mode runs
//! every step on two 3 MB bags (both layouts) and 20 000 messages, so the script cannot rot unnoticed:
//! generation, the timings, peak memory, the check that both MCAP writers wrote identical messages, and
//! the printed ratios.

use std::process::Command;

#[test]
fn perf_script_smoke_prints_ratios() {
    let bin = testkit::build_tools();
    let work = tempfile::tempdir().unwrap();
    let out = testkit::output(
        Command::new(testkit::workspace_root().join("scripts/perf_side_by_side.sh"))
            .arg("--smoke")
            .arg("--bin-dir")
            .arg(&bin)
            .arg("--work")
            .arg(work.path())
            .env("CDSP_PYTHON", testkit::python()),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "perf_side_by_side.sh --smoke failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("machine: ") && stdout.contains("cores"),
        "{stdout}"
    );
    // Rows end in a ratio like `9.8x`; the reference rows (Python against itself) are exactly 1.0x.
    let ratios: Vec<f64> = stdout
        .lines()
        .filter_map(|l| l.trim_end().strip_suffix('x'))
        .filter_map(|l| l.split_whitespace().last()?.parse().ok())
        .collect();
    assert_eq!(
        ratios.len(),
        8,
        "three rows for each of the two bag layouts and two writing rows:\n{stdout}"
    );
    assert!(ratios.iter().all(|r| r.is_finite() && *r > 0.0), "{stdout}");
    assert_eq!(ratios.iter().filter(|r| **r == 1.0).count(), 3, "{stdout}");
    // The smoke bags hold two reaches (openni layout) and five (grouped layout).
    for kept in ["kept 2 demonstrations", "kept 5 demonstrations"] {
        assert!(stdout.contains(kept), "{kept}:\n{stdout}");
    }
    assert_eq!(stdout.matches("peak memory").count(), 2, "{stdout}");
    assert!(stdout.contains("load average at the end"), "{stdout}");
}
