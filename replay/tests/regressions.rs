//! Inputs found by the bad-input corpus (docs/robustness.md) that once crashed cdsp-replay.

use replay::starts::{StartSpec, MAX_STARTS};

/// `--starts grid:100000x100000x100000` and `--starts random:99999999999` aborted the process with
/// "memory allocation of 24000000000000000 bytes failed"; absurd counts are now refused when parsed.
#[test]
fn absurd_start_counts_are_refused_not_allocated() {
    for spec in [
        "grid:100000x100000x100000",
        "random:99999999999",
        "grid:18446744073709551615x2",
    ] {
        let err = spec.parse::<StartSpec>().unwrap_err().to_string();
        assert!(err.contains(&MAX_STARTS.to_string()), "{spec}: {err}");
    }
    // The limit itself is allowed.
    assert_eq!(
        format!("random:{MAX_STARTS}").parse::<StartSpec>().unwrap(),
        StartSpec::Random { count: MAX_STARTS }
    );
    assert!("grid:100x1000".parse::<StartSpec>().is_ok());
}
