//! A small modelling layer over Clarabel: a convex quadratic objective, linear matrix inequalities written
//! as affine symmetric-matrix expressions, linear inequalities and equalities. Every subproblem of the fit
//! (feasibility, sequential steps, metric steps) is built with it.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use std::collections::BTreeMap;
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum SdpError {
    #[error("the {problem} subproblem is infeasible (Clarabel: {status:?})")]
    Infeasible {
        problem: String,
        status: SolverStatus,
    },
    #[error("Clarabel failed on the {problem} subproblem: {status:?}")]
    Solver {
        problem: String,
        status: SolverStatus,
    },
    /// Clarabel solved it, but its solution does not make a model (e.g. a non-finite parameter).
    #[error("the solution of the {problem} subproblem is unusable: {detail}")]
    Unusable { problem: String, detail: String },
    #[error("Clarabel rejected the {problem} subproblem: {detail}")]
    Setup { problem: String, detail: String },
}

/// `constant + Σ coef · x[var]`.
#[derive(Debug, Clone, Default)]
pub struct Affine {
    pub constant: f64,
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    pub fn constant(c: f64) -> Self {
        Affine {
            constant: c,
            terms: Vec::new(),
        }
    }
    pub fn add(&mut self, var: usize, coef: f64) {
        if coef != 0.0 {
            self.terms.push((var, coef));
        }
    }
}

/// A symmetric n×n affine expression, stored by its upper triangle (`entry(r, c)` with `r ≤ c`).
#[derive(Debug, Clone)]
pub struct SymAffine {
    n: usize,
    upper: Vec<Affine>,
}

impl SymAffine {
    pub fn zeros(n: usize) -> Self {
        SymAffine {
            n,
            upper: vec![Affine::default(); n * (n + 1) / 2],
        }
    }
    pub fn dim(&self) -> usize {
        self.n
    }
    fn index(&self, r: usize, c: usize) -> usize {
        let (r, c) = if r <= c { (r, c) } else { (c, r) };
        c * (c + 1) / 2 + r
    }
    /// The (r, c) entry (same as (c, r)).
    pub fn entry(&mut self, r: usize, c: usize) -> &mut Affine {
        let i = self.index(r, c);
        &mut self.upper[i]
    }
    /// Adds `scale · A` for a constant matrix `A` (row-major n×n, symmetrised).
    pub fn add_constant(&mut self, a: &[f64], scale: f64) {
        let n = self.n;
        for c in 0..n {
            for r in 0..=c {
                self.entry(r, c).constant += scale * 0.5 * (a[r * n + c] + a[c * n + r]);
            }
        }
    }
    /// Adds `coef · x[var] · sym(A)` for a constant matrix `A` (row-major).
    pub fn add_var_matrix(&mut self, var: usize, a: &[f64], coef: f64) {
        let n = self.n;
        for c in 0..n {
            for r in 0..=c {
                self.entry(r, c)
                    .add(var, coef * 0.5 * (a[r * n + c] + a[c * n + r]));
            }
        }
    }
}

/// Variables of a symmetric matrix, parameterised by its upper triangle.
#[derive(Debug, Clone, Copy)]
pub struct SymVar {
    pub n: usize,
    pub first: usize,
}

impl SymVar {
    pub fn var(&self, r: usize, c: usize) -> usize {
        let (r, c) = if r <= c { (r, c) } else { (c, r) };
        self.first + c * (c + 1) / 2 + r
    }
    /// Adds `coef · X` to a symmetric expression.
    pub fn add_to(&self, e: &mut SymAffine, coef: f64) {
        for c in 0..self.n {
            for r in 0..=c {
                e.entry(r, c).add(self.var(r, c), coef);
            }
        }
    }
    /// Reads the matrix (row-major n×n) from a solution.
    pub fn value(&self, x: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut m = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                m[r * n + c] = x[self.var(r, c)];
            }
        }
        m
    }
}

enum Block {
    Zero(Vec<Affine>),
    Nonneg(Vec<Affine>),
    Psd(SymAffine),
}

