//! [`Point`]: one state of any dimension cdsp handles, on the stack.
//!
//! A state of dimension n ≤ [`MAX_DIM`] is stored in the first n numbers of a fixed-size vector whose other
//! numbers are zero. The padding keeps every state one `Copy` type (no allocation per sample) and keeps
//! vector arithmetic, norms and distances meaning the same as in n dimensions, as long as nothing writes beyond n.

use crate::dim::MAX_DIM;
use nalgebra::{SVector, Vector3};

/// A state padded with zeros beyond its dimension (see the module documentation).
pub type Point = SVector<f64, MAX_DIM>;

/// The point whose first numbers are `coords` (at most [`MAX_DIM`]; extra numbers are an error of the caller's
/// dimension check, so they are cut here rather than silently wrapped).
pub fn padded(coords: &[f64]) -> Point {
    let mut p = Point::zeros();
    for (dst, src) in p.iter_mut().zip(coords) {
        *dst = *src;
    }
    p
}

/// A 3-D (or 2-D, `z == 0`) position as a point.
pub fn from_xyz(v: Vector3<f64>) -> Point {
    padded(v.as_slice())
}

/// The first three numbers of a point: its position when the state is Cartesian.
pub fn xyz(p: &Point) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padding_is_zero_and_positions_round_trip() {
        let p = padded(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(&p.as_slice()[..4], &[1.0, 2.0, 3.0, 4.0]);
        assert!(p.as_slice()[4..].iter().all(|&x| x == 0.0));
        let v = Vector3::new(0.4, -0.1, 1.2);
        assert_eq!(xyz(&from_xyz(v)), v);
        assert_eq!(from_xyz(v).norm(), v.norm());
    }
}
