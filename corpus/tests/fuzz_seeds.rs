//! CI's stand-in for a fuzzing smoke run (cargo-fuzz needs nightly flags): every saved seed and crash
//! input of every fuzz target, in fuzz/corpus-seeds/<target>/, goes through the same entry point the
//! fuzzer calls, together with fixed truncations and byte flips of it. A target fails only by panicking.

use cdsp_corpus::TARGETS;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

fn fuzz_dir() -> PathBuf {
    testkit::workspace_root().join("fuzz")
}

/// Deterministic variants of `data`: prefixes at 8 lengths, and 16 copies with one byte inverted at
/// positions spread over the input (a fixed LCG, so every run checks the same inputs).
fn variants(data: &[u8]) -> Vec<Vec<u8>> {
    let mut out = vec![data.to_vec()];
    for k in 0..8 {
        out.push(data[..data.len() * k / 8].to_vec());
    }
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for _ in 0..16 {
        if data.is_empty() {
            break;
        }
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut v = data.to_vec();
        v[(state >> 33) as usize % data.len()] ^= 0xFF;
        out.push(v);
    }
    out
}

#[test]
fn every_fuzz_target_has_a_wrapper_and_seeds() {
    let mut wrappers: Vec<String> = std::fs::read_dir(fuzz_dir().join("fuzz_targets"))
        .unwrap()
        .map(|e| {
            e.unwrap()
                .path()
                .file_stem()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    wrappers.sort();
    let mut names: Vec<String> = TARGETS.iter().map(|(n, _)| n.to_string()).collect();
    names.sort();
    assert_eq!(
        wrappers, names,
        "fuzz/fuzz_targets/*.rs and cdsp_corpus::TARGETS must list the same targets"
    );
    for (name, _) in TARGETS {
        let seeds = fuzz_dir().join("corpus-seeds").join(name);
        let n = std::fs::read_dir(&seeds).map(|d| d.count()).unwrap_or(0);
        assert!(
            n > 0,
            "{} has no seeds (run fuzz/make_seeds.py)",
            seeds.display()
        );
    }
}

#[test]
fn saved_fuzz_inputs_and_their_variants_do_not_panic() {
    let mut failures = Vec::new();
    let mut runs = 0;
    for (name, target) in TARGETS {
        let mut files: Vec<PathBuf> = std::fs::read_dir(fuzz_dir().join("corpus-seeds").join(name))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for file in files {
            let data = std::fs::read(&file).unwrap();
            for (i, v) in variants(&data).iter().enumerate() {
                runs += 1;
                if catch_unwind(AssertUnwindSafe(|| target(v))).is_err() {
                    failures.push(format!("{name}: {} (variant {i})", file.display()));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {runs} inputs panicked:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