/// `minimise ½ xᵀ H x + gᵀ x` subject to the added constraints.
pub struct Problem {
    name: String,
    vars: usize,
    hessian: BTreeMap<(usize, usize), f64>,
    linear: Vec<f64>,
    blocks: Vec<Block>,
}

impl Problem {
    pub fn new(name: &str) -> Self {
        Problem {
            name: name.into(),
            vars: 0,
            hessian: BTreeMap::new(),
            linear: Vec::new(),
            blocks: Vec::new(),
        }
    }
    /// Adds `count` scalar variables; returns the index of the first.
    pub fn add_vars(&mut self, count: usize) -> usize {
        let first = self.vars;
        self.vars += count;
        self.linear.resize(self.vars, 0.0);
        first
    }
    pub fn add_sym_var(&mut self, n: usize) -> SymVar {
        SymVar {
            n,
            first: self.add_vars(n * (n + 1) / 2),
        }
    }
    /// Adds `value` to `H[i][j]` (and `H[j][i]`; pass each unordered pair once).
    pub fn add_hessian(&mut self, i: usize, j: usize, value: f64) {
        let key = if i <= j { (i, j) } else { (j, i) };
        *self.hessian.entry(key).or_insert(0.0) += value;
    }
    pub fn add_linear(&mut self, i: usize, value: f64) {
        self.linear[i] += value;
    }
    /// `e = 0`.
    pub fn equal_zero(&mut self, e: Affine) {
        self.blocks.push(Block::Zero(vec![e]));
    }
    /// `e ≥ 0` for each expression.
    pub fn nonneg(&mut self, es: Vec<Affine>) {
        if !es.is_empty() {
            self.blocks.push(Block::Nonneg(es));
        }
    }
    /// `E ⪰ 0`.
    pub fn psd(&mut self, e: SymAffine) {
        self.blocks.push(Block::Psd(e));
    }

