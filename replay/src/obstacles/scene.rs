//! The scene file (TOML): the avoidance method, its parameters and a list of obstacles.
//!
//! ```toml
//! method = "modulation"            # or "potential"; eta and influence apply to potential
//! eta = 0.01
//! influence = 0.1                  # default D for obstacles without their own
//! [[obstacle]]
//! kind = "sphere"                  # "point" (center, influence), "sphere" (center, radius), "box" (center, half_size, optional rpy)
//! center = [0.5, 0.0, 0.1]
//! radius = 0.05
//! ```
//!
//! Syntax and type errors carry toml's line and column; checks of values name the line of the
//! obstacle's table and the field.

use super::{AvoidanceMethod, Body, Obstacle, Shape, DEFAULT_ETA, DEFAULT_INFLUENCE};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SceneError {
    #[error("cannot read scene file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("scene file {path}: {message}")]
    Syntax { path: PathBuf, message: String },
    #[error("scene file {path}, line {line}: {what}: field `{field}` {problem}")]
    Invalid {
        path: PathBuf,
        line: usize,
        what: String,
        field: String,
        problem: String,
    },
    #[error("scene file {path}: modulation needs bodies, but obstacle {what} (line {line}) is a point; use a sphere")]
    PointForModulation {
        path: PathBuf,
        line: usize,
        what: String,
    },
    #[error("scene file {path} lists no obstacles (add [[obstacle]] tables)")]
    Empty { path: PathBuf },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
enum MethodName {
    Potential,
    Modulation,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    method: MethodName,
    eta: Option<f64>,
    influence: Option<f64>,
    reactivity: Option<f64>,
    #[serde(default)]
    obstacle: Vec<toml::Spanned<ObstacleEntry>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Kind {
    Point,
    Sphere,
    Box,
}

// A flat table rather than an enum tagged by `kind`: toml then reports type errors at the value's
// own line (a tagged enum is buffered first and loses the inner positions).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleEntry {
    kind: Kind,
    name: Option<String>,
    center: Vec<f64>,
    radius: Option<f64>,
    half_size: Option<Vec<f64>>,
    rpy: Option<Vec<f64>>,
    influence: Option<f64>,
}

/// The obstacles and the method that avoids them.
#[derive(Debug, Clone, Serialize)]
pub struct Scene {
    pub method: AvoidanceMethod,
    pub obstacles: Vec<Obstacle>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

impl Scene {
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.into(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses scene text; `path` is only used in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SceneError> {
        let file: SceneFile = toml::from_str(text).map_err(|e| SceneError::Syntax {
            path: path.into(),
            message: e.to_string(),
        })?;
        let top = |field: &str, problem: String| SceneError::Invalid {
            path: path.into(),
            line: text
                .lines()
                .position(|l| l.trim_start().starts_with(field))
                .map(|i| i + 1)
                .unwrap_or(1),
            what: "scene".into(),
            field: field.into(),
            problem,
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let eta = file.eta.unwrap_or(DEFAULT_ETA);
        if !positive(eta) {
            return Err(top("eta", format!("must be a positive number, got {eta}")));
        }
        let default_influence = file.influence.unwrap_or(DEFAULT_INFLUENCE);
        if !positive(default_influence) {
            return Err(top(
                "influence",
                format!("must be a positive number, got {default_influence}"),
            ));
        }
        let reactivity = file.reactivity.unwrap_or(1.0);
        if !positive(reactivity) {
            return Err(top(
                "reactivity",
                format!("must be a positive number, got {reactivity}"),
            ));
        }
        let method = match file.method {
            MethodName::Potential => AvoidanceMethod::Potential { eta },
            MethodName::Modulation => AvoidanceMethod::Modulation { reactivity },
        };
        if file.obstacle.is_empty() {
            return Err(SceneError::Empty { path: path.into() });
        }
        let mut obstacles = Vec::with_capacity(file.obstacle.len());
        for (k, spanned) in file.obstacle.into_iter().enumerate() {
            let line = line_of(text, spanned.span().start);
            let entry = spanned.into_inner();
            let kind = match entry.kind {
                Kind::Point => "point",
                Kind::Sphere => "sphere",
                Kind::Box => "box",
            };
            let name = &entry.name;
            let name = name.clone().unwrap_or_else(|| format!("{kind}{k}"));
            let what = format!("obstacle {k} ({name}, {kind})");
            let bad = |field: &str, problem: String| SceneError::Invalid {
                path: path.into(),
                line,
                what: what.clone(),
                field: field.into(),
                problem,
            };
            let xyz =
                |field: &str, v: &[f64], positive_only: bool| -> Result<[f64; 3], SceneError> {
                    if v.len() != 2 && v.len() != 3 {
                        return Err(bad(field, format!("needs 2 or 3 numbers, got {}", v.len())));
                    }
                    if let Some(x) = v
                        .iter()
                        .find(|x| !x.is_finite() || (positive_only && **x <= 0.0))
                    {
                        let need = if positive_only {
                            "positive numbers"
                        } else {
                            "finite numbers"
                        };
                        return Err(bad(field, format!("needs {need}, got {x}")));
                    }
                    // A 2-D scene's boxes are prisms through the plane.
                    Ok([
                        v[0],
                        v[1],
                        v.get(2)
                            .copied()
                            .unwrap_or(if positive_only { 1.0 } else { 0.0 }),
                    ])
                };
            let influence_of = |v: Option<f64>| -> Result<f64, SceneError> {
                let d = v.unwrap_or(default_influence);
                if positive(d) {
                    Ok(d)
                } else {
                    Err(bad(
                        "influence",
                        format!("must be a positive number, got {d}"),
                    ))
                }
            };
            let unused = |field: &str, present: bool| -> Result<(), SceneError> {
                if present {
                    Err(bad(field, format!("does not apply to a {kind}")))
                } else {
                    Ok(())
                }
            };
            let center = xyz("center", &entry.center, false)?;
            let influence = influence_of(entry.influence)?;
            let shape = match entry.kind {
                Kind::Point => {
                    if matches!(method, AvoidanceMethod::Modulation { .. }) {
                        return Err(SceneError::PointForModulation {
                            path: path.into(),
                            line,
                            what,
                        });
                    }
                    unused("radius", entry.radius.is_some())?;
                    unused("half_size", entry.half_size.is_some())?;
                    unused("rpy", entry.rpy.is_some())?;
                    Shape::Point { center }
                }
                Kind::Sphere => {
                    let radius = entry.radius.ok_or_else(|| {
                        bad("radius", "is missing (a sphere needs a radius)".into())
                    })?;
                    if !positive(radius) {
                        return Err(bad(
                            "radius",
                            format!("must be a positive number, got {radius}"),
                        ));
                    }
                    unused("half_size", entry.half_size.is_some())?;
                    unused("rpy", entry.rpy.is_some())?;
                    Shape::Sphere { center, radius }
                }
                Kind::Box => {
                    unused("radius", entry.radius.is_some())?;
                    let half = entry.half_size.as_deref().ok_or_else(|| {
                        bad("half_size", "is missing (a box needs half_size)".into())
                    })?;
                    let rpy = match &entry.rpy {
                        None => [0.0; 3],
                        Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
                            [v[0], v[1], v[2]]
                        }
                        Some(v) => {
                            return Err(bad(
                                "rpy",
                                format!("needs 3 finite angles (radians), got {v:?}"),
                            ))
                        }
                    };
                    Shape::Box {
                        center,
                        half_size: xyz("half_size", half, true)?,
                        rpy,
                    }
                }
            };
            obstacles.push(Obstacle {
                name,
                body: Body::new(shape.clone()),
                shape,
                influence,
                line,
            });
        }
        Ok(Scene { method, obstacles })
    }

    /// The obstacle containing `x` (or touching it), if any.
    pub fn containing(&self, x: &[f64]) -> Option<&Obstacle> {
        let p = super::pad(x);
        self.obstacles.iter().find(|o| o.body.distance(&p).0 <= 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene, SceneError> {
        Scene::parse(text, Path::new("scene.toml"))
    }

    #[test]
    fn the_issue_example_parses_with_defaults() {
        let s = parse(
            "method = \"potential\"\neta = 0.01\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0.5, 0.0, 0.1]\nradius = 0.05\ninfluence = 0.1\n\n[[obstacle]]\nkind = \"box\"\ncenter = [0,0,0]\nhalf_size = [0.1, 0.1, 0.1]\nrpy = [0, 0, 0.5]\n[[obstacle]]\nkind = \"point\"\ncenter = [1, 1, 1]\n",
        )
        .unwrap();
        assert_eq!(s.method, AvoidanceMethod::Potential { eta: 0.01 });
        assert_eq!(s.obstacles.len(), 3);
        assert_eq!(s.obstacles[1].line, 9);
        assert_eq!(s.obstacles[2].influence, DEFAULT_INFLUENCE);
    }

    #[test]
    fn errors_name_line_and_field() {
        let e =
            parse("method = \"modulation\"\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0, 0, 0]\n")
                .unwrap_err()
                .to_string();
        assert!(
            e.contains("line 2") && e.contains("`radius` is missing"),
            "{e}"
        );
        let e = parse("method = \"modulation\"\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = \"big\"\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 5") && e.contains("radius = \"big\""),
            "{e}"
        );
        let e = parse("method = \"modulation\"\n\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("`radius`"), "{e}");
        let e = parse("method = \"modulation\"\n[[obstacle]]\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nradus = 2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 6") && e.contains("radus"), "{e}");
        let e = parse("method = \"magic\"\n").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("magic"), "{e}");
        let e =
            parse("method = \"modulation\"\n[[obstacle]]\nkind = \"point\"\ncenter = [0, 0, 0]\n")
                .unwrap_err()
                .to_string();
        assert!(e.contains("point") && e.contains("line 2"), "{e}");
    }
}
