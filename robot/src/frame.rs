//! The similarity transform that maps the learned model's paths (person / Kinect frame) into a robot's base
//! frame: `p_robot = scale · R · p_person + t`, loadable from TOML (`robot_from_person.toml`):
//!
//! ```toml
//! translation = [0.6, 0.35, 0.05]   # metres, in the robot base frame
//! scale = 0.8                        # optional, default 1
//! [rotation]                         # optional (no rotation); exactly one of:
//! rpy = [0.0, 0.0, 1.5708]           #   URDF roll-pitch-yaw (rad), R = Rz(y) Ry(p) Rx(r)
//! # quaternion = [w, x, y, z]        #   unit quaternion
//! # matrix = [[1,0,0],[0,1,0],[0,0,1]]  # rows of a rotation matrix
//! ```
//!
//! A quaternion that is not unit, or a matrix that is not orthonormal with determinant +1 (a shear, a scale or a
//! mirror hidden in the rotation), is rejected as "not a rigid transform" rather than silently re-normalised: it
//! almost always means the file was written for another convention.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Point3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use serde::Deserialize;

/// How far from orthonormal (or unit) an entered rotation may be: a rotation typed with 6 decimals passes.
const RIGID_TOLERANCE: f64 = 1e-5;

/// Why a frame file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The file could not be read.
    #[error("cannot read frame file {path}: {source}")]
    Read {
        /// The frame file.
        path: PathBuf,
        /// What reading it reported.
        source: std::io::Error,
    },
    /// The text is not valid frame TOML: a syntax error, an unknown or missing key, a non-finite number, or
    /// not exactly one rotation form under `[rotation]`.
    #[error("frame file {path}: {message}")]
    Parse {
        /// The frame file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The numbers do not describe a rotation and positive scale: a quaternion that is not unit, a matrix that
    /// is not orthonormal or is a mirror, a scale that is not positive.
    #[error("frame file {path}: not a rigid transform: {reason}")]
    NotRigid {
        /// The frame file.
        path: PathBuf,
        /// Which value is off, and by how much.
        reason: String,
    },
}

/// `p ↦ scale · rotation · p + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Person frame axes to robot base frame axes.
    pub rotation: UnitQuaternion<f64>,
    /// Added after rotating and scaling, in metres in the robot base frame.
    pub translation: Vector3<f64>,
    /// Uniform scale applied to person-frame positions (positive; 1 keeps distances).
    pub scale: f64,
}

impl Default for Frame {
    fn default() -> Self {
        Self::identity()
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameFile {
    translation: [f64; 3],
    #[serde(default = "one")]
    scale: f64,
    /// Absent: no rotation.
    rotation: Option<RotationFile>,
}

fn one() -> f64 {
    1.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotationFile {
    rpy: Option<[f64; 3]>,
    quaternion: Option<[f64; 4]>,
    matrix: Option<[[f64; 3]; 3]>,
}

impl Frame {
    /// The frame that maps every point to itself (no rotation, no translation, scale 1).
    pub fn identity() -> Self {
        Self {
            rotation: UnitQuaternion::identity(),
            translation: Vector3::zeros(),
            scale: 1.0,
        }
    }

    /// Maps a position.
    pub fn apply(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.scale * (self.rotation * p.coords) + self.translation)
    }

    /// Maps a velocity or displacement (no translation).
    pub fn apply_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.scale * (self.rotation * v)
    }

    /// Reads a frame file.
    pub fn load(path: &Path) -> Result<Self, FrameError> {
        let text = std::fs::read_to_string(path).map_err(|source| FrameError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses frame TOML; `path` only names the source in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, FrameError> {
        let parse = |message: String| FrameError::Parse {
            path: path.to_path_buf(),
            message,
        };
        let not_rigid = |reason: String| FrameError::NotRigid {
            path: path.to_path_buf(),
            reason,
        };
        let file: FrameFile = toml::from_str(text).map_err(|e| parse(e.to_string()))?;
        if !file.translation.iter().all(|v| v.is_finite()) {
            return Err(parse(
                "translation must be three finite numbers (metres)".into(),
            ));
        }
        if !(file.scale.is_finite() && file.scale > 0.0) {
            return Err(not_rigid(format!(
                "scale {} must be a positive number",
                file.scale
            )));
        }
        let r = file.rotation.unwrap_or(RotationFile {
            rpy: Some([0.0; 3]),
            quaternion: None,
            matrix: None,
        });
        let rotation = match (r.rpy, r.quaternion, r.matrix) {
            (Some(rpy), None, None) => {
                if !rpy.iter().all(|v| v.is_finite()) {
                    return Err(parse(
                        "rotation.rpy must be three finite numbers (rad)".into(),
                    ));
                }
                UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2])
            }
            (None, Some([w, x, y, z]), None) => {
                let q = Quaternion::new(w, x, y, z);
                let norm = q.norm();
                if (norm - 1.0).abs() > RIGID_TOLERANCE || norm.is_nan() {
                    return Err(not_rigid(format!(
                        "quaternion [w, x, y, z] = [{w}, {x}, {y}, {z}] has norm {norm}, not 1"
                    )));
                }
                UnitQuaternion::new_normalize(q)
            }
            (None, None, Some(rows)) => {
                let m = Matrix3::from_fn(|i, j| rows[i][j]);
                let off = (m.transpose() * m - Matrix3::identity()).abs().max();
                if off > RIGID_TOLERANCE || off.is_nan() {
                    return Err(not_rigid(format!(
                        "rotation matrix is not orthonormal (|RᵀR − I| reaches {off:.3e})"
                    )));
                }
                let det = m.determinant();
                if det < 0.0 {
                    return Err(not_rigid(format!(
                        "rotation matrix has determinant {det:.6} (a mirror, not a rotation)"
                    )));
                }
                // The nearest exact rotation, so tiny rounding in the file does not leak into every mapped point.
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&m))
            }
            _ => {
                return Err(parse(
                    "[rotation] needs exactly one of rpy, quaternion or matrix".into(),
                ))
            }
        };
        Ok(Self {
            rotation,
            translation: Vector3::from(file.translation),
            scale: file.scale,
        })
    }
}
