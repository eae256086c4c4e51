//! Where rollouts start: the demonstrations' starts (default), `random:N` in a box around the demos
//! (seeded), `grid:NxN[xN]` over that box, or a CSV file of `x,y[,z]` lines.

use model::field::MAX_DIM;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Starts that cannot be made.
#[derive(Debug, Error)]
pub enum StartsError {
    /// The `--starts` text is none of the known forms (and not an existing file); holds the text.
    #[error(
        "--starts {0:?} is not understood: use demos, random:N, grid:NxN[xN] or a CSV file path"
    )]
    Unknown(String),
    /// A `random:N` or `grid:` spec with a bad count, too many rollouts or the wrong number of axes.
    #[error("--starts {spec:?}: {problem}")]
    BadSpec {
        /// The spec as given.
        spec: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The starts file cannot be opened.
    #[error("cannot read starts file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error opening it.
        source: std::io::Error,
    },
    /// A line of the starts file is not `dim` numbers (or the CSV cannot be read there).
    #[error("starts file {path}, line {line}: {problem}")]
    BadLine {
        /// The file.
        path: PathBuf,
        /// The line (1-based; 0 if the reader did not know it).
        line: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// A start has a NaN or infinite coordinate.
    #[error(
        "start {index} is not finite: {point:?} (NaN or infinite coordinates cannot be integrated)"
    )]
    NotFinite {
        /// Index of the start.
        index: usize,
        /// Its coordinates.
        point: Vec<f64>,
    },
    /// There are no starts (an empty file or list); the text says where.
    #[error("no starts: {0}")]
    Empty(String),
}

/// A list of numbers or a box given as text (`--goal`, `--workspace`, `--start-box`); `what` names the option.
#[derive(Debug, Error)]
pub enum ParseError {
    /// An item between commas is not a number.
    #[error("{what}: {text:?} is not a number")]
    NotANumber {
        /// The option.
        what: String,
        /// The item.
        text: String,
        /// Why it does not parse.
        source: std::num::ParseFloatError,
    },
    /// A number is NaN or infinite.
    #[error("{what}: {value} is not a finite number")]
    NotFinite {
        /// The option.
        what: String,
        /// The number.
        value: f64,
    },
    /// A box has other than `2 × dim` numbers.
    #[error("{what} needs {} numbers for a {dim}-D model (min then max), got {got}", 2 * dim)]
    BoxSize {
        /// The option.
        what: String,
        /// The model's dimension.
        dim: usize,
        /// How many numbers were given.
        got: usize,
    },
    /// A box's max is not above its min on some axis.
    #[error("{what}: every max must exceed its min ({min:?} .. {max:?})")]
    BoxInverted {
        /// The option.
        what: String,
        /// The lower corner given.
        min: Vec<f64>,
        /// The upper corner given.
        max: Vec<f64>,
    },
}

/// Comma-separated finite numbers.
pub fn parse_numbers(s: &str, what: &str) -> Result<Vec<f64>, ParseError> {
    let v = (s.split(','))
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|source| ParseError::NotANumber {
                    what: what.into(),
                    text: x.trim().into(),
                    source,
                })
        })
        .collect::<Result<Vec<f64>, _>>()?;
    match v.iter().find(|x| !x.is_finite()) {
        Some(&value) => Err(ParseError::NotFinite {
            what: what.into(),
            value,
        }),
        None => Ok(v),
    }
}

/// The most rollouts one run generates from `random:N` or a grid. Every rollout is kept in memory until
/// it is written (about 10 kB each at the default step and time limit), so this bounds a run to about
/// a gigabyte; a typo such as `grid:100000x100000` is refused instead of aborting on allocation.
pub const MAX_STARTS: usize = 100_000;

/// How the starts are chosen (also recorded in the output's settings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StartSpec {
    /// Each demonstration's first sample (`demos`, the default).
    Demos,
    /// `random:N`: points uniform in the start box, from the run's seed.
    Random {
        /// Number of starts (1 ..= [`MAX_STARTS`]).
        count: usize,
    },
    /// `grid:NxN[xN]`: a regular grid over the start box.
    Grid {
        /// Points per axis, one count per dimension.
        counts: Vec<usize>,
    },
    /// A CSV file of `x,y[,z]` lines.
    File {
        /// The file.
        path: PathBuf,
    },
    /// Points given by a program (the first `dim` coordinates of each are used); the CLI reads them from a file.
    Points {
        /// The starts (must not be empty).
        #[serde(with = "crate::state_serde::list")]
        points: Vec<[f64; MAX_DIM]>,
    },
}

