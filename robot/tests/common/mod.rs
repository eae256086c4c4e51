//! Shared by the robot tests: the DH model of docs/robot.md ("Baxter facts"), written independently of the URDF code, and seeded
//! random configurations.

#![allow(dead_code)] // each test binary uses its own subset

use nalgebra::{Isometry3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::baxter::Side;
use robot::Chain;

const PI_2: f64 = std::f64::consts::FRAC_PI_2;
pub const DH_D: [f64; 7] = [0.27035, 0.0, 0.36442, 0.0, 0.37429, 0.0, 0.229525];
pub const DH_A: [f64; 7] = [0.069, 0.0, 0.069, 0.0, 0.010, 0.0, 0.0];
pub const DH_ALPHA: [f64; 7] = [-PI_2, PI_2, -PI_2, PI_2, -PI_2, PI_2, 0.0];
pub const DH_OFFSET: [f64; 7] = [0.0, PI_2, 0.0, 0.0, 0.0, 0.0, 0.0];

/// Base -> arm mount -> s0 joint frame (the DH frame 0), from docs/robot.md.
// The mount yaw is Rethink's 0.7854, not pi/4: the facts, not the constant.
#[allow(clippy::approx_constant)]
pub fn dh_base(side: Side) -> Matrix4<f64> {
    let (y, yaw) = match side {
        Side::Left => (0.219645, 0.7854),
        Side::Right => (-0.219645, -0.7854),
    };
    let mount = Isometry3::from_parts(
        Translation3::new(0.024645, y, 0.118588),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    );
    let s0 = Isometry3::translation(0.055695, 0.0, 0.011038);
    (mount * s0).to_homogeneous()
}

/// Hand frame (DH frame 7) in the base frame: product of A_i = Rz(θ+off) Tz(d) Tx(a) Rx(α).
pub fn dh_hand(side: Side, q: &[f64]) -> Matrix4<f64> {
    let mut t = dh_base(side);
    for i in 0..7 {
        let (st, ct) = (q[i] + DH_OFFSET[i]).sin_cos();
        let (sa, ca) = DH_ALPHA[i].sin_cos();
        #[rustfmt::skip]
        let a = Matrix4::new(
            ct, -st * ca,  st * sa, DH_A[i] * ct,
            st,  ct * ca, -ct * sa, DH_A[i] * st,
            0.0,      sa,       ca, DH_D[i],
            0.0,     0.0,      0.0, 1.0,
        );
        t *= a;
    }
    t
}

pub fn position(m: &Matrix4<f64>) -> Point3<f64> {
    Point3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)])
}

pub fn iso_position(p: &Isometry3<f64>) -> Point3<f64> {
    Point3::from(p.translation.vector)
}

/// Uniform random configurations within the chain's joint limits (seeded).
pub fn random_configs(chain: &Chain, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            chain
                .joints()
                .iter()
                .map(|j| rng.random_range(j.limits.lower..=j.limits.upper))
                .collect()
        })
        .collect()
}

pub fn workspace_root() -> std::path::PathBuf {
    testkit::workspace_root()
}

/// Rethink's published Baxter URDF, a fixture outside the repository (`None`, with a visible SKIPPED line,
/// on a clone without `../shared`).
pub fn rethink_urdf_path(test: &str) -> Option<std::path::PathBuf> {
    testkit::shared_fixture(test, "baxter_common/baxter.urdf")
}

pub fn unit_z() -> Vector3<f64> {
    Vector3::z()
}
