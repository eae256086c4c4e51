//! Velocities by finite differences that respect uneven time steps.
//!
//! Interior samples use the three-point non-uniform central difference
//! `v_i = -h2/(h1(h1+h2)) x_{i-1} + (h2-h1)/(h1 h2) x_i + h1/(h2(h1+h2)) x_{i+1}`
//! (`h1 = t_i - t_{i-1}`, `h2 = t_{i+1} - t_i`), the derivative at `t_i` of the parabola through the three
//! points; with equal steps it is the familiar `(x_{i+1} - x_{i-1}) / 2h`. The first and last samples use
//! the one-sided three-point formula of the same parabola, so every velocity is exact for quadratics and
//! second-order accurate. Each coordinate is differenced on its own, in any dimension `D`.

use nalgebra::SVector;
#[cfg(test)]
use nalgebra::Vector3;

/// Velocities of `x` sampled at strictly increasing `times_s`. Two samples give the single slope;
/// fewer give zero (the pipeline never produces demonstrations that short).
pub fn central_differences<const D: usize>(
    times_s: &[f64],
    x: &[SVector<f64, D>],
) -> Vec<SVector<f64, D>> {
    let n = x.len();
    match n {
        0 => return Vec::new(),
        1 => return vec![SVector::zeros()],
        2 => {
            let v = (x[1] - x[0]) / (times_s[1] - times_s[0]);
            return vec![v, v];
        }
        _ => {}
    }
    let parabola = |a: usize| {
        // Derivative weights at the three nodes a, a+1, a+2, evaluated at node `at` (0, 1 or 2).
        let (h1, h2) = (times_s[a + 1] - times_s[a], times_s[a + 2] - times_s[a + 1]);
        move |at: usize| -> SVector<f64, D> {
            let (w0, w1, w2) = match at {
                0 => (
                    -(2.0 * h1 + h2) / (h1 * (h1 + h2)),
                    (h1 + h2) / (h1 * h2),
                    -h1 / (h2 * (h1 + h2)),
                ),
                1 => (
                    -h2 / (h1 * (h1 + h2)),
                    (h2 - h1) / (h1 * h2),
                    h1 / (h2 * (h1 + h2)),
                ),
                _ => (
                    h2 / (h1 * (h1 + h2)),
                    -(h1 + h2) / (h1 * h2),
                    (h1 + 2.0 * h2) / (h2 * (h1 + h2)),
                ),
            };
            x[a] * w0 + x[a + 1] * w1 + x[a + 2] * w2
        }
    };
    let mut v = Vec::with_capacity(n);
    v.push(parabola(0)(0));
    v.extend((1..n - 1).map(|i| parabola(i - 1)(1)));
    v.push(parabola(n - 3)(2));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_quadratics_on_uneven_stamps() {
        let times = [0.0, 0.031, 0.07, 0.098, 0.2, 0.23, 0.271];
        let x: Vec<_> = times
            .iter()
            .map(|&t| Vector3::new(3.0 * t * t - t + 2.0, -5.0 * t * t, 7.0))
            .collect();
        let v = central_differences(&times, &x);
        for (i, &t) in times.iter().enumerate() {
            let exact = Vector3::new(6.0 * t - 1.0, -10.0 * t, 0.0);
            assert!(
                (v[i] - exact).norm() < 1e-10,
                "sample {i}: {:?} vs {exact:?}",
                v[i]
            );
        }
    }

    #[test]
    fn second_order_for_smooth_motion_on_jittered_stamps() {
        // Halving the step must shrink the error about four times (second order), ends included.
        let error = |h: f64| {
            let times: Vec<f64> = (0..60)
                .map(|i| i as f64 * h + if i % 2 == 1 { 0.3 * h } else { 0.0 })
                .collect();
            let x: Vec<_> = times
                .iter()
                .map(|&t| Vector3::new(t.sin(), (2.0 * t).cos(), 0.0))
                .collect();
            let v = central_differences(&times, &x);
            times
                .iter()
                .zip(&v)
                .map(|(&t, v)| (v - Vector3::new(t.cos(), -2.0 * (2.0 * t).sin(), 0.0)).norm())
                .fold(0.0, f64::max)
        };
        let ratio = error(0.02) / error(0.01);
        assert!((3.0..5.0).contains(&ratio), "error ratio {ratio}");
    }

    #[test]
    fn short_series() {
        assert!(central_differences::<3>(&[], &[]).is_empty());
        assert_eq!(
            central_differences(&[1.0], &[Vector3::x()]),
            vec![Vector3::zeros()]
        );
        let v = central_differences(&[0.0, 0.5], &[Vector3::zeros(), Vector3::x()]);
        assert_eq!(v, vec![Vector3::new(2.0, 0.0, 0.0); 2]);
    }
}
