//! Perturbations (the paper's Experiment 3): after a given step, translate the state by a random
//! vector whose direction is uniform and whose length is uniform in [0, max]. Rollout `k` draws from
//! its own seeded stream, so results do not depend on thread scheduling or on other rollouts.

use model::field::MAX_DIM;
use model::integrate::Kick;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A `--perturb` text that is not `step=N,max=M`; the message says what is wrong.
#[derive(Debug, Error, PartialEq)]
#[error("--perturb {spec:?}: {problem} (expected e.g. step=50,max=1.0)")]
pub struct PerturbError {
    spec: String,
    problem: String,
}

/// One scheduled perturbation: after `step` integration steps, a kick of length up to `max`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerturbSpec {
    /// Integration steps before the kick.
    pub step: usize,
    /// Largest kick length, in the model's units (finite, ≥ 0).
    pub max: f64,
}

impl std::str::FromStr for PerturbSpec {
    type Err = PerturbError;
    fn from_str(s: &str) -> Result<Self, PerturbError> {
        let bad = |problem: String| PerturbError {
            spec: s.into(),
            problem,
        };
        let (mut step, mut max) = (None, None);
        for part in s.split(',') {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("{part:?} is not key=value")))?;
            match key.trim() {
                "step" => {
                    step = Some(
                        value
                            .trim()
                            .parse::<usize>()
                            .map_err(|_| bad(format!("step {value:?} is not a whole number")))?,
                    )
                }
                "max" => {
                    let m: f64 = value
                        .trim()
                        .parse()
                        .map_err(|_| bad(format!("max {value:?} is not a number")))?;
                    if !(m.is_finite() && m >= 0.0) {
                        return Err(bad(format!("max must be a finite number >= 0, got {m}")));
                    }
                    max = Some(m);
                }
                other => {
                    return Err(bad(format!(
                        "unknown key {other:?} (keys are step and max)"
                    )))
                }
            }
        }
        Ok(Self {
            step: step.ok_or_else(|| bad("step is missing".into()))?,
            max: max.ok_or_else(|| bad("max is missing".into()))?,
        })
    }
}

/// The kicks of rollout `k`, in the order of `specs`.
pub fn kicks_for(specs: &[PerturbSpec], dim: usize, seed: u64, k: usize) -> Vec<Kick> {
    if specs.is_empty() {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k as u64);
    specs
        .iter()
        .map(|s| {
            let direction = unit_vector(&mut rng, dim);
            let length = rng.random_range(0.0..=s.max);
            let mut delta = [0.0; MAX_DIM];
            for i in 0..dim {
                delta[i] = length * direction[i];
            }
            Kick {
                after_step: s.step,
                delta,
            }
        })
        .collect()
}

/// A direction uniform on the unit sphere: a point uniform in the ball (by rejection), normalised.
fn unit_vector(rng: &mut ChaCha8Rng, dim: usize) -> [f64; MAX_DIM] {
    loop {
        let mut v = [0.0; MAX_DIM];
        for x in v.iter_mut().take(dim) {
            *x = rng.random_range(-1.0..=1.0);
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 1e-6 && norm <= 1.0 {
            return v.map(|x| x / norm);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_parses_and_rejects_nonsense() {
        assert_eq!(
            "step=50,max=1.0".parse::<PerturbSpec>().unwrap(),
            PerturbSpec { step: 50, max: 1.0 }
        );
        assert!("step=50"
            .parse::<PerturbSpec>()
            .unwrap_err()
            .to_string()
            .contains("max is missing"));
        assert!("step=50,max=-1".parse::<PerturbSpec>().is_err());
        assert!("stp=50,max=1".parse::<PerturbSpec>().is_err());
    }

    #[test]
    fn kicks_are_seeded_per_rollout_and_bounded() {
        let specs = [
            PerturbSpec { step: 50, max: 1.0 },
            PerturbSpec { step: 80, max: 0.5 },
        ];
        assert_eq!(kicks_for(&specs, 3, 7, 4), kicks_for(&specs, 3, 7, 4));
        assert_ne!(kicks_for(&specs, 3, 7, 4), kicks_for(&specs, 3, 7, 5));
        let mut longest: f64 = 0.0;
        for k in 0..2000 {
            let kicks = kicks_for(&specs, 3, 1, k);
            let len = |d: &[f64; MAX_DIM]| d.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!(len(&kicks[0].delta) <= 1.0 + 1e-12 && len(&kicks[1].delta) <= 0.5 + 1e-12);
            longest = longest.max(len(&kicks[0].delta));
        }
        assert!(longest > 0.99, "magnitudes cover [0, max]: {longest}");
        assert_eq!(kicks_for(&specs, 2, 1, 0)[0].delta[2], 0.0);
    }
}
