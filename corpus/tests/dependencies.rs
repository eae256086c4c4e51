//! What each package links, as docs/architecture.md states it: a program that only runs or draws a model links
//! no SDP solver (Clarabel) and no BLAS (OpenBLAS), and only ingest (and the Python package, which ingests) links a
//! bag reader's SQLite; the Python package fits without the solver. A dependency
//! added for one call (the importer once linked cdsp-learn to draw a model) fails here, not in a user's build.

/// The packages `cargo tree -p package` lists (every edge kind, as the plain command shows them), with the
/// package's `features`.
fn tree(package: &str, features: &str) -> Vec<String> {
    let out = testkit::output(
        testkit::cargo()
            .current_dir(testkit::workspace_root())
            .args([
                "tree", "--locked", "--prefix", "none", "-f", "{p}", "-p", package,
            ])
            .args(["--features", features]),
    );
    assert!(
        out.status.success(),
        "cargo tree -p {package}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|line| line.split_whitespace().next().map(str::to_string))
        .collect()
}

fn assert_links_none_of(package: &str, forbidden: &[&str]) {
    assert_with_features_links_none_of(package, "", forbidden);
}

fn assert_with_features_links_none_of(package: &str, features: &str, forbidden: &[&str]) {
    let packages = tree(package, features);
    assert!(
        packages.iter().any(|p| p == "cdsp-model"),
        "{package}: cargo tree lists {packages:?}"
    );
    let found: Vec<&&str> = forbidden
        .iter()
        .filter(|f| packages.iter().any(|p| p == **f))
        .collect();
    assert!(
        found.is_empty(),
        "`cargo tree -p {package}` lists {found:?}"
    );
}

const SOLVER: [&str; 4] = ["cdsp-learn", "clarabel", "openblas-src", "openblas-build"];

#[test]
fn the_importer_draws_models_without_the_solver() {
    assert_links_none_of("cdsp-rerun-importer", &SOLVER);
    assert_links_none_of("cdsp-model-viewer", &SOLVER);
}

#[test]
fn replay_links_neither_the_solver_nor_a_bag_reader() {
    let mut forbidden = SOLVER.to_vec();
    forbidden.extend(["cdsp-ingest", "rusqlite", "libsqlite3-sys"]);
    assert_links_none_of("cdsp-replay", &forbidden);
}

#[test]
fn the_python_wheel_fits_and_ingests_without_the_solver() {
    assert_with_features_links_none_of("cdsp-python", "extension", &SOLVER[1..]);
    let packages = tree("cdsp-python", "extension");
    for wanted in ["cdsp-learn", "cdsp-ingest", "pyo3"] {
        assert!(
            packages.iter().any(|p| p == wanted),
            "{wanted}: {packages:?}"
        );
    }
}

#[test]
fn learn_links_no_bag_reader() {
    assert_links_none_of("cdsp-learn", &["cdsp-ingest", "rusqlite", "libsqlite3-sys"]);
}
