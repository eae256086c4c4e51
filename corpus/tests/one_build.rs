//! The README's two commands share one build. `scripts/run_sample.sh` builds the three tools and
//! `scripts/test.sh` builds every test of the workspace; cargo reuses a compiled dependency only when it
//! has the same features in both. A dev-dependency that turns on one more feature of a crate the tools
//! use (criterion turned on `serde/alloc`) recompiles everything above that crate, most of the
//! Rerun/Arrow stack, a second time. This test compares the feature sets cargo resolves for the two
//! commands, so such a dependency fails here instead of costing every fresh clone ten minutes.

use std::collections::{BTreeMap, BTreeSet};

/// The packages `scripts/run_sample.sh` builds (and `testkit::build_tools` for the cross-tool tests).
const TOOLS: [&str; 4] = [
    "cdsp-ingest",
    "cdsp-learn",
    "cdsp-replay",
    "cdsp-rerun-importer",
];

/// `package version (source)` -> every feature set cargo resolves for it (a crate used both as a build
/// or proc-macro dependency and as a normal one can have two).
fn resolved(args: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let out = testkit::output(
        testkit::cargo()
            .current_dir(testkit::workspace_root())
            .args(["tree", "--locked", "--prefix", "none", "-f", "{p}|{f}"])
            .args(args),
    );
    assert!(
        out.status.success(),
        "cargo tree {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut map: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let line = line.trim_end_matches(" (*)");
        if let Some((package, features)) = line.split_once('|') {
            map.entry(package.to_string())
                .or_default()
                .insert(features.to_string());
        }
    }
    map
}

#[test]
fn the_tools_and_the_tests_resolve_the_same_features() {
    let script = std::fs::read_to_string(testkit::workspace_root().join("scripts/run_sample.sh"))
        .expect("scripts/run_sample.sh");
    let build = format!("cargo build --locked -p {}", TOOLS.join(" -p "));
    assert!(
        script.contains(&build),
        "scripts/run_sample.sh no longer runs `{build}`: update TOOLS here"
    );

    let mut tools_args = vec!["-e", "normal,build"];
    for t in TOOLS {
        tools_args.extend(["-p", t]);
    }
    let tools = resolved(&tools_args);
    let tests = resolved(&["--workspace", "-e", "normal,build,dev"]);
    assert!(tools.len() > 100, "too few packages: {}", tools.len());
    let differing: Vec<String> = tools
        .iter()
        .filter(|(package, features)| tests.get(*package) != Some(features))
        .map(|(package, features)| {
            format!(
                "{package}\n    tools: {features:?}\n    tests: {:?}",
                tests.get(package)
            )
        })
        .collect();
    assert!(
        differing.is_empty(),
        "{} packages get other features in `cargo test --workspace` than in the tools' build, so the test \
         run compiles them (and everything above them) again; enable the extra features in the workspace's \
         dependency declaration:\n{}",
        differing.len(),
        differing.join("\n")
    );
}

/// The libraries whose dependencies the test profile optimises (Cargo.toml, "The test profile"): what a
/// program that fits, runs or reads models links, without the `viewer` feature (learn with its `sdp` solver).
const LIBRARIES: [&str; 7] = [
    "cdsp-contract",
    "cdsp-formats",
    "cdsp-model",
    "cdsp-ingest",
    "cdsp-learn",
    "cdsp-replay",
    "cdsp-robot",
];

#[test]
fn the_test_profile_optimises_exactly_the_libraries_dependencies() {
    // Without `viewer`, but with learn's SDP solver, which the tests of the paper's network run.
    let mut args = vec![
        "--no-default-features",
        "--features",
        "cdsp-learn/sdp",
        "-e",
        "normal,no-proc-macro",
    ];
    for l in LIBRARIES {
        args.extend(["-p", l]);
    }
    let needed: BTreeSet<String> = resolved(&args)
        .into_keys()
        .filter(|p| !p.contains("(/"))
        .map(|p| p.split(' ').next().unwrap().to_string())
        .collect();
    assert!(
        needed.contains("nalgebra") && needed.contains("zstd-sys"),
        "{needed:?}"
    );
    let manifest: toml::Table =
        std::fs::read_to_string(testkit::workspace_root().join("Cargo.toml"))
            .unwrap()
            .parse()
            .unwrap();
    let packages = &manifest["profile"]["dev"]["package"];
    assert_eq!(
        packages["*"]["opt-level"].as_integer(),
        Some(0),
        "the viewer stack is not optimised"
    );
    let optimised: BTreeSet<String> = packages
        .as_table()
        .unwrap()
        .iter()
        .filter(|(name, p)| *name != "*" && p["opt-level"].as_integer() == Some(2))
        .map(|(name, _)| name.clone())
        .collect();
    let missing: Vec<_> = needed.difference(&optimised).collect();
    let extra: Vec<_> = optimised.difference(&needed).collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "[profile.dev.package] must list exactly the dependencies of {LIBRARIES:?} at opt-level 2: \
         missing {missing:?} (tests would run them unoptimised), not needed {extra:?}"
    );
}
