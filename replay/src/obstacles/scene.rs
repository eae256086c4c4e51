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

/// A scene file that cannot be used.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The file cannot be read.
    #[error("cannot read scene file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error reading it.
        source: std::io::Error,
    },
    /// Not valid TOML, or a key or type the format does not have.
    #[error("scene file {path}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// toml's message (with line, column and the offending line).
        message: String,
    },
    /// A value is wrong: not positive or not finite, a centre of other than 2 or 3 numbers, or a field
    /// the obstacle's kind needs is missing (or one it does not take is given).
    #[error("scene file {path}, line {line}: {what}: field `{field}` {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The line of the obstacle's table (or of a top-level field).
        line: usize,
        /// The obstacle (`obstacle 1 (cup, sphere)`) or `scene`.
        what: String,
        /// The field.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A point obstacle in a modulation scene: modulation needs a body with a surface.
    #[error("scene file {path}: modulation needs bodies, but obstacle {what} (line {line}) is a point; use a sphere")]
    PointForModulation {
        /// The file.
        path: PathBuf,
        /// The line of the obstacle's table.
        line: usize,
        /// The obstacle (`obstacle 1 (p, point)`).
        what: String,
    },
    /// The file has no obstacles.
    #[error("scene file {path} lists no obstacles (add [[obstacle]] tables)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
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
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Scene {
    /// How the obstacles change the field, with its parameters.
    pub method: AvoidanceMethod,
    /// The obstacles, in file order.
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
    /// Reads and parses the scene file at `path`.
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
        let top = |field: &str, value: Option<f64>, default: f64| {
            positive_top_level(text, path, field, value.unwrap_or(default))
        };
        let eta = top("eta", file.eta, DEFAULT_ETA)?;
        let default_influence = top("influence", file.influence, DEFAULT_INFLUENCE)?;
        let reactivity = top("reactivity", file.reactivity, 1.0)?;
        let method = match file.method {
            MethodName::Potential => AvoidanceMethod::Potential { eta },
            MethodName::Modulation => AvoidanceMethod::Modulation { reactivity },
        };
        if file.obstacle.is_empty() {
            return Err(SceneError::Empty { path: path.into() });
        }
        let obstacles = file
            .obstacle
            .into_iter()
            .enumerate()
            .map(|(k, spanned)| {
                let at = Table::new(
                    path,
                    line_of(text, spanned.span().start),
                    k,
                    spanned.get_ref(),
                );
                at.obstacle(spanned.into_inner(), &method, default_influence)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Scene { method, obstacles })
    }

    /// The obstacle containing `x` (or touching it), if any.
    pub fn containing(&self, x: &[f64]) -> Option<&Obstacle> {
        let p = super::pad(x);
        self.obstacles.iter().find(|o| o.body.distance(&p).0 <= 0.0)
    }
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// `value` of a top-level `field`, which must be positive; an error names the field's line (toml's values
/// carry no span here, so the line is found by its key).
fn positive_top_level(text: &str, path: &Path, field: &str, value: f64) -> Result<f64, SceneError> {
    if positive(value) {
        return Ok(value);
    }
    Err(SceneError::Invalid {
        path: path.into(),
        line: text
            .lines()
            .position(|l| l.trim_start().starts_with(field))
            .map(|i| i + 1)
            .unwrap_or(1),
        what: "scene".into(),
        field: field.into(),
        problem: format!("must be a positive number, got {value}"),
    })
}

/// One `[[obstacle]]` table being checked, and how messages name it.
struct Table<'a> {
    path: &'a Path,
    line: usize,
    name: String,
    kind: &'static str,
    /// `obstacle k (name, kind)`.
    what: String,
}

impl<'a> Table<'a> {
    fn new(path: &'a Path, line: usize, k: usize, entry: &ObstacleEntry) -> Self {
        let kind = match entry.kind {
            Kind::Point => "point",
            Kind::Sphere => "sphere",
            Kind::Box => "box",
        };
        let name = entry.name.clone().unwrap_or_else(|| format!("{kind}{k}"));
        let what = format!("obstacle {k} ({name}, {kind})");
        Self {
            path,
            line,
            name,
            kind,
            what,
        }
    }

