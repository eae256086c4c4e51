//! [`ContractingNet`]: the vector field `f(z) = -K z + Wᵀ(σ(Uᵀz + b) − σ(b))` in goal-relative, scaled
//! coordinates (docs/learning.md, "The paper's network"), with its Jacobian and its parameter vector.
//!
//! Evaluation is allocation-free: every hidden unit is computed and consumed in one pass, so neither `f`
//! nor `J` needs a scratch buffer, whatever `n` and `h` are.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The logistic sigmoid. One function for every use, so that `σ(b) − σ(b)` cancels exactly at `z = 0`.
#[inline(always)]
pub fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// Why network parameters were rejected (on construction and when read from a file).
#[derive(Debug, Error, PartialEq)]
pub enum NetError {
    /// The dimension or a parameter block's length is wrong; the text says which.
    #[error("network dimensions are inconsistent: {0}")]
    Shape(String),
    /// A parameter block holds a NaN or infinite number.
    #[error("network parameter {name} is not finite")]
    NonFinite {
        /// The block: `K`, `W`, `U` or `b`.
        name: &'static str,
    },
}

/// The parameters as stored in a model file (row-major; `u_t` holds Uᵀ, i.e. row `i` is `u_i`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct NetParams {
    n: usize,
    h: usize,
    k: Vec<f64>,
    w: Vec<f64>,
    u_t: Vec<f64>,
    b: Vec<f64>,
}

/// `f(z) = -K z + Σ_i w_i (σ(u_iᵀ z + b_i) − σ(b_i))` with `K` (n×n), `W` (h×n, rows `w_i`),
/// `U` (n×h, columns `u_i`) and `b` (h).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "NetParams", into = "NetParams")]
pub struct ContractingNet {
    n: usize,
    h: usize,
    /// K, row-major.
    k: Vec<f64>,
    /// W, row-major: `w[i*n..(i+1)*n]` is `w_i`.
    w: Vec<f64>,
    /// Uᵀ, row-major: `u_t[i*n..(i+1)*n]` is `u_i` (contiguous for the hot loop).
    u_t: Vec<f64>,
    b: Vec<f64>,
    /// σ(b_i), cached: it is what pins f(0) = 0 and costs h exponentials per call otherwise.
    sigma_b: Vec<f64>,
}

impl TryFrom<NetParams> for ContractingNet {
    type Error = NetError;
    fn try_from(p: NetParams) -> Result<Self, NetError> {
        ContractingNet::new(p.n, p.h, p.k, p.w, p.u_t, p.b)
    }
}

impl From<ContractingNet> for NetParams {
    fn from(net: ContractingNet) -> Self {
        NetParams {
            n: net.n,
            h: net.h,
            k: net.k,
            w: net.w,
            u_t: net.u_t,
            b: net.b,
        }
    }
}

impl ContractingNet {
    /// Builds a network; `u_t` is Uᵀ row-major (row `i` is the input weight vector `u_i` of unit `i`).
    pub fn new(
        n: usize,
        h: usize,
        k: Vec<f64>,
        w: Vec<f64>,
        u_t: Vec<f64>,
        b: Vec<f64>,
    ) -> Result<Self, NetError> {
        if n == 0 {
            return Err(NetError::Shape("state dimension n is 0".into()));
        }
        let expect = |name: &str, got: usize, want: usize| {
            if got == want {
                Ok(())
            } else {
                Err(NetError::Shape(format!(
                    "{name} has {got} entries, expected {want} (n = {n}, h = {h})"
                )))
            }
        };
        expect("K", k.len(), n * n)?;
        expect("W", w.len(), h * n)?;
        expect("U", u_t.len(), h * n)?;
        expect("b", b.len(), h)?;
        for (name, values) in [("K", &k), ("W", &w), ("U", &u_t), ("b", &b)] {
            if values.iter().any(|v| !v.is_finite()) {
                return Err(NetError::NonFinite { name });
            }
        }
        let sigma_b = b.iter().map(|&bi| sigmoid(bi)).collect();
        Ok(Self {
            n,
            h,
            k,
            w,
            u_t,
            b,
            sigma_b,
        })
    }

    /// The linear field `f(z) = -K z` (no hidden units).
    pub fn linear(n: usize, k: Vec<f64>) -> Result<Self, NetError> {
        Self::new(n, 0, k, vec![], vec![], vec![])
    }

