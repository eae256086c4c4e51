//! Training data: the chosen demonstrations, the goal, the scale, and the samples in scaled coordinates
//! `z = (x − goal)/s`, `ż = v/s` (time is not scaled, so rates stay in 1/s).
//!
//! The scale `s` is the largest distance of any used sample from the goal, so the data lies in the unit
//! ball: the same initialisation, trust radii and regularisation work for metres (Kinect) and millimetres
//! (LASA).

use formats::Demonstration;
pub use model::settings::DataOptions;
use thiserror::Error;

/// Fewer samples than this cannot identify even the linear part of a 3-D model with any confidence.
pub const MIN_SAMPLES: usize = 20;

/// Why demonstrations cannot be made into a training set.
#[derive(Debug, Error, PartialEq)]
pub enum DataError {
    /// The file holds no demonstrations, or the `--demos` selection is empty.
    #[error("no demonstrations to learn from")]
    NoDemos,
    /// A selected demonstration index is not in the file.
    #[error(
        "demonstration index {index} does not exist; the file holds demonstrations 0..{count}"
    )]
    BadIndex {
        /// The index asked for.
        index: usize,
        /// How many demonstrations the file holds.
        count: usize,
    },
    /// The selected demonstrations are not all of one dimension.
    #[error("demonstrations mix dimensions {first} and {other}")]
    MixedDims {
        /// The first selected demonstration's dimension.
        first: usize,
        /// The first dimension that differs from it.
        other: usize,
    },
    /// A position or velocity holds NaN or infinity.
    #[error("demonstration {demo} sample {sample} is not finite (NaN or infinity in position or velocity)")]
    NonFinite {
        /// The demonstration's index in the file.
        demo: usize,
        /// The sample's index in it.
        sample: usize,
    },
    /// The selected demonstrations have fewer than [`MIN_SAMPLES`] samples together.
    #[error("only {count} samples in the chosen demonstrations; at least {min} are needed")]
    TooFewSamples {
        /// Samples of the selected demonstrations.
        count: usize,
        /// The least a fit accepts ([`MIN_SAMPLES`]).
        min: usize,
    },
    /// Every velocity of every selected demonstration is exactly zero.
    #[error(
        "every velocity is zero: the demonstrations do not move, so there is no motion to learn"
    )]
    ZeroVelocities,
    /// No goal was given and the end points lie further from their mean than `max_goal_spread` allows.
    #[error("the demonstrations end at points up to {spread:.4} apart from their mean end point (more than {threshold:.4}, i.e. {relative} of the motion size); pass --goal X,Y[,Z] to choose the goal. End points: {ends}")]
    GoalSpread {
        /// The largest distance of an end point from the mean end point (world units).
        spread: f64,
        /// The largest distance allowed: `relative` times the motion size.
        threshold: f64,
        /// The `max_goal_spread` fraction asked for.
        relative: f64,
        /// Every end point with its demonstration's index, as text.
        ends: String,
    },
    /// The given goal's number of coordinates is not the demonstrations' dimension.
    #[error("the goal has {got} coordinates but the demonstrations are {dim}-D")]
    GoalDim {
        /// Coordinates given.
        got: usize,
        /// The demonstrations' dimension.
        dim: usize,
    },
    /// The given goal holds NaN or infinity.
    #[error("the goal is not finite")]
    GoalNonFinite,
    /// Every sample is at the goal, so the scale would be zero.
    #[error("every sample sits at the goal; the motion has no extent to learn")]
    NoExtent,
}

/// Samples in scaled coordinates, flat: sample `j` is `z[j*n..(j+1)*n]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    /// The dimension (2 or 3).
    pub n: usize,
    /// Positions `z = (x − goal)/s`, flat.
    pub z: Vec<f64>,
    /// Velocities `ż = v/s` (1/s), flat like `z`.
    pub v: Vec<f64>,
}

impl Samples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.z.len() / self.n.max(1)
    }
    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.z.is_empty()
    }
    /// mean_j |v_j|², the normaliser of the data term (positive: training sets with no motion are refused).
    pub fn mean_square_speed(&self) -> f64 {
        let sum: f64 = self.v.iter().map(|x| x * x).sum();
        (sum / self.len().max(1) as f64).max(f64::MIN_POSITIVE)
    }
    /// Sample `j`'s scaled position (panics if `j >= len()`).
    pub fn z(&self, j: usize) -> &[f64] {
        &self.z[j * self.n..(j + 1) * self.n]
    }
    /// Sample `j`'s scaled velocity (panics if `j >= len()`).
    pub fn v(&self, j: usize) -> &[f64] {
        &self.v[j * self.n..(j + 1) * self.n]
    }
}

