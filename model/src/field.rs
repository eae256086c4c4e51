//! [`VectorField`]: what replay integrates. The learned model (goal-relative, any goal) is one
//! implementation; obstacle methods wrap a field and are fields themselves; tests use analytic fields.

/// The largest state dimension (`formats::dim`).
pub use formats::MAX_DIM;

/// A time-invariant vector field `x_dot = f(x)` in world units.
///
/// `eval` must not allocate: it runs millions of times per second inside the integrators.
pub trait VectorField: Send + Sync {
    /// Number of coordinates of `x` (2 to [`MAX_DIM`]).
    fn dim(&self) -> usize;
    /// Writes `f(x)` into `out`; both slices have length [`VectorField::dim`].
    fn eval(&self, x: &[f64], out: &mut [f64]);
}

impl<F: VectorField + ?Sized> VectorField for &F {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn eval(&self, x: &[f64], out: &mut [f64]) {
        (**self).eval(x, out)
    }
}

impl<F: VectorField + ?Sized> VectorField for Box<F> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn eval(&self, x: &[f64], out: &mut [f64]) {
        (**self).eval(x, out)
    }
}

/// A goal-relative field family: one learned model serves any goal (docs/replay.md; Experiment 4).
pub trait GoalField: Send + Sync {
    /// The state dimension n.
    fn dim(&self) -> usize;
    /// The goal the model was trained for (world units).
    fn training_goal(&self) -> &[f64];
    /// `f(x)` for the given goal.
    fn eval_towards(&self, x: &[f64], goal: &[f64], out: &mut [f64]);
}

/// A [`GoalField`] bound to one goal.
pub struct Towards<'a, G: GoalField + ?Sized> {
    field: &'a G,
    goal: [f64; MAX_DIM],
}

impl<'a, G: GoalField + ?Sized> Towards<'a, G> {
    /// Binds `field` to `goal` (the first `field.dim()` coordinates are used).
    pub fn new(field: &'a G, goal: &[f64]) -> Self {
        let mut g = [0.0; MAX_DIM];
        let n = field.dim().min(MAX_DIM).min(goal.len());
        g[..n].copy_from_slice(&goal[..n]);
        Self { field, goal: g }
    }
}

impl<G: GoalField + ?Sized> VectorField for Towards<'_, G> {
    fn dim(&self) -> usize {
        self.field.dim()
    }
    fn eval(&self, x: &[f64], out: &mut [f64]) {
        self.field
            .eval_towards(x, &self.goal[..self.field.dim()], out)
    }
}

/// `x_dot = -A (x - goal)`: contracting (in the identity metric) when `sym(A)` is positive definite,
/// and divergent when `A` has an eigenvalue with negative real part. The reference field of the tests
/// and the benchmark; also a goal-relative [`GoalField`].
#[derive(Debug, Clone, PartialEq)]
pub struct LinearField {
    dim: usize,
    /// Row-major `dim x dim`.
    a: [[f64; MAX_DIM]; MAX_DIM],
    goal: [f64; MAX_DIM],
}

impl LinearField {
    /// `a` is row-major `dim x dim`; `goal` has `dim` entries.
    ///
    /// # Panics
    /// When the sizes do not match (a programming error, not user data).
    pub fn new(dim: usize, a: &[f64], goal: &[f64]) -> Self {
        assert!(
            (1..=MAX_DIM).contains(&dim) && a.len() == dim * dim && goal.len() == dim,
            "LinearField sizes"
        );
        let mut m = [[0.0; MAX_DIM]; MAX_DIM];
        for i in 0..dim {
            for j in 0..dim {
                m[i][j] = a[i * dim + j];
            }
        }
        let mut g = [0.0; MAX_DIM];
        g[..dim].copy_from_slice(goal);
        Self { dim, a: m, goal: g }
    }

    /// `x_dot = -rate (x - goal)`.
    pub fn isotropic(dim: usize, rate: f64, goal: &[f64]) -> Self {
        let a: Vec<f64> = (0..dim * dim)
            .map(|k| if k % (dim + 1) == 0 { rate } else { 0.0 })
            .collect();
        Self::new(dim, &a, goal)
    }
}

impl GoalField for LinearField {
    fn dim(&self) -> usize {
        self.dim
    }
    fn training_goal(&self) -> &[f64] {
        &self.goal[..self.dim]
    }
    fn eval_towards(&self, x: &[f64], goal: &[f64], out: &mut [f64]) {
        for (o, row) in out[..self.dim].iter_mut().zip(&self.a) {
            let mut s = 0.0;
            for j in 0..self.dim {
                s += row[j] * (x[j] - goal[j]);
            }
            *o = -s;
        }
    }
}

impl VectorField for LinearField {
    fn dim(&self) -> usize {
        self.dim
    }
    fn eval(&self, x: &[f64], out: &mut [f64]) {
        self.eval_towards(x, &self.goal[..self.dim], out)
    }
}

/// The learned model serves any goal.
impl GoalField for crate::Model {
    fn dim(&self) -> usize {
        crate::Model::dim(self)
    }
    fn training_goal(&self) -> &[f64] {
        self.goal()
    }
    #[inline]
    fn eval_towards(&self, x: &[f64], goal: &[f64], out: &mut [f64]) {
        self.velocity(x, goal, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_field_points_at_its_goal_and_follows_new_goals() {
        let f = LinearField::isotropic(2, 2.0, &[1.0, -1.0]);
        let mut v = [0.0; 2];
        f.eval(&[3.0, -1.0], &mut v);
        assert_eq!(v, [-4.0, 0.0]);
        Towards::new(&f, &[0.0, 0.0]).eval(&[3.0, -1.0], &mut v);
        assert_eq!(v, [-6.0, 2.0]);
    }
}