    /// Solves the problem; `max_iter` overrides Clarabel's iteration limit (tests use it to force failure).
    pub fn solve_with(&self, max_iter: Option<u32>) -> Result<Vec<f64>, SdpError> {
        // Clarabel: minimise ½xᵀPx + qᵀx s.t. Ax + s = b, s ∈ K. For a row expression e(x) = c + aᵀx ≥ 0
        // (or in a PSD cone, entrywise in svec form), s = e(x) gives A-row = −a, b = c.
        let (mut rows, mut cols, mut vals, mut b) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut cones = Vec::new();
        let push = |e: &Affine,
                    scale: f64,
                    rows: &mut Vec<usize>,
                    cols: &mut Vec<usize>,
                    vals: &mut Vec<f64>,
                    b: &mut Vec<f64>| {
            let row = b.len();
            for &(var, coef) in &e.terms {
                rows.push(row);
                cols.push(var);
                vals.push(-coef * scale);
            }
            b.push(e.constant * scale);
        };
        for block in &self.blocks {
            match block {
                Block::Zero(es) => {
                    es.iter()
                        .for_each(|e| push(e, 1.0, &mut rows, &mut cols, &mut vals, &mut b));
                    cones.push(SupportedConeT::ZeroConeT(es.len()));
                }
                Block::Nonneg(es) => {
                    es.iter()
                        .for_each(|e| push(e, 1.0, &mut rows, &mut cols, &mut vals, &mut b));
                    cones.push(SupportedConeT::NonnegativeConeT(es.len()));
                }
                Block::Psd(e) => {
                    // Clarabel's svec: the upper triangle by columns, off-diagonal entries times √2.
                    for c in 0..e.n {
                        for r in 0..=c {
                            let scale = if r == c {
                                1.0
                            } else {
                                std::f64::consts::SQRT_2
                            };
                            push(
                                &e.upper[e.index(r, c)],
                                scale,
                                &mut rows,
                                &mut cols,
                                &mut vals,
                                &mut b,
                            );
                        }
                    }
                    cones.push(SupportedConeT::PSDTriangleConeT(e.n));
                }
            }
        }
        let a = CscMatrix::new_from_triplets(b.len(), self.vars, rows, cols, vals);
        let (mut hr, mut hc, mut hv) = (Vec::new(), Vec::new(), Vec::new());
        for (&(i, j), &v) in &self.hessian {
            hr.push(i);
            hc.push(j);
            hv.push(v);
        }
        let p = CscMatrix::new_from_triplets(self.vars, self.vars, hr, hc, hv);
        let mut settings = DefaultSettings::<f64> {
            verbose: false,
            ..DefaultSettings::default()
        };
        if let Some(it) = max_iter {
            settings.max_iter = it;
        }
        let mut solver =
            DefaultSolver::new(&p, &self.linear, &a, &b, &cones, settings).map_err(|e| {
                SdpError::Setup {
                    problem: self.name.clone(),
                    detail: format!("{e:?}"),
                }
            })?;
        solver.solve();
        let status = solver.solution.status;
        match status {
            // InsufficientProgress returns Clarabel's best iterate. Every caller runs the independent
            // certificate check on whatever it builds from a solution, so a usable iterate is kept and
            // an unusable one is rejected there, never trusted.
            SolverStatus::Solved
            | SolverStatus::AlmostSolved
            | SolverStatus::InsufficientProgress => Ok(solver.solution.x.clone()),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(SdpError::Infeasible {
                    problem: self.name.clone(),
                    status,
                })
            }
            _ => Err(SdpError::Solver {
                problem: self.name.clone(),
                status,
            }),
        }
    }

    pub fn solve(&self) -> Result<Vec<f64>, SdpError> {
        self.solve_with(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nearest PSD matrix with unit trace to A = [[1, 2], [2, −3]] in the Frobenius norm has a known
    /// closed form: project the eigenvalues onto the simplex. A = Q diag(1.828, −3.828) Qᵀ → Q diag(1, 0) Qᵀ.
    #[test]
    fn psd_projection_matches_closed_form() {
        let target = [1.0, 2.0, 2.0, -3.0];
        let mut p = Problem::new("projection");
        let x = p.add_sym_var(2);
        // ½‖X − A‖²_F in upper-triangle variables: off-diagonals count twice.
        for c in 0..2 {
            for r in 0..=c {
                let w = if r == c { 1.0 } else { 2.0 };
                p.add_hessian(x.var(r, c), x.var(r, c), w);
                p.add_linear(x.var(r, c), -w * target[r * 2 + c]);
            }
        }
        let mut e = SymAffine::zeros(2);
        x.add_to(&mut e, 1.0);
        p.psd(e);
        let mut trace = Affine::constant(-1.0);
        trace.add(x.var(0, 0), 1.0);
        trace.add(x.var(1, 1), 1.0);
        p.equal_zero(trace);
        let sol = x.value(&p.solve().unwrap());
        let eig = nalgebra::SymmetricEigen::new(nalgebra::Matrix2::new(1.0, 2.0, 2.0, -3.0));
        let i = eig.eigenvalues.imax();
        let q = eig.eigenvectors.column(i);
        let want = q * q.transpose();
        for r in 0..2 {
            for c in 0..2 {
                assert!(
                    (sol[r * 2 + c] - want[(r, c)]).abs() < 1e-6,
                    "{sol:?} vs {want}"
                );
            }
        }
    }

    #[test]
    fn infeasible_and_failed_solves_are_errors() {
        // X ⪰ 0 and X₁₁ ≤ −1 cannot both hold.
        let mut p = Problem::new("impossible");
        let x = p.add_sym_var(2);
        let mut e = SymAffine::zeros(2);
        x.add_to(&mut e, 1.0);
        p.psd(e);
        let mut bound = Affine::constant(-1.0);
        bound.add(x.var(0, 0), -1.0);
        p.nonneg(vec![bound]);
        assert!(matches!(p.solve(), Err(SdpError::Infeasible { .. })));

        let mut q = Problem::new("hard");
        let y = q.add_sym_var(2);
        let mut e = SymAffine::zeros(2);
        y.add_to(&mut e, 1.0);
        e.entry(0, 1).constant = 3.0;
        q.psd(e);
        q.add_linear(y.var(0, 0), 1.0);
        q.add_linear(y.var(1, 1), 1.0);
        assert!(matches!(
            q.solve_with(Some(1)),
            Err(SdpError::Solver { .. })
        ));
    }
}
