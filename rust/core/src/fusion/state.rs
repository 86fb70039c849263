//! The paper's filter state (Sect. 5) and the rotation algebra of its Z-Y-X Euler attitude.
//!
//! # State (30, in [`idx`] order)
//!
//! | block | size | meaning |
//! |---|---|---|
//! | `p` | 3 | position of the IMU, world frame, m (O is at `p - R lever_arm`) |
//! | `v` | 3 | velocity of the IMU, world frame, m/s |
//! | `att` | 3 | attitude as Z-Y-X Euler angles (roll, pitch, yaw), rad (`world_from_body = Rz Ry Rx`) |
//! | `w` | 3 | angular rate, body frame, rad/s |
//! | `a` | 3 | acceleration of the IMU (gravity excluded), world frame, m/s² |
//! | `bg` | 3 | gyro biases, body frame, rad/s |
//! | `ba` | 3 | accelerometer biases, body frame, m/s² |
//! | `sgz` | 1 | scale error of the body z gyro (`gyro_z = (1 + sgz) w_z + bg_z`) |
//! | `sox`, `soz` | 2 | odometry scale errors on body x and z (`odo_x = (1 + sox) v_x`) |
//! | `cp`, `catt` | 6 | a clone of (`p`, `att`) at the previous camera image, for VME's relative motion |
//!
//! The filter tracks the IMU's point, where the accelerometers measure, so that their model needs no
//! angular acceleration; odometry, VME, position fixes and the motion constraints, which are about O
//! (or a GNSS antenna), are transferred through the lever arm (`lever_arm`, body frame). With the
//! IMU away from O, pitching over a sharp edge moves the two points differently by centimetres per
//! second. IMU readings are rotated into the body frame on arrival (`ModelParams::imu_rotation`,
//! `body_from_imu`), so the biases and the scale error are the body-frame gyro's and accelerometer's.

use crate::geometry::hat;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Indices of the state blocks.
pub mod idx {
    /// Position, 3.
    pub const P: usize = 0;
    /// Velocity, 3.
    pub const V: usize = 3;
    /// Attitude (roll, pitch, yaw), 3.
    pub const ATT: usize = 6;
    /// Angular rate (body), 3.
    pub const W: usize = 9;
    /// Acceleration (world), 3.
    pub const A: usize = 12;
    /// Gyro biases, 3.
    pub const BG: usize = 15;
    /// Accelerometer biases, 3.
    pub const BA: usize = 18;
    /// z-gyro scale error, 1.
    pub const SGZ: usize = 21;
    /// Odometry scale error on x, 1.
    pub const SOX: usize = 22;
    /// Odometry scale error on z, 1.
    pub const SOZ: usize = 23;
    /// Clone of the position at the previous image, 3.
    pub const CP: usize = 24;
    /// Clone of the attitude at the previous image, 3.
    pub const CATT: usize = 27;
    /// State dimension.
    pub const N: usize = 30;
}

pub(crate) fn v3(x: &DVector<f64>, i: usize) -> Vector3<f64> {
    Vector3::new(x[i], x[i + 1], x[i + 2])
}

pub(crate) fn put3(m: &mut DMatrix<f64>, r: usize, c: usize, b: &Matrix3<f64>) {
    m.view_mut((r, c), (3, 3)).copy_from(b);
}

/// Elementary rotations and their derivatives.
fn rx(a: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    let (s, c) = a.sin_cos();
    (
        Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
        Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s),
    )
}
fn ry(a: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    let (s, c) = a.sin_cos();
    (
        Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
        Matrix3::new(-s, 0.0, c, 0.0, 0.0, 0.0, -c, 0.0, -s),
    )
}
fn rz(a: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    let (s, c) = a.sin_cos();
    (
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
        Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0),
    )
}

/// `world_from_body` of Z-Y-X Euler angles `(roll, pitch, yaw)`.
pub fn rotation(att: &Vector3<f64>) -> Matrix3<f64> {
    rz(att.z).0 * ry(att.y).0 * rx(att.x).0
}

/// `R(att)^T u` and its Jacobian with respect to `att` (3x3).
pub fn rotate_back(att: &Vector3<f64>, u: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let (x, dx) = rx(att.x);
    let (y, dy) = ry(att.y);
    let (z, dz) = rz(att.z);
    let (xt, yt, zt) = (x.transpose(), y.transpose(), z.transpose());
    let zu = zt * u;
    let yzu = yt * zu;
    let mut j = Matrix3::zeros();
    j.set_column(0, &(dx.transpose() * yzu));
    j.set_column(1, &(xt * (dy.transpose() * zu)));
    j.set_column(2, &(xt * (yt * (dz.transpose() * u))));
    (xt * yzu, j)
}

/// `R(att) u` and its Jacobian with respect to `att` (3x3).
pub fn rotate(att: &Vector3<f64>, u: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let (x, dx) = rx(att.x);
    let (y, dy) = ry(att.y);
    let (z, dz) = rz(att.z);
    let xu = x * u;
    let yxu = y * xu;
    let mut j = Matrix3::zeros();
    j.set_column(0, &(z * (y * (dx * u))));
    j.set_column(1, &(z * (dy * xu)));
    j.set_column(2, &(dz * yxu));
    (z * yxu, j)
}

/// The Euler-rate matrix `E(att)`: `d att / dt = E w` (body rates `w`), Z-Y-X.
pub fn euler_rate_matrix(att: &Vector3<f64>) -> Matrix3<f64> {
    let (sr, cr) = att.x.sin_cos();
    let (sp, cp) = att.y.sin_cos();
    let tp = sp / cp;
    Matrix3::new(1.0, sr * tp, cr * tp, 0.0, cr, -sr, 0.0, sr / cp, cr / cp)
}

/// `d (E(att) w) / d att` (3x3; the yaw column is zero).
pub fn euler_rate_jacobian(att: &Vector3<f64>, w: &Vector3<f64>) -> Matrix3<f64> {
    let (sr, cr) = att.x.sin_cos();
    let (sp, cp) = att.y.sin_cos();
    let tp = sp / cp;
    let c2 = cp * cp;
    let k = sr * w.y + cr * w.z;
    Matrix3::new(
        cr * tp * w.y - sr * tp * w.z,
        k / c2,
        0.0,
        -sr * w.y - cr * w.z,
        0.0,
        0.0,
        cr / cp * w.y - sr / cp * w.z,
        k * sp / c2,
        0.0,
    )
}

/// The inverse Euler-rate matrix: `w = E^-1 d att / dt`.
pub fn euler_rate_inverse(att: &Vector3<f64>) -> Matrix3<f64> {
    let (sr, cr) = att.x.sin_cos();
    let (sp, cp) = att.y.sin_cos();
    Matrix3::new(1.0, 0.0, -sp, 0.0, cr, sr * cp, 0.0, -sr, cr * cp)
}

/// SO(3) log as a rotation vector.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
    rot.scaled_axis()
}

/// The inverse right Jacobian of SO(3) at rotation vector `phi`.
pub fn right_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let th = phi.norm();
    let k = hat(phi);
    let c = if th < 1e-4 {
        1.0 / 12.0 + th * th / 720.0
    } else {
        1.0 / (th * th) - (1.0 + th.cos()) / (2.0 * th * th.sin())
    };
    Matrix3::identity() + 0.5 * k + c * k * k
}
