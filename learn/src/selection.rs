//! `--model auto`: which flow the data supports, chosen on held-out demonstrations.
//!
//! Two candidates ([`FlowSettings::detailed`] and [`FlowSettings::smooth`]) are fitted on the
//! demonstrations without every third one (indices 2, 5, 8, …) with a single start each, and scored by
//! the mean DTW distance (Euclidean point cost, per held-out sample) between each held-out demonstration
//! and the rollout from its start. A candidate whose rollouts, integrated by RK4 at the demonstrations'
//! own sampling period, leave the finite numbers or end far from the goal is scored +∞: its field is too
//! steep for the rate the data comes at. The detailed candidate is kept unless the smooth one scores more
//! than [`MARGIN`] better (two held-out demonstrations of seven are a noisy judge, and the detailed flow is
//! the more faithful one on the demonstrations themselves); the choice is refitted on every
//! demonstration. With fewer than three demonstrations nothing can be held out, and the smooth candidate is
//! used (with so little data the safer choice).

use crate::cancel::Cancel;
use crate::flow_fit::{closed_form_rollout, fit_flow, FlowFit, FlowSettings};
use crate::metrics::dtw_distance;
use crate::training::Trajectory;
use model::field::VectorField;
use model::integrate::fixed_steps;
pub use model::settings::{CandidateScore, FlowCandidate, Selection};

/// Fewer demonstrations than this leave none to hold out.
pub const MIN_DEMOS_TO_CHOOSE: usize = 3;

/// The smooth candidate replaces the detailed one only if its held-out score is lower by more than this
/// fraction.
pub const MARGIN: f64 = 0.1;

/// From this dimension on (joint space), `--model auto` fits one flow without a held-out choice: each fit
/// costs about n² times a planar one (the latent matrix's n² parameters, n − 1 profiles per layer), and the
/// choice would take two more.
pub const MIN_DIM_WITHOUT_CHOICE: usize = 4;

/// The flow `--model auto` fits for n ≥ [`MIN_DIM_WITHOUT_CHOICE`]: the detailed flow (8 layers of 16
/// pieces) from one start, its Gauss–Newton matrices on 250 samples, with a smaller shear penalty
/// ([`FlowCandidate::JointSpace`]). (8 pieces fit faster but follow the LASA-made joint paths about half as
/// closely.) Its fit time and accuracy are measured by `corpus/benches/joint.rs`.
pub fn joint_space_settings(n: usize) -> FlowSettings {
    FlowCandidate::JointSpace.settings(n)
}

/// The candidates for n-D data, most detailed first.
pub fn candidates(n: usize) -> Vec<(FlowCandidate, FlowSettings)> {
    [FlowCandidate::Detailed, FlowCandidate::Smooth]
        .into_iter()
        .map(|c| (c, c.settings(n)))
        .collect()
}

/// Chooses the flow settings for `paths` (scaled coordinates, scale `scale` to report world units); a
/// cancelled choice is meaningless, and [`crate::fit()`] discards it.
pub fn choose(
    paths: &[Trajectory],
    n: usize,
    scale: f64,
    cancel: &Cancel,
) -> (FlowSettings, Selection) {
    if n >= MIN_DIM_WITHOUT_CHOICE {
        let settings = joint_space_settings(n);
        let selection = Selection {
            held_out: Vec::new(),
            candidates: vec![CandidateScore {
                name: FlowCandidate::JointSpace,
                settings: settings.clone(),
                held_out_dtwd: None,
            }],
            chosen: FlowCandidate::JointSpace,
        };
        return (settings, selection);
    }
    let all = candidates(n);
    if paths.len() < MIN_DEMOS_TO_CHOOSE {
        let (name, settings) = all[1].clone();
        let selection = Selection {
            held_out: Vec::new(),
            candidates: vec![CandidateScore {
                name,
                settings: settings.clone(),
                held_out_dtwd: None,
            }],
            chosen: name,
        };
        return (settings, selection);
    }
    let held_out: Vec<usize> = (0..paths.len()).filter(|i| i % 3 == 2).collect();
    let train: Vec<Trajectory> = (0..paths.len())
        .filter(|i| i % 3 != 2)
        .map(|i| paths[i].clone())
        .collect();
    let scores: Vec<CandidateScore> = all
        .iter()
        .map(|(name, settings)| {
            let quick = FlowSettings {
                starts: 1,
                ..settings.clone()
            };
            let fitted = fit_flow(&train, n, &quick, cancel, &mut |_| {});
            let steady = train.iter().all(|p| replays_at_data_rate(&fitted, p, n));
            let score = steady.then(|| {
                held_out
                    .iter()
                    .map(|&i| held_out_distance(&fitted, &paths[i], n))
                    .sum::<f64>()
                    / held_out.len() as f64
                    * scale
            });
            CandidateScore {
                name: *name,
                settings: settings.clone(),
                held_out_dtwd: score.filter(|s| s.is_finite()),
            }
        })
        .collect();
    // Detailed (0) unless smooth (1) is better by the margin; smooth also when the detailed one failed.
    let chosen = match (scores[0].held_out_dtwd, scores[1].held_out_dtwd) {
        (Some(detailed), Some(smooth)) if smooth < (1.0 - MARGIN) * detailed => 1,
        (Some(_), _) => 0,
        (None, _) => 1,
    };
    let selection = Selection {
        held_out,
        chosen: scores[chosen].name,
        candidates: scores,
    };
    (all[chosen].1.clone(), selection)
}

fn rows(path: &Trajectory, n: usize) -> Vec<Vec<f64>> {
    path.z.chunks_exact(n).map(<[f64]>::to_vec).collect()
}

/// DTW distance (per sample) between a demonstration and the rollout from its start, scaled units.
fn held_out_distance(fitted: &FlowFit, path: &Trajectory, n: usize) -> f64 {
    let rollout = closed_form_rollout(&fitted.flow, &fitted.latent, &path.z[..n], &path.times);
    let rollout: Vec<Vec<f64>> = rollout.iter().map(|p| p[..n].to_vec()).collect();
    dtw_distance(&rows(path, n), &rollout)
}

/// Whether RK4 at the demonstration's mean sampling period from its start stays finite and ends within
/// 5 % (of the scale) of where the exact rollout ends.
fn replays_at_data_rate(fitted: &FlowFit, path: &Trajectory, n: usize) -> bool {
    let steps = path.len().saturating_sub(1);
    if steps == 0 {
        return true;
    }
    let dt = path.duration() / steps as f64;
    let states = fixed_steps(&Candidate { fitted, n }, &path.z[..n], dt, steps);
    let Some(end) = states.last().filter(|_| states.len() == steps + 1) else {
        return false;
    };
    let exact = closed_form_rollout(
        &fitted.flow,
        &fitted.latent,
        &path.z[..n],
        &[path.duration()],
    );
    let gap: f64 = (0..n).map(|c| (end[c] - exact[0][c]).powi(2)).sum();
    gap.sqrt() <= 0.05
}

/// A candidate's field in scaled coordinates, as the integrator takes it.
struct Candidate<'a> {
    fitted: &'a FlowFit,
    n: usize,
}

impl VectorField for Candidate<'_> {
    fn dim(&self) -> usize {
        self.n
    }
    fn eval(&self, z: &[f64], out: &mut [f64]) {
        self.fitted.flow.field(&self.fitted.latent, z, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_space_fits_one_flow_without_a_choice() {
        let (settings, selection) = choose(&[], 7, 1.0, Cancel::never());
        assert_eq!(settings, joint_space_settings(7));
        assert!(selection.held_out.is_empty());
        assert_eq!(selection.candidates.len(), 1);
    }
}