impl std::str::FromStr for StartSpec {
    type Err = StartsError;
    fn from_str(s: &str) -> Result<Self, StartsError> {
        let bad = |problem: &str| StartsError::BadSpec {
            spec: s.into(),
            problem: problem.into(),
        };
        if s == "demos" {
            return Ok(StartSpec::Demos);
        }
        if let Some(n) = s.strip_prefix("random:") {
            let count: usize = n
                .parse()
                .map_err(|_| bad("N must be a positive whole number"))?;
            if count == 0 {
                return Err(bad("N must be at least 1"));
            }
            if count > MAX_STARTS {
                return Err(bad(&format!(
                    "N is {count}, more than the {MAX_STARTS} rollouts one run generates"
                )));
            }
            return Ok(StartSpec::Random { count });
        }
        if let Some(n) = s.strip_prefix("grid:") {
            let counts = n
                .split('x')
                .map(|c| c.parse::<usize>().ok().filter(|&c| c >= 1))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| {
                    bad("each grid count must be a whole number >= 1, e.g. grid:10x10")
                })?;
            if counts.len() != 2 && counts.len() != 3 {
                return Err(bad(
                    "a grid has 2 or 3 counts, e.g. grid:10x10 or grid:5x5x5",
                ));
            }
            let total = counts.iter().try_fold(1usize, |n, &c| n.checked_mul(c));
            if total.is_none_or(|n| n > MAX_STARTS) {
                return Err(bad(&format!(
                    "the grid has more than the {MAX_STARTS} rollouts one run generates"
                )));
            }
            return Ok(StartSpec::Grid { counts });
        }
        if s.ends_with(".csv") || Path::new(s).is_file() {
            return Ok(StartSpec::File { path: s.into() });
        }
        Err(StartsError::Unknown(s.into()))
    }
}

/// An axis-aligned box (used for random and grid starts and for the goal workspace).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// The lower corner (only the first `dim` coordinates count).
    #[serde(with = "crate::state_serde")]
    pub min: [f64; MAX_DIM],
    /// The upper corner (only the first `dim` coordinates count).
    #[serde(with = "crate::state_serde")]
    pub max: [f64; MAX_DIM],
}

impl Aabb {
    /// A box given as `xmin,ymin[,zmin],xmax,ymax[,zmax]` for `dim`-D data.
    pub fn parse(s: &str, dim: usize, what: &str) -> Result<Self, ParseError> {
        let v = parse_numbers(s, what)?;
        if v.len() != 2 * dim {
            return Err(ParseError::BoxSize {
                what: what.into(),
                dim,
                got: v.len(),
            });
        }
        let mut b = Aabb {
            min: [0.0; MAX_DIM],
            max: [0.0; MAX_DIM],
        };
        b.min[..dim].copy_from_slice(&v[..dim]);
        b.max[..dim].copy_from_slice(&v[dim..]);
        if (0..dim).any(|i| b.min[i] >= b.max[i]) {
            return Err(ParseError::BoxInverted {
                what: what.into(),
                min: b.min[..dim].to_vec(),
                max: b.max[..dim].to_vec(),
            });
        }
        Ok(b)
    }

    /// The bounding box of `points` (first `dim` coordinates), grown by `margin` times its largest side
    /// on every side (so random starts also come from outside the demonstrated region).
    pub fn around(points: &[[f64; MAX_DIM]], dim: usize, margin: f64) -> Option<Self> {
        let first = points.first()?;
        let (mut min, mut max) = (*first, *first);
        for p in points {
            for i in 0..dim {
                min[i] = min[i].min(p[i]);
                max[i] = max[i].max(p[i]);
            }
        }
        let side = (0..dim)
            .map(|i| max[i] - min[i])
            .fold(0.0, f64::max)
            .max(1e-9);
        for i in 0..dim {
            min[i] -= margin * side;
            max[i] += margin * side;
        }
        Some(Self { min, max })
    }

    /// Whether `x` (its coordinates, up to `MAX_DIM`) lies in the box, faces included.
    pub fn contains(&self, x: &[f64]) -> bool {
        x.iter()
            .enumerate()
            .all(|(i, &v)| v >= self.min[i] && v <= self.max[i])
    }
}

/// Draws `count` starts uniformly in `b` from its own random stream (independent of perturbations).
pub fn random(b: &Aabb, dim: usize, count: usize, seed: u64) -> Vec<[f64; MAX_DIM]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(STARTS_STREAM);
    (0..count)
        .map(|_| {
            let mut p = [0.0; MAX_DIM];
            for (i, pi) in p[..dim].iter_mut().enumerate() {
                *pi = rng.random_range(b.min[i]..=b.max[i]);
            }
            p
        })
        .collect()
}

/// The random stream of the starts; rollout `k`'s perturbations use stream `k`.
const STARTS_STREAM: u64 = u64::MAX;