    fn bad(&self, field: &str, problem: String) -> SceneError {
        SceneError::Invalid {
            path: self.path.into(),
            line: self.line,
            what: self.what.clone(),
            field: field.into(),
            problem,
        }
    }

    fn obstacle(
        self,
        entry: ObstacleEntry,
        method: &AvoidanceMethod,
        default_influence: f64,
    ) -> Result<Obstacle, SceneError> {
        let center = self.xyz("center", &entry.center, false)?;
        let influence = self.positive("influence", entry.influence.unwrap_or(default_influence))?;
        let shape = match entry.kind {
            Kind::Point => self.point(&entry, center, method)?,
            Kind::Sphere => self.sphere(&entry, center)?,
            Kind::Box => self.cuboid(&entry, center)?,
        };
        Ok(Obstacle {
            name: self.name,
            body: Body::new(shape.clone()),
            shape,
            influence,
            line: self.line,
        })
    }

    fn point(
        &self,
        entry: &ObstacleEntry,
        center: [f64; 3],
        method: &AvoidanceMethod,
    ) -> Result<Shape, SceneError> {
        // Modulation deflects around a body's surface; a point has none.
        if matches!(method, AvoidanceMethod::Modulation { .. }) {
            return Err(SceneError::PointForModulation {
                path: self.path.into(),
                line: self.line,
                what: self.what.clone(),
            });
        }
        self.unused("radius", entry.radius.is_some())?;
        self.unused("half_size", entry.half_size.is_some())?;
        self.unused("rpy", entry.rpy.is_some())?;
        Ok(Shape::Point { center })
    }

    fn sphere(&self, entry: &ObstacleEntry, center: [f64; 3]) -> Result<Shape, SceneError> {
        let radius = entry
            .radius
            .ok_or_else(|| self.bad("radius", "is missing (a sphere needs a radius)".into()))?;
        let radius = self.positive("radius", radius)?;
        self.unused("half_size", entry.half_size.is_some())?;
        self.unused("rpy", entry.rpy.is_some())?;
        Ok(Shape::Sphere { center, radius })
    }

    fn cuboid(&self, entry: &ObstacleEntry, center: [f64; 3]) -> Result<Shape, SceneError> {
        self.unused("radius", entry.radius.is_some())?;
        let half = entry
            .half_size
            .as_deref()
            .ok_or_else(|| self.bad("half_size", "is missing (a box needs half_size)".into()))?;
        let rpy = match &entry.rpy {
            None => [0.0; 3],
            Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => [v[0], v[1], v[2]],
            Some(v) => {
                return Err(self.bad("rpy", format!("needs 3 finite angles (radians), got {v:?}")))
            }
        };
        Ok(Shape::Box {
            center,
            half_size: self.xyz("half_size", half, true)?,
            rpy,
        })
    }

    fn positive(&self, field: &str, v: f64) -> Result<f64, SceneError> {
        if positive(v) {
            Ok(v)
        } else {
            Err(self.bad(field, format!("must be a positive number, got {v}")))
        }
    }

    fn unused(&self, field: &str, present: bool) -> Result<(), SceneError> {
        if present {
            Err(self.bad(field, format!("does not apply to a {}", self.kind)))
        } else {
            Ok(())
        }
    }

    /// 2 or 3 finite numbers (positive ones if `positive_only`) as a 3-vector.
    fn xyz(&self, field: &str, v: &[f64], positive_only: bool) -> Result<[f64; 3], SceneError> {
        if v.len() != 2 && v.len() != 3 {
            return Err(self.bad(field, format!("needs 2 or 3 numbers, got {}", v.len())));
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
            return Err(self.bad(field, format!("needs {need}, got {x}")));
        }
        // A 2-D scene's boxes are prisms through the plane.
        Ok([
            v[0],
            v[1],
            v.get(2)
                .copied()
                .unwrap_or(if positive_only { 1.0 } else { 0.0 }),
        ])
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