    /// The state dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// Number of hidden units h.
    pub fn hidden(&self) -> usize {
        self.h
    }
    /// K, row-major n×n.
    pub fn k(&self) -> &[f64] {
        &self.k
    }
    /// `w_i`, the output weights of hidden unit `i`.
    pub fn w_row(&self, i: usize) -> &[f64] {
        &self.w[i * self.n..(i + 1) * self.n]
    }
    /// `u_i`, the input weights of hidden unit `i`.
    pub fn u_col(&self, i: usize) -> &[f64] {
        &self.u_t[i * self.n..(i + 1) * self.n]
    }
    /// The biases `b` of the hidden units (length h).
    pub fn bias(&self) -> &[f64] {
        &self.b
    }

    #[inline(always)]
    fn activation(&self, i: usize, z: &[f64]) -> f64 {
        let u = self.u_col(i);
        let mut a = self.b[i];
        for c in 0..self.n {
            a += u[c] * z[c];
        }
        a
    }

    /// `out = f(z)`; `z` and `out` have length n.
    #[inline]
    pub fn eval(&self, z: &[f64], out: &mut [f64]) {
        let n = self.n;
        let (z, out) = (&z[..n], &mut out[..n]);
        for (o, row) in out.iter_mut().zip(self.k.chunks_exact(n)) {
            *o = -row.iter().zip(z).map(|(k, x)| k * x).sum::<f64>();
        }
        for i in 0..self.h {
            let s = sigmoid(self.activation(i, z)) - self.sigma_b[i];
            let w = self.w_row(i);
            for r in 0..n {
                out[r] += w[r] * s;
            }
        }
    }

    /// `f(z)` and its Jacobian `J(z) = -K + Σ_i σ'(u_iᵀz + b_i) w_i u_iᵀ` (row-major n×n) in one pass.
    #[inline]
    pub fn eval_with_jacobian(&self, z: &[f64], f: &mut [f64], jac: &mut [f64]) {
        let n = self.n;
        let (z, f, jac) = (&z[..n], &mut f[..n], &mut jac[..n * n]);
        for r in 0..n {
            let mut acc = 0.0;
            for c in 0..n {
                let kk = self.k[r * n + c];
                acc -= kk * z[c];
                jac[r * n + c] = -kk;
            }
            f[r] = acc;
        }
        for i in 0..self.h {
            let sig = sigmoid(self.activation(i, z));
            let s = sig - self.sigma_b[i];
            let d = sig * (1.0 - sig);
            let (w, u) = (self.w_row(i), self.u_col(i));
            for r in 0..n {
                f[r] += w[r] * s;
                let dw = d * w[r];
                for c in 0..n {
                    jac[r * n + c] += dw * u[c];
                }
            }
        }
    }

    /// The Jacobian at `z` for the slopes `d` (one per hidden unit) instead of σ'(·): `-K + Σ d_i w_i u_iᵀ`.
    /// The certificate checks this over the slope box `d ∈ [0, 1/4]^h`.
    pub fn jacobian_at_slopes(&self, d: &[f64], jac: &mut [f64]) {
        let n = self.n;
        for (j, k) in jac[..n * n].iter_mut().zip(&self.k) {
            *j = -k;
        }
        for (i, &di) in d.iter().enumerate().take(self.h) {
            let (w, u) = (self.w_row(i), self.u_col(i));
            for r in 0..n {
                for c in 0..n {
                    jac[r * n + c] += di * w[r] * u[c];
                }
            }
        }
    }

    /// The same hidden units with output weights W = 0 and the given K: the linear field `−Kz`, from which
    /// the network can grow back.
    pub fn with_linear_part_only(&self, k: Vec<f64>) -> Result<Self, NetError> {
        Self::new(
            self.n,
            self.h,
            k,
            vec![0.0; self.h * self.n],
            self.u_t.clone(),
            self.b.clone(),
        )
    }

    /// Number of parameters: n² (K) + 2hn (W, U) + h (b).
    pub fn param_count(&self) -> usize {
        Self::param_count_for(self.n, self.h)
    }
    /// [`ContractingNet::param_count`] for a network of dimension `n` with `h` hidden units.
    pub fn param_count_for(n: usize, h: usize) -> usize {
        n * n + 2 * h * n + h
    }