/// A regular grid over `b`, first axis fastest. A count of 1 puts that axis at the box's centre.
pub fn grid(b: &Aabb, dim: usize, counts: &[usize]) -> Result<Vec<[f64; MAX_DIM]>, StartsError> {
    if counts.len() != dim {
        return Err(StartsError::BadSpec {
            spec: format!(
                "grid:{}",
                counts
                    .iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join("x")
            ),
            problem: format!("the model is {dim}-D, so the grid needs {dim} counts"),
        });
    }
    let total: usize = counts.iter().product();
    let mut out = Vec::with_capacity(total);
    for mut k in 0..total {
        let mut p = [0.0; MAX_DIM];
        for i in 0..dim {
            let j = k % counts[i];
            k /= counts[i];
            p[i] = if counts[i] == 1 {
                0.5 * (b.min[i] + b.max[i])
            } else {
                b.min[i] + (b.max[i] - b.min[i]) * j as f64 / (counts[i] - 1) as f64
            };
        }
        out.push(p);
    }
    Ok(out)
}

/// Reads `x,y[,z]` lines (no header; `#` comments and blank lines are skipped).
pub fn from_csv(path: &Path, dim: usize) -> Result<Vec<[f64; MAX_DIM]>, StartsError> {
    let file = std::fs::File::open(path).map_err(|source| StartsError::Io {
        path: path.into(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(file);
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| StartsError::BadLine {
            path: path.into(),
            line: e.position().map(|p| p.line() as usize).unwrap_or(0),
            problem: e.to_string(),
        })?;
        let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
        let bad = |problem: String| StartsError::BadLine {
            path: path.into(),
            line,
            problem,
        };
        if record.len() != dim {
            return Err(bad(format!(
                "expected {dim} comma-separated numbers (the model is {dim}-D), got {}",
                record.len()
            )));
        }
        let mut p = [0.0; MAX_DIM];
        for (i, field) in record.iter().enumerate() {
            p[i] = field
                .parse()
                .map_err(|_| bad(format!("{field:?} is not a number")))?;
        }
        out.push(p);
    }
    if out.is_empty() {
        return Err(StartsError::Empty(format!(
            "{} has no start lines",
            path.display()
        )));
    }
    Ok(out)
}

/// Refuses non-finite starts.
pub fn check_finite(starts: &[[f64; MAX_DIM]], dim: usize) -> Result<(), StartsError> {
    for (index, p) in starts.iter().enumerate() {
        if p[..dim].iter().any(|v| !v.is_finite()) {
            return Err(StartsError::NotFinite {
                index,
                point: p[..dim].to_vec(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn padded(x: &[f64]) -> [f64; MAX_DIM] {
        formats::point::padded(x).into()
    }

    #[test]
    fn specs_parse() {
        assert_eq!(
            "random:200".parse::<StartSpec>().unwrap(),
            StartSpec::Random { count: 200 }
        );
        assert_eq!(
            "grid:3x4".parse::<StartSpec>().unwrap(),
            StartSpec::Grid { counts: vec![3, 4] }
        );
        assert!("grid:3x0".parse::<StartSpec>().is_err());
        assert!("random:-1".parse::<StartSpec>().is_err());
        assert!("bogus".parse::<StartSpec>().is_err());
    }

    #[test]
    fn grid_covers_the_box_corners_and_random_is_seeded() {
        let b = Aabb {
            min: [0.0; MAX_DIM],
            max: padded(&[1.0, 2.0]),
        };
        let g = grid(&b, 2, &[2, 3]).unwrap();
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], [0.0; MAX_DIM]);
        assert_eq!(g[5], padded(&[1.0, 2.0]));
        assert_eq!(random(&b, 2, 10, 7), random(&b, 2, 10, 7));
        assert_ne!(random(&b, 2, 10, 7), random(&b, 2, 10, 8));
        assert!(random(&b, 2, 1000, 1).iter().all(|p| b.contains(&p[..2])));
    }

    #[test]
    fn csv_starts_and_their_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        std::fs::write(&path, "# x,y\n1,2\n 3 , 4\n").unwrap();
        assert_eq!(
            from_csv(&path, 2).unwrap(),
            vec![padded(&[1.0, 2.0]), padded(&[3.0, 4.0])]
        );
        std::fs::write(&path, "1,2\n3,x\n").unwrap();
        let e = from_csv(&path, 2).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("\"x\""), "{e}");
        std::fs::write(&path, "1,2\nnan,1\n").unwrap();
        let starts = from_csv(&path, 2).unwrap();
        let e = check_finite(&starts, 2).unwrap_err().to_string();
        assert!(e.contains("start 1"), "{e}");
    }
}