/// One demonstration in scaled coordinates with its sample times: what a rollout from its start must
/// reproduce (the flow model is fitted to these).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Seconds since the demonstration's first sample.
    pub times: Vec<f64>,
    /// Positions `z = (x − goal)/s`, flat (sample `j` is `z[j*n..(j+1)*n]`).
    pub z: Vec<f64>,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }
    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
    /// Time of the last sample, in seconds (0 when empty).
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}

/// The prepared data set.
#[derive(Debug, Clone)]
pub struct TrainingSet {
    /// The demonstrations' dimension (2 or 3).
    pub dim: usize,
    /// The goal the field converges to (world units): the one given, else the mean end point.
    pub goal: Vec<f64>,
    /// Scale s: the largest distance of a used sample from the goal (world units).
    pub scale: f64,
    /// Indices (in the demos file) of the demonstrations used.
    pub used: Vec<usize>,
    /// The demonstrations used, unchanged (they are written into the model file).
    pub demos: Vec<Demonstration>,
    /// Every sample of the used demonstrations.
    pub all: Samples,
    /// The (possibly subsampled) samples the network fit minimises over.
    pub train: Samples,
    /// Every used demonstration as a trajectory (all samples), for the flow fit.
    pub paths: Vec<Trajectory>,
    /// Largest distance of an end point from the mean end point (world units).
    pub goal_spread: f64,
    /// Mean sampling period over the used demonstrations, seconds.
    pub sample_period_s: f64,
}

