//! Savitzky–Golay smoothing on non-uniform time stamps.
//!
//! Kinect streams jitter (30 Hz nominal, a few ms either way) and lose frames, so the classic
//! fixed-coefficient filter would assume a spacing the data does not have. Instead, every sample is
//! replaced by the value at its own time of the least-squares polynomial of degree `order` fitted, in
//! time, to the `window` samples around it. On uniform stamps this is exactly the classic filter; at the
//! ends the window is shifted inwards (not shrunk), which is scipy's `mode="interp"`. A polynomial of
//! degree `<= order` is therefore reproduced exactly everywhere, whatever the spacing. Each coordinate
//! is fitted on its own (one right-hand side of the same least-squares problem), in any dimension `D`.

#[cfg(test)]
use nalgebra::Vector3;
use nalgebra::{DMatrix, SVector};
use rayon::prelude::*;

pub use formats::ingest_record::settings::{SavitzkyGolay, MAX_ORDER};

/// Smooths `values` sampled at strictly increasing `times_s` with the window `sg`; needs at least
/// `sg.window` samples (the caller checks, see [`super::Smoothing::min_samples`]).
pub fn smooth<const D: usize>(
    sg: &SavitzkyGolay,
    times_s: &[f64],
    values: &[SVector<f64, D>],
) -> Vec<SVector<f64, D>> {
    let n = values.len();
    debug_assert_eq!(times_s.len(), n);
    if n < sg.window {
        return values.to_vec();
    }
    let half = sg.window / 2;
    let cols = sg.order + 1;
    // One least-squares fit per sample: the pipeline's largest cost on a long track, split over
    // the cores (collected in order, so the result does not depend on how).
    (0..n)
        .into_par_iter()
        .map(|i| {
            let start = i.saturating_sub(half).min(n - sg.window);
            let idx = start..start + sg.window;
            let tc = times_s[i];
            // Scale time to about [-1, 1] over the window so the Vandermonde matrix stays well conditioned.
            let scale = 0.5 * (times_s[idx.end - 1] - times_s[idx.start]);
            let a = DMatrix::from_fn(sg.window, cols, |r, c| {
                ((times_s[start + r] - tc) / scale).powi(c as i32)
            });
            let y = DMatrix::from_fn(sg.window, D, |r, c| values[start + r][c]);
            // The fitted polynomial evaluated at tc is its constant coefficient.
            let coeffs = a
                .svd(true, true)
                .solve(&y, 1e-12)
                .unwrap_or_else(|_| DMatrix::zeros(cols, D));
            SVector::from_fn(|c, _| coeffs[(0, c)])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Stamps with 30 Hz jitter and a dropped frame, as Kinect gives them.
    fn uneven_times() -> Vec<f64> {
        let mut t = 0.0;
        (0..40)
            .map(|i| {
                let v = t;
                t += 1.0 / 30.0
                    + 0.004 * ((i * 7 % 5) as f64 - 2.0) / 2.0
                    + if i == 17 { 1.0 / 30.0 } else { 0.0 };
                v
            })
            .collect()
    }

    #[test]
    fn reproduces_polynomials_of_its_order_on_uneven_stamps() {
        let times = uneven_times();
        let cubic = |t: f64| {
            Vector3::new(
                1.0 - 2.0 * t + 3.0 * t * t - 4.0 * t.powi(3),
                0.5 * t.powi(3),
                -t,
            )
        };
        let values: Vec<_> = times.iter().map(|&t| cubic(t)).collect();
        let smoothed = smooth(&SavitzkyGolay::new(9, 3).unwrap(), &times, &values);
        for (i, (s, v)) in smoothed.iter().zip(&values).enumerate() {
            assert!((s - v).norm() < 1e-10, "sample {i}: {s:?} vs {v:?}");
        }
    }

    #[test]
    fn does_not_reproduce_higher_degrees() {
        // The exactness above is not vacuous: a quartic is changed by a cubic filter.
        let times = uneven_times();
        let values: Vec<_> = times
            .iter()
            .map(|&t| Vector3::new(t.powi(4) * 50.0, 0.0, 0.0))
            .collect();
        let smoothed = smooth(&SavitzkyGolay::new(9, 3).unwrap(), &times, &values);
        let worst = smoothed
            .iter()
            .zip(&values)
            .map(|(s, v)| (s - v).norm())
            .fold(0.0, f64::max);
        assert!(worst > 1e-6, "{worst}");
    }

    #[test]
    fn equals_the_classic_coefficients_on_uniform_stamps() {
        // Window 5, order 2: (-3, 12, 17, 12, -3) / 35 (Savitzky & Golay 1964, table I).
        let times: Vec<f64> = (0..5).map(|i| i as f64 * 0.1).collect();
        // The centre output for a unit impulse at k is the filter's coefficient k.
        let unit = |k: usize| {
            let mut v = [Vector3::zeros(); 5];
            v[k].x = 1.0;
            smooth(&SavitzkyGolay::new(5, 2).unwrap(), &times, &v)[2].x
        };
        let expected = [-3.0, 12.0, 17.0, 12.0, -3.0].map(|c| c / 35.0);
        for (k, e) in expected.iter().enumerate() {
            assert!(
                (unit(k) - e).abs() < 1e-12,
                "coefficient {k}: {} vs {e}",
                unit(k)
            );
        }
    }
}
