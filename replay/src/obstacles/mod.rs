//! Obstacles: a scene file (TOML) of points, spheres and boxes, and the two ways of avoiding them —
//! the paper's repulsive [`potential`] and dynamical-system [`modulation`] — each a [`VectorField`]
//! wrapping the model's field, plus the [`StepGuard`] that keeps integration steps out of obstacles.

pub mod modulation;
pub mod potential;
pub mod scene;
pub mod shape;

use model::field::VectorField;
use model::integrate::StepGuard;
pub use scene::{Scene, SceneError};
use serde::{Deserialize, Serialize};
pub use shape::{Body, Shape};

/// The potential's default strength `eta`: the paper's (Experiment 5).
pub const DEFAULT_ETA: f64 = 0.01;
/// The potential's default range of influence `D` in world units: the paper's 0.1 m (Experiment 5).
pub const DEFAULT_INFLUENCE: f64 = 0.1;

/// How obstacles change the field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum AvoidanceMethod {
    /// `x_dot = f(x) - sum_i grad V_i(x)`, `V_i = eta/2 (1/d_i - 1/D_i)^2` within `D_i` (docs/replay.md, "Scene files").
    Potential {
        /// The potential's strength (positive).
        eta: f64,
    },
    /// `x_dot = M(x) f(x)` (Khansari-Zadeh & Billard 2012); `reactivity` is their rho.
    Modulation {
        /// The paper's rho (positive): larger values start turning the flow farther from a surface.
        reactivity: f64,
    },
}

/// One obstacle of a scene. A stored one (in a rollouts file's record) reads back without its scene file
/// line, which only messages use.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "StoredObstacle")]
pub struct Obstacle {
    /// The scene file's `name`, or `<kind><k>` (e.g. `sphere0`) without one.
    pub name: String,
    /// Its geometry.
    pub shape: Shape,
    /// The potential's range of influence `D_i` (unused by modulation).
    pub influence: f64,
    /// Line of the obstacle's table in the scene file (for messages).
    #[serde(skip)]
    pub line: usize,
    /// The shape ready for distance queries.
    #[serde(skip)]
    pub body: Body,
}

/// What a record stores of an [`Obstacle`]; its body is made again from the shape.
#[derive(Deserialize)]
struct StoredObstacle {
    name: String,
    shape: Shape,
    influence: f64,
}

impl From<StoredObstacle> for Obstacle {
    fn from(o: StoredObstacle) -> Self {
        Obstacle {
            name: o.name,
            body: Body::new(o.shape.clone()),
            shape: o.shape,
            influence: o.influence,
            line: 0,
        }
    }
}

/// Distance from `x` to the nearest obstacle surface (negative inside one), or +inf without obstacles.
pub fn clearance(obstacles: &[Obstacle], x: &[f64]) -> f64 {
    let p = pad(x);
    obstacles
        .iter()
        .map(|o| o.body.distance(&p).0)
        .fold(f64::INFINITY, f64::min)
}

/// The first three coordinates of `x` (obstacles are Cartesian; a padded state's others are 0).
fn pad(x: &[f64]) -> [f64; 3] {
    let mut p = [0.0; 3];
    let n = x.len().min(3);
    p[..n].copy_from_slice(&x[..n]);
    p
}

/// A model's field with a scene's obstacles applied by the scene's method.
pub struct Avoiding<'a> {
    field: &'a dyn VectorField,
    scene: &'a Scene,
}

impl<'a> Avoiding<'a> {
    /// `field` with the obstacles of `scene` applied by its method.
    pub fn new(field: &'a dyn VectorField, scene: &'a Scene) -> Self {
        Self { field, scene }
    }
}

impl VectorField for Avoiding<'_> {
    fn dim(&self) -> usize {
        self.field.dim()
    }
    fn eval(&self, x: &[f64], out: &mut [f64]) {
        self.field.eval(x, out);
        match self.scene.method {
            AvoidanceMethod::Potential { eta } => {
                potential::add_repulsion(&self.scene.obstacles, eta, x, out)
            }
            AvoidanceMethod::Modulation { reactivity } => {
                modulation::modulate(&self.scene.obstacles, reactivity, x, out)
            }
        }
    }
}

/// The share of an obstacle's remaining clearance that one step may use up: a step never ends
/// closer than this fraction of where it began, so no step can cross a surface.
const KEEP_CLEARANCE: f64 = 0.1;

impl StepGuard for Avoiding<'_> {
    fn admissible(&self, from: &[f64], to: &[f64]) -> bool {
        let (a, b) = (pad(from), pad(to));
        let mut nearest = f64::INFINITY;
        for o in &self.scene.obstacles {
            let (d_from, d_to) = (o.body.distance(&a).0, o.body.distance(&b).0);
            if d_to <= 0.0 || d_to < KEEP_CLEARANCE * d_from {
                return false;
            }
            nearest = nearest.min(d_from);
        }
        match self.scene.method {
            // The repulsion grows like 1/d^3 near a surface, so RK4 is only accurate for steps shorter
            // than the clearance: longer ones are refused (and so halved).
            AvoidanceMethod::Potential { .. } => {
                let step = (0..from.len())
                    .map(|i| (to[i] - from[i]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                step <= nearest
            }
            AvoidanceMethod::Modulation { .. } => true,
        }
    }
}