    /// The parameter vector `θ = [K, W, Uᵀ, b]` (each row-major) used by the fitting code.
    pub fn params(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.param_count());
        p.extend_from_slice(&self.k);
        p.extend_from_slice(&self.w);
        p.extend_from_slice(&self.u_t);
        p.extend_from_slice(&self.b);
        p
    }

    /// The inverse of [`ContractingNet::params`].
    pub fn from_params(n: usize, h: usize, p: &[f64]) -> Result<Self, NetError> {
        if p.len() != Self::param_count_for(n, h) {
            return Err(NetError::Shape(format!(
                "{} parameters, expected {}",
                p.len(),
                Self::param_count_for(n, h)
            )));
        }
        let (k, rest) = p.split_at(n * n);
        let (w, rest) = rest.split_at(h * n);
        let (u, b) = rest.split_at(h * n);
        Self::new(n, h, k.to_vec(), w.to_vec(), u.to_vec(), b.to_vec())
    }

    /// Index ranges of the blocks inside the parameter vector.
    pub fn layout(n: usize, h: usize) -> ParamLayout {
        ParamLayout { n, h }
    }
}

/// Where each block lives in `θ = [K, W, Uᵀ, b]`.
#[derive(Debug, Clone, Copy)]
pub struct ParamLayout {
    /// State dimension n.
    pub n: usize,
    /// Hidden units h.
    pub h: usize,
}

impl ParamLayout {
    /// Index of `K[r][c]`.
    pub fn k(&self, r: usize, c: usize) -> usize {
        r * self.n + c
    }
    /// Index of entry `r` of `w_i`.
    pub fn w(&self, i: usize, r: usize) -> usize {
        self.n * self.n + i * self.n + r
    }
    /// Index of entry `c` of `u_i`.
    pub fn u(&self, i: usize, c: usize) -> usize {
        self.n * self.n + self.h * self.n + i * self.n + c
    }
    /// Index of `b_i`.
    pub fn b(&self, i: usize) -> usize {
        self.n * self.n + 2 * self.h * self.n + i
    }
    /// The first index of the network block (W, U, b): everything after K.
    pub fn network_start(&self) -> usize {
        self.n * self.n
    }
    /// Length of `θ`: [`ContractingNet::param_count_for`] of n and h.
    pub fn len(&self) -> usize {
        ContractingNet::param_count_for(self.n, self.h)
    }
    /// Whether `θ` is empty (only for n = 0 and h = 0).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn example() -> ContractingNet {
        ContractingNet::new(
            3,
            2,
            vec![2.0, 0.3, -0.1, 0.0, 1.5, 0.2, 0.1, -0.4, 1.0],
            vec![0.5, -1.0, 0.2, 0.3, 0.7, -0.6],
            vec![1.2, -0.3, 0.8, -0.5, 0.9, 0.4],
            vec![0.3, -1.7],
        )
        .unwrap()
    }

    #[test]
    fn goal_is_an_equilibrium_exactly() {
        let net = example();
        let mut f = [1.0; 3];
        net.eval(&[0.0; 3], &mut f);
        assert_eq!(f, [0.0; 3]);
        let mut jac = [0.0; 9];
        net.eval_with_jacobian(&[0.0; 3], &mut f, &mut jac);
        assert_eq!(f, [0.0; 3]);
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let net = example();
        let z = [0.4, -0.8, 1.3];
        let (mut f, mut jac) = ([0.0; 3], [0.0; 9]);
        net.eval_with_jacobian(&z, &mut f, &mut jac);
        let mut plain = [0.0; 3];
        net.eval(&z, &mut plain);
        assert_eq!(f, plain);
        let eps = 1e-6;
        for c in 0..3 {
            let (mut zp, mut zm) = (z, z);
            zp[c] += eps;
            zm[c] -= eps;
            let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
            net.eval(&zp, &mut fp);
            net.eval(&zm, &mut fm);
            for r in 0..3 {
                let fd = (fp[r] - fm[r]) / (2.0 * eps);
                assert!(
                    (fd - jac[r * 3 + c]).abs() < 1e-8,
                    "J[{r}][{c}] = {} vs {fd}",
                    jac[r * 3 + c]
                );
            }
        }
    }

    #[test]
    fn params_round_trip_and_serde_validates() {
        let net = example();
        let back = ContractingNet::from_params(3, 2, &net.params()).unwrap();
        assert_eq!(back, net);
        let json = serde_json::to_string(&net).unwrap();
        assert!(!json.contains("sigma_b"), "{json}");
        assert_eq!(serde_json::from_str::<ContractingNet>(&json).unwrap(), net);
        let broken = json.replace("\"h\":2", "\"h\":3");
        assert!(serde_json::from_str::<ContractingNet>(&broken)
            .unwrap_err()
            .to_string()
            .contains("inconsistent"));
    }
}