fn coords(v: &formats::Point, dim: usize) -> [f64; formats::MAX_DIM] {
    let mut out = [0.0; formats::MAX_DIM];
    out[..dim].copy_from_slice(&v.as_slice()[..dim]);
    out
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The demonstrations `opts` selects, checked: one dimension, finite samples, enough of them, some motion.
fn select(
    all_demos: &[Demonstration],
    opts: &DataOptions,
) -> Result<(Vec<usize>, Vec<Demonstration>), DataError> {
    let used: Vec<usize> = match &opts.demos {
        Some(list) => list.clone(),
        None => (0..all_demos.len()).collect(),
    };
    if used.is_empty() || all_demos.is_empty() {
        return Err(DataError::NoDemos);
    }
    let demos = (used.iter())
        .map(|&index| {
            let count = all_demos.len();
            all_demos
                .get(index)
                .cloned()
                .ok_or(DataError::BadIndex { index, count })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let dim = demos[0].dim;
    if let Some(d) = demos.iter().find(|d| d.dim != dim) {
        return Err(DataError::MixedDims {
            first: dim,
            other: d.dim,
        });
    }
    for (k, d) in demos.iter().enumerate() {
        for (j, (p, v)) in d.positions.iter().zip(&d.velocities).enumerate() {
            if !(p.iter().all(|x| x.is_finite()) && v.iter().all(|x| x.is_finite())) {
                return Err(DataError::NonFinite {
                    demo: used[k],
                    sample: j,
                });
            }
        }
    }
    let count: usize = demos.iter().map(|d| d.len()).sum();
    if count < MIN_SAMPLES {
        return Err(DataError::TooFewSamples {
            count,
            min: MIN_SAMPLES,
        });
    }
    if (demos.iter()).all(|d| d.velocities.iter().all(|v| v.iter().all(|&x| x == 0.0))) {
        return Err(DataError::ZeroVelocities);
    }
    Ok((used, demos))
}

/// The goal (given, or the mean end point if the end points agree) and the end points' spread.
fn goal_of(
    demos: &[Demonstration],
    used: &[usize],
    opts: &DataOptions,
) -> Result<(Vec<f64>, f64), DataError> {
    let dim = demos[0].dim;
    let ends: Vec<[f64; formats::MAX_DIM]> = (demos.iter().filter_map(|d| d.end()))
        .map(|e| coords(&e, dim))
        .collect();
    let mut mean_end = [0.0; formats::MAX_DIM];
    for e in &ends {
        for c in 0..dim {
            mean_end[c] += e[c] / ends.len() as f64;
        }
    }
    let spread = (ends.iter())
        .map(|e| dist(&e[..dim], &mean_end[..dim]))
        .fold(0.0, f64::max);
    if let Some(g) = &opts.goal {
        if g.len() != dim {
            return Err(DataError::GoalDim { got: g.len(), dim });
        }
        if !g.iter().all(|x| x.is_finite()) {
            return Err(DataError::GoalNonFinite);
        }
        return Ok((g.clone(), spread));
    }
    let size = (demos.iter().filter_map(|d| d.start()))
        .map(|s| dist(&coords(&s, dim)[..dim], &mean_end[..dim]))
        .fold(0.0, f64::max);
    let threshold = opts.max_goal_spread * size;
    if spread > threshold {
        let ends = (ends.iter().enumerate())
            .map(|(k, e)| format!("#{}: {:?}", used[k], &e[..dim]))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(DataError::GoalSpread {
            spread,
            threshold,
            relative: opts.max_goal_spread,
            ends,
        });
    }
    Ok((mean_end[..dim].to_vec(), spread))
}

/// Every sample in scaled coordinates `z = (x − goal)/scale`, the strided training subset (ends kept) and
/// each demonstration's path.
fn scaled(
    demos: &[Demonstration],
    goal: &[f64],
    scale: f64,
    max_train: usize,
) -> (Samples, Samples, Vec<Trajectory>) {
    let dim = goal.len();
    let count: usize = demos.iter().map(|d| d.len()).sum();
    let stride = count.div_ceil(max_train.max(1)).max(1);
    let mut all = Samples {
        n: dim,
        z: Vec::with_capacity(count * dim),
        v: Vec::with_capacity(count * dim),
    };
    let mut train = Samples {
        n: dim,
        z: Vec::new(),
        v: Vec::new(),
    };
    let mut paths = Vec::with_capacity(demos.len());
    for d in demos {
        let mut path = Trajectory {
            times: d.times_s(),
            z: Vec::with_capacity(d.len() * dim),
        };
        for (j, (p, v)) in d.positions.iter().zip(&d.velocities).enumerate() {
            let (p, v) = (coords(p, dim), coords(v, dim));
            let z: Vec<f64> = (0..dim).map(|c| (p[c] - goal[c]) / scale).collect();
            let zv: Vec<f64> = (0..dim).map(|c| v[c] / scale).collect();
            if j % stride == 0 || j + 1 == d.len() {
                train.z.extend_from_slice(&z);
                train.v.extend_from_slice(&zv);
            }
            all.z.extend_from_slice(&z);
            all.v.extend_from_slice(&zv);
            path.z.extend_from_slice(&z);
        }
        paths.push(path);
    }
    (all, train, paths)
}

/// Checks the demonstrations and builds the training set.
pub fn prepare(all_demos: &[Demonstration], opts: &DataOptions) -> Result<TrainingSet, DataError> {
    let (used, demos) = select(all_demos, opts)?;
    let dim = demos[0].dim;
    let (goal, goal_spread) = goal_of(&demos, &used, opts)?;
    let scale = (demos.iter().flat_map(|d| d.positions.iter()))
        .map(|p| dist(&coords(p, dim)[..dim], &goal))
        .fold(0.0, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(DataError::NoExtent);
    }
    let (all, train, paths) = scaled(&demos, &goal, scale, opts.max_train_samples);
    let periods: Vec<f64> = (demos.iter().map(|d| d.mean_period_s()))
        .filter(|p| *p > 0.0)
        .collect();
    let sample_period_s = if periods.is_empty() {
        0.0
    } else {
        periods.iter().sum::<f64>() / periods.len() as f64
    };
    Ok(TrainingSet {
        dim,
        goal,
        scale,
        used,
        demos,
        all,
        train,
        paths,
        goal_spread,
        sample_period_s,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A straight reach from `start` to `end` with a smooth speed profile, 30 Hz.
    pub(crate) fn reach(start: [f64; 3], end: [f64; 3], samples: usize) -> Demonstration {
        let dt = 1.0 / 30.0;
        let total = dt * (samples - 1) as f64;
        let (s, e) = (formats::point::padded(&start), formats::point::padded(&end));
        let mut positions = Vec::new();
        let mut velocities = Vec::new();
        for j in 0..samples {
            let tau = j as f64 / (samples - 1) as f64;
            let shape = 10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5);
            let rate = (30.0 * tau.powi(2) - 60.0 * tau.powi(3) + 30.0 * tau.powi(4)) / total;
            positions.push(s + (e - s) * shape);
            velocities.push((e - s) * rate);
        }
        Demonstration {
            frame_id: "world".into(),
            dim: 3,
            stamps_ns: (0..samples as u64).map(|j| j * 33_333_333).collect(),
            positions,
            velocities,
        }
    }

    /// Reaches from `count` starts to the origin with a sideways arc, like the paper's Experiment 2 (for the
    /// network's tests).
    #[cfg(feature = "sdp")]
    pub(crate) fn curved_reaches(count: usize, samples: usize) -> Vec<Demonstration> {
        (0..count)
            .map(|k| {
                let angle = 0.4 * k as f64;
                let start = [0.5 * angle.cos(), 0.5 * angle.sin(), 0.2 + 0.05 * k as f64];
                let mut d = reach(start, [0.0; 3], samples);
                let total = d.duration_s();
                for (j, (p, v)) in d
                    .positions
                    .iter_mut()
                    .zip(d.velocities.iter_mut())
                    .enumerate()
                {
                    let tau = j as f64 / (samples - 1) as f64;
                    let bump = (std::f64::consts::PI * tau).sin();
                    let dbump = std::f64::consts::PI * (std::f64::consts::PI * tau).cos() / total;
                    p[2] += 0.15 * bump;
                    v[2] += 0.15 * dbump;
                }
                d
            })
            .collect()
    }

    #[test]
    fn scaled_data_lies_in_the_unit_ball_and_subsampling_keeps_ends() {
        let demos = vec![
            reach([0.5, 0.2, 0.1], [0.0, 0.0, 0.0], 100),
            reach([0.4, -0.3, 0.0], [0.001, 0.0, 0.0], 100),
        ];
        let opts = DataOptions {
            max_train_samples: 50,
            ..Default::default()
        };
        let set = prepare(&demos, &opts).unwrap();
        assert_eq!(set.all.len(), 200);
        assert!(
            set.train.len() <= 52 && set.train.len() >= 50,
            "{}",
            set.train.len()
        );
        let max = (0..set.all.len())
            .map(|j| dist(set.all.z(j), &[0.0; 3]))
            .fold(0.0, f64::max);
        assert!((max - 1.0).abs() < 1e-12);
        assert!((set.goal[0] - 0.0005).abs() < 1e-15);
        assert!((set.sample_period_s - 1.0 / 30.0).abs() < 1e-6);
    }

    #[test]
    fn bad_inputs_are_refused_with_reasons() {
        let good = reach([0.5, 0.2, 0.1], [0.0, 0.0, 0.0], 100);
        let opts = DataOptions::default();
        assert_eq!(
            prepare(&[reach([0.5, 0.0, 0.0], [0.0; 3], 10)], &opts).unwrap_err(),
            DataError::TooFewSamples {
                count: 10,
                min: MIN_SAMPLES
            }
        );
        let mut still = good.clone();
        still
            .velocities
            .iter_mut()
            .for_each(|v| *v = formats::Point::zeros());
        assert_eq!(
            prepare(&[still], &opts).unwrap_err(),
            DataError::ZeroVelocities
        );
        let mut nan = good.clone();
        nan.positions[17][1] = f64::NAN;
        assert_eq!(
            prepare(&[nan], &opts).unwrap_err(),
            DataError::NonFinite {
                demo: 0,
                sample: 17
            }
        );
        let far = reach([0.5, 0.2, 0.1], [0.3, 0.3, 0.0], 100);
        let err = prepare(&[good.clone(), far.clone()], &opts).unwrap_err();
        assert!(matches!(err, DataError::GoalSpread { .. }), "{err}");
        assert!(err.to_string().contains("--goal"), "{err}");
        let with_goal = DataOptions {
            goal: Some(vec![0.1, 0.1, 0.0]),
            ..Default::default()
        };
        assert_eq!(
            prepare(&[good.clone(), far], &with_goal).unwrap().goal,
            vec![0.1, 0.1, 0.0]
        );
        let pick = DataOptions {
            demos: Some(vec![3]),
            ..Default::default()
        };
        assert_eq!(
            prepare(&[good], &pick).unwrap_err(),
            DataError::BadIndex { index: 3, count: 1 }
        );
    }
}
