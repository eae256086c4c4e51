//! Convex obstacle shapes and their distance functions (signed distance to the surface, and the
//! outward unit normal that is its gradient).

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// One obstacle's geometry, in the model's frame (world units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    /// The paper's point obstacle: distance is `|x - o|`.
    Point {
        /// The point (a 2-number centre gets z = 0).
        center: [f64; 3],
    },
    /// A ball.
    Sphere {
        /// Its centre (a 2-number centre gets z = 0).
        center: [f64; 3],
        /// Its radius (positive).
        radius: f64,
    },
    /// A box with half extents along its own axes, turned by roll, pitch, yaw (ROS convention:
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)`, mapping box axes into the world).
    Box {
        /// Its centre (a 2-number centre gets z = 0).
        center: [f64; 3],
        /// Half its extent along each of its own axes (positive; 2 numbers get z = 1, a prism through the
        /// plane).
        half_size: [f64; 3],
        /// Roll, pitch and yaw in radians.
        rpy: [f64; 3],
    },
}

/// A shape with its rotation precomputed, ready for millions of distance queries.
#[derive(Debug, Clone)]
pub struct Body {
    /// The shape.
    pub shape: Shape,
    center: Vector3<f64>,
    /// World-from-box rotation (identity for points and spheres).
    rotation: Matrix3<f64>,
}

impl Body {
    /// `shape` with its rotation computed.
    pub fn new(shape: Shape) -> Self {
        let (center, rotation) = match &shape {
            Shape::Point { center } | Shape::Sphere { center, .. } => {
                (Vector3::from(*center), Matrix3::identity())
            }
            Shape::Box { center, rpy, .. } => (
                Vector3::from(*center),
                *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix(),
            ),
        };
        Self {
            shape,
            center,
            rotation,
        }
    }

    /// A length that sets the scale of the modulation's Gamma function (radius, smallest half size).
    pub fn size(&self) -> f64 {
        match &self.shape {
            Shape::Point { .. } => 0.0,
            Shape::Sphere { radius, .. } => *radius,
            Shape::Box { half_size, .. } => half_size.iter().copied().fold(f64::INFINITY, f64::min),
        }
    }

    /// Signed distance to the surface (negative inside) and the outward unit normal (the gradient
    /// of the distance; at a box's interior it is the normal of the nearest face).
    pub fn distance(&self, x: &[f64; 3]) -> (f64, [f64; 3]) {
        let p = Vector3::from(*x) - self.center;
        match &self.shape {
            Shape::Point { .. } | Shape::Sphere { .. } => {
                let r = if let Shape::Sphere { radius, .. } = self.shape {
                    radius
                } else {
                    0.0
                };
                let d = p.norm();
                let n = if d > 0.0 { p / d } else { Vector3::x() };
                (d - r, n.into())
            }
            Shape::Box { half_size, .. } => {
                let q = self.rotation.transpose() * p;
                let excess = Vector3::new(
                    q.x.abs() - half_size[0],
                    q.y.abs() - half_size[1],
                    q.z.abs() - half_size[2],
                );
                let outside = excess.map(|e| e.max(0.0));
                let out_norm = outside.norm();
                let local = if out_norm > 0.0 {
                    Vector3::new(
                        outside.x * q.x.signum(),
                        outside.y * q.y.signum(),
                        outside.z * q.z.signum(),
                    ) / out_norm
                } else {
                    let axis = excess.imax();
                    let mut n = Vector3::zeros();
                    n[axis] = if q[axis] >= 0.0 { 1.0 } else { -1.0 };
                    n
                };
                let d = if out_norm > 0.0 {
                    out_norm
                } else {
                    excess.max()
                };
                (d, (self.rotation * local).into())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_distance_and_normal() {
        let b = Body::new(Shape::Sphere {
            center: [1.0, 0.0, 0.0],
            radius: 0.5,
        });
        let (d, n) = b.distance(&[3.0, 0.0, 0.0]);
        assert!((d - 1.5).abs() < 1e-12);
        assert_eq!(n, [1.0, 0.0, 0.0]);
        assert!(b.distance(&[1.1, 0.0, 0.0]).0 < 0.0);
    }

    #[test]
    fn rotated_box_distance_matches_a_numerical_gradient() {
        let b = Body::new(Shape::Box {
            center: [0.2, -0.1, 0.3],
            half_size: [0.1, 0.2, 0.05],
            rpy: [0.3, -0.2, 0.9],
        });
        for x in [
            [0.6, 0.4, 0.1],
            [-0.3, 0.0, 0.5],
            [0.2, -0.1, 0.7],
            [0.21, -0.1, 0.3],
        ] {
            let (d, n) = b.distance(&x);
            for k in 0..3 {
                let mut xp = x;
                let mut xm = x;
                xp[k] += 1e-6;
                xm[k] -= 1e-6;
                let g = (b.distance(&xp).0 - b.distance(&xm).0) / 2e-6;
                assert!((g - n[k]).abs() < 1e-5, "x {x:?} axis {k}: {g} vs {}", n[k]);
            }
            let _ = d;
        }
        // A corner along the box's own diagonal: distance is the norm of the excess.
        let corner = Body::new(Shape::Box {
            center: [0.0; 3],
            half_size: [1.0, 1.0, 1.0],
            rpy: [0.0; 3],
        });
        assert!((corner.distance(&[2.0, 2.0, 2.0]).0 - 3f64.sqrt()).abs() < 1e-12);
        assert!((corner.distance(&[0.5, 0.0, 0.0]).0 + 0.5).abs() < 1e-12);
    }
}
