//! Refusing a rollout whose samples cannot fit in memory before it starts (`Model.rollout(x, 0.01, 10**12)`
//! would otherwise grow until the machine runs out, since with `tol = 0` it runs every step).
//!
//! What is available is read from Linux's `/proc` (no system call): `MemAvailable`, and the headroom below
//! the process's address-space and data-size limits (`ulimit -v`, `ulimit -d`, or Python's
//! `resource.setrlimit`). Where none of these can be read, nothing is checked.

use pyo3::exceptions::PyMemoryError;
use pyo3::PyResult;

/// Bytes a rollout holds per sample at its peak, conservatively: the integrator's time and padded state (a
/// growing vector may hold twice its length), then the returned times, stamps and `n` coordinates.
fn bytes_per_sample(n: usize) -> u64 {
    let integrated = (8 + 8 * model::field::MAX_DIM) as u64;
    2 * integrated + 16 + 8 * n as u64
}

/// A MemoryError if `steps + 1` samples of an `n`-D rollout need more memory than is available.
pub fn check_rollout(steps: usize, n: usize) -> PyResult<()> {
    let need = (steps as u64)
        .saturating_add(1)
        .saturating_mul(bytes_per_sample(n));
    match available_bytes() {
        Some(available) if need > available => Err(PyMemoryError::new_err(format!(
            "a rollout of {steps} steps needs about {} for its samples, more than the {} available: use fewer \
             steps, or a tolerance (tol > 0) that ends it at the goal",
            human(need),
            human(available)
        ))),
        _ => Ok(()),
    }
}

/// The least of the memory the system has available and the headroom below this process's limits.
fn available_bytes() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let status = std::fs::read_to_string("/proc/self/status").ok();
    let limits = std::fs::read_to_string("/proc/self/limits").ok();
    let kib = |text: &Option<String>, key: &str| -> Option<u64> {
        let line = text.as_deref()?.lines().find(|l| l.starts_with(key))?;
        Some(
            line[key.len()..]
                .split_whitespace()
                .next()?
                .parse::<u64>()
                .ok()?
                * 1024,
        )
    };
    let limit = |key: &str| -> Option<u64> {
        let line = limits.as_deref()?.lines().find(|l| l.starts_with(key))?;
        line[key.len()..].split_whitespace().next()?.parse().ok()
    };
    let headroom =
        |max: Option<u64>, used: Option<u64>| Some(max?.saturating_sub(used.unwrap_or(0)));
    [
        kib(&meminfo, "MemAvailable:"),
        headroom(limit("Max address space"), kib(&status, "VmSize:")),
        headroom(limit("Max data size"), kib(&status, "VmData:")),
    ]
    .into_iter()
    .flatten()
    .min()
}

fn human(bytes: u64) -> String {
    let gb = bytes as f64 / 1e9;
    if gb >= 1.0 {
        format!("{gb:.3} GB")
    } else {
        format!("{:.1} MB", bytes as f64 / 1e6)
    }
}
