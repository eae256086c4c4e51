//! Helpers shared by the unit tests.

/// The n×n Jacobian of `fun` at `z` by central differences (row-major).
pub fn central<F: Fn(&[f64], &mut [f64])>(fun: F, z: &[f64], n: usize) -> Vec<f64> {
    let eps = 1e-6;
    let mut jac = vec![0.0; n * n];
    for c in 0..n {
        let (mut zp, mut zm) = (z.to_vec(), z.to_vec());
        zp[c] += eps;
        zm[c] -= eps;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        fun(&zp, &mut fp);
        fun(&zm, &mut fm);
        for r in 0..n {
            jac[r * n + c] = (fp[r] - fm[r]) / (2.0 * eps);
        }
    }
    jac
}
