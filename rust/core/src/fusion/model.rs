//! The paper's state and sensor models (Sect. 5), for the Extended Information Filter.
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
//! | `bg` | 3 | gyro biases, rad/s |
//! | `ba` | 3 | accelerometer biases, m/s² |
//! | `sgz` | 1 | scale error of the z gyro (`gyro_z = (1 + sgz) w_z + bg_z`) |
//! | `sox`, `soz` | 2 | odometry scale errors on body x and z (`odo_x = (1 + sox) v_x`) |
//! | `cp`, `catt` | 6 | a clone of (`p`, `att`) at the previous camera image, for VME's relative motion |
//!
//! The filter tracks the IMU's point, where the accelerometers measure, so that their model needs no
//! angular acceleration; odometry, VME and position fixes, which are about O, are transferred through
//! the lever arm (`lever_arm`, body frame). With the IMU away from O, pitching over a sharp edge
//! moves the two points differently by centimetres per second.
//!
//! # Prediction
//!
//! `p, v` integrate `a` (constant over a step), `att` integrates `w` through the Euler-rate matrix
//! `E(att)`; the rates, accelerations, biases and scale errors are first-order Gauss-Markov processes
//! `x(t + dt) = exp(-dt / tau) x(t) + w`, `Var w = sigma² (1 - exp(-2 dt / tau))` (`sigma` the
//! stationary standard deviation), the paper's choice; the biases revert to their configured means
//! (`gyro_bias_mean`, `accel_bias_mean`: the turn-on biases; zero by default), the rest to zero. Small white noise densities on `p, v, att`
//! account for what the discretisation neglects. The clone is constant, except in the first
//! prediction after a camera image, where it is overwritten by the pose at the image time (a delayed
//! state: the old clone is marginalised out, the new one is exactly correlated with the pose).
//!
//! # Sensors
//!
//! - IMU: gyros `w + bg` (z with the scale error) and accelerometers `R^T (a + g e_z) + ba`, as two
//!   updates so that the accelerometers' impact spikes can be gated without losing the gyros.
//! - Inclinometer: roll and pitch.
//! - 3D-Odometry: velocity of O in the body frame from one cycle's increments, with the scale errors on
//!   x and z, and the yaw rate. Variance grows in proportion to the acceleration (translation) and to
//!   the angular rate (yaw), the paper's choices.
//! - VME: the relative motion `body_prev_from_body_curr` between the clone and the current pose, as
//!   a translation and a rotation vector, weighted by VME's 6x6 covariance.
//! - Position fixes (e.g. ground truth or GNSS), linear in `p`.

use super::MeasurementModel;
use crate::geometry::{hat, wrap_angle};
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

/// A first-order Gauss-Markov process: time constant `tau_s` (s) and stationary standard deviation
/// `sigma` (in the state's unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    pub tau_s: f64,
    pub sigma: f64,
}

impl GaussMarkov {
    /// Transition factor and discrete noise variance over `dt`.
    pub fn discrete(&self, dt: f64) -> (f64, f64) {
        let phi = (-dt / self.tau_s).exp();
        (phi, self.sigma * self.sigma * (1.0 - phi * phi))
    }
}

/// The process model and the sensors' noise, every number configurable.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParams {
    /// Angular rates.
    pub rate: GaussMarkov,
    /// Accelerations.
    pub accel: GaussMarkov,
    /// Gyro biases.
    pub gyro_bias: GaussMarkov,
    /// Accelerometer biases.
    pub accel_bias: GaussMarkov,
    /// z-gyro scale error.
    pub gyro_scale: GaussMarkov,
    /// Odometry scale errors (x and z).
    pub odometry_scale: GaussMarkov,
    /// White noise densities on position (m²/s), velocity (m²/s³) and attitude (rad²/s).
    pub position_noise: f64,
    pub velocity_noise: f64,
    pub attitude_noise: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Gyro white noise, rad/s (standard deviation per sample).
    pub gyro_sigma: f64,
    /// Accelerometer white noise, m/s² (per sample).
    pub accel_sigma: f64,
    /// Inclinometer noise, rad.
    pub inclinometer_sigma: f64,
    /// Odometry velocity noise floor, m/s.
    pub odometry_sigma: f64,
    /// Odometry velocity variance per unit acceleration, (m/s)² per m/s².
    pub odometry_accel_gain: f64,
    /// Odometry velocity variance per unit angular rate, (m/s)² per rad/s: 3D-Odometry's errors
    /// concentrate where the chassis turns and articulates (an extension of the paper's model).
    pub odometry_rate_gain: f64,
    /// Odometry yaw-rate noise floor, rad/s.
    pub odometry_yaw_sigma: f64,
    /// Odometry yaw-rate variance per unit angular rate, (rad/s)² per rad/s.
    pub odometry_yaw_gain: f64,
    /// Position of the IMU relative to O in the body frame, m (the lever arm).
    pub lever_arm: Vector3<f64>,
    /// The values the gyro and accelerometer biases revert to, rad/s and m/s² (the turn-on biases,
    /// for example from a static initialisation): a Gauss-Markov bias is `mean + b` with `b`
    /// zero-mean. Zero by default; a large real bias with a zero mean would be pulled towards zero
    /// at `|b| / tau` (EuRoC's ADIS16448: 0.077 rad/s on one axis, 8e-5 rad/s per second at 1000 s).
    pub gyro_bias_mean: Vector3<f64>,
    pub accel_bias_mean: Vector3<f64>,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            rate: GaussMarkov {
                tau_s: 0.5,
                sigma: 0.5,
            },
            accel: GaussMarkov {
                tau_s: 0.05,
                sigma: 5.0,
            },
            gyro_bias: GaussMarkov {
                tau_s: 1000.0,
                sigma: 0.01,
            },
            accel_bias: GaussMarkov {
                tau_s: 1000.0,
                sigma: 0.03,
            },
            gyro_scale: GaussMarkov {
                tau_s: 1000.0,
                sigma: 0.02,
            },
            odometry_scale: GaussMarkov {
                tau_s: 5.0,
                sigma: 0.05,
            },
            position_noise: 1e-6,
            velocity_noise: 1e-4,
            attitude_noise: 1e-6,
            gravity: 9.81,
            gyro_sigma: 5e-3,
            accel_sigma: 2e-2,
            inclinometer_sigma: 2e-3,
            odometry_sigma: 5e-2,
            odometry_accel_gain: 0.1,
            odometry_rate_gain: 0.0,
            odometry_yaw_sigma: 1.5e-2,
            odometry_yaw_gain: 5e-2,
            lever_arm: Vector3::zeros(),
            gyro_bias_mean: Vector3::zeros(),
            accel_bias_mean: Vector3::zeros(),
        }
    }
}

impl ModelParams {
    /// Checks that every number is finite and positive where it must be; names the first that is not.
    pub fn validate(&self) -> Result<(), String> {
        let gm = [
            ("rate", self.rate),
            ("acceleration", self.accel),
            ("gyro_bias", self.gyro_bias),
            ("accel_bias", self.accel_bias),
            ("gyro_scale", self.gyro_scale),
            ("odometry_scale", self.odometry_scale),
        ];
        for (name, g) in gm {
            if !(g.tau_s.is_finite() && g.tau_s > 0.0) {
                return Err(format!(
                    "{name}_tau_s: must be finite and > 0, got {}",
                    g.tau_s
                ));
            }
            if !(g.sigma.is_finite() && g.sigma > 0.0) {
                return Err(format!(
                    "{name}_sigma: must be finite and > 0, got {}",
                    g.sigma
                ));
            }
        }
        let pos = [
            ("position_noise", self.position_noise),
            ("velocity_noise", self.velocity_noise),
            ("attitude_noise", self.attitude_noise),
            ("gyro_sigma", self.gyro_sigma),
            ("accel_sigma", self.accel_sigma),
            ("inclinometer_sigma", self.inclinometer_sigma),
            ("odometry_sigma", self.odometry_sigma),
            ("odometry_yaw_sigma", self.odometry_yaw_sigma),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name}: must be finite and > 0, got {v}"));
            }
        }
        if !self.lever_arm.iter().all(|v| v.is_finite()) {
            return Err("lever_arm_x/y/z: must be finite".into());
        }
        if !self.gyro_bias_mean.iter().all(|v| v.is_finite()) {
            return Err("gyro_bias_mean_x/y/z: must be finite".into());
        }
        if !self.accel_bias_mean.iter().all(|v| v.is_finite()) {
            return Err("accel_bias_mean_x/y/z: must be finite".into());
        }
        for (name, v) in [
            ("gravity", self.gravity),
            ("odometry_accel_gain", self.odometry_accel_gain),
            ("odometry_rate_gain", self.odometry_rate_gain),
            ("odometry_yaw_gain", self.odometry_yaw_gain),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name}: must be finite and >= 0, got {v}"));
            }
        }
        Ok(())
    }
}

fn v3(x: &DVector<f64>, i: usize) -> Vector3<f64> {
    Vector3::new(x[i], x[i + 1], x[i + 2])
}

fn put3(m: &mut DMatrix<f64>, r: usize, c: usize, b: &Matrix3<f64>) {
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
fn euler_rate_jacobian(att: &Vector3<f64>, w: &Vector3<f64>) -> Matrix3<f64> {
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
fn euler_rate_inverse(att: &Vector3<f64>) -> Matrix3<f64> {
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
fn right_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let th = phi.norm();
    let k = hat(phi);
    let c = if th < 1e-4 {
        1.0 / 12.0 + th * th / 720.0
    } else {
        1.0 / (th * th) - (1.0 + th.cos()) / (2.0 * th * th.sin())
    };
    Matrix3::identity() + 0.5 * k + c * k * k
}

/// Standard deviation (m, rad) added to the clone when it is taken: a copy exactly correlated with
/// the pose has a singular covariance, which the information form cannot invert after a short step.
pub const CLONE_JITTER: f64 = 1e-6;

/// One prediction step: the predicted mean, the Jacobian `F` and the process noise `Q` over `dt`.
/// With `clone` the clone blocks take the pose before the step.
pub fn predict(
    p: &ModelParams,
    x: &DVector<f64>,
    dt: f64,
    clone: bool,
) -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    use idx::*;
    let n = N;
    let att = v3(x, ATT);
    let w = v3(x, W);
    let e = euler_rate_matrix(&att);
    let mut xn = x.clone();
    let mut f = DMatrix::<f64>::identity(n, n);
    let mut q = DMatrix::<f64>::zeros(n, n);
    for i in 0..3 {
        xn[P + i] = x[P + i] + x[V + i] * dt + 0.5 * x[A + i] * dt * dt;
        xn[V + i] = x[V + i] + x[A + i] * dt;
        f[(P + i, V + i)] = dt;
        f[(P + i, A + i)] = 0.5 * dt * dt;
        f[(V + i, A + i)] = dt;
        q[(P + i, P + i)] = p.position_noise * dt;
        q[(V + i, V + i)] = p.velocity_noise * dt;
        q[(ATT + i, ATT + i)] = p.attitude_noise * dt;
    }
    let datt = e * w * dt;
    for i in 0..3 {
        xn[ATT + i] = x[ATT + i] + datt[i];
    }
    xn[ATT + 2] = wrap_angle(xn[ATT + 2]);
    let fa = Matrix3::identity() + euler_rate_jacobian(&att, &w) * dt;
    put3(&mut f, ATT, ATT, &fa);
    put3(&mut f, ATT, W, &(e * dt));
    let zero = [0.0; 3];
    let (gbm, abm): ([f64; 3], [f64; 3]) = (p.gyro_bias_mean.into(), p.accel_bias_mean.into());
    let gm = [
        (W, 3, p.rate, &zero),
        (A, 3, p.accel, &zero),
        (BG, 3, p.gyro_bias, &gbm),
        (BA, 3, p.accel_bias, &abm),
        (SGZ, 1, p.gyro_scale, &zero),
        (SOX, 2, p.odometry_scale, &zero),
    ];
    for (start, len, g, mean) in gm {
        let (phi, var) = g.discrete(dt);
        for i in start..start + len {
            let m = mean[i - start];
            xn[i] = m + phi * (x[i] - m);
            f[(i, i)] = phi;
            q[(i, i)] = var;
        }
    }
    if clone {
        for i in 0..3 {
            xn[CP + i] = x[P + i];
            xn[CATT + i] = x[ATT + i];
            f[(CP + i, CP + i)] = 0.0;
            f[(CATT + i, CATT + i)] = 0.0;
            f[(CP + i, P + i)] = 1.0;
            f[(CATT + i, ATT + i)] = 1.0;
            q[(CP + i, CP + i)] = CLONE_JITTER * CLONE_JITTER;
            q[(CATT + i, CATT + i)] = CLONE_JITTER * CLONE_JITTER;
        }
    }
    (xn, f, q)
}

fn diag(values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_row_slice(values))
}

/// Gyros: `w + bg`, the z axis with its scale error `(1 + sgz) w_z + bg_z`.
pub struct Gyro<'a>(pub &'a ModelParams);

impl MeasurementModel for Gyro<'_> {
    fn dim(&self) -> usize {
        3
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        use idx::*;
        let w = v3(x, W);
        let gyro = w + v3(x, BG) + Vector3::new(0.0, 0.0, x[SGZ] * w.z);
        DVector::from_row_slice(&[gyro.x, gyro.y, gyro.z])
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        use idx::*;
        let mut j = DMatrix::zeros(3, N);
        for i in 0..3 {
            j[(i, W + i)] = 1.0;
            j[(i, BG + i)] = 1.0;
        }
        j[(2, W + 2)] += x[SGZ];
        j[(2, SGZ)] = x[W + 2];
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        let g = self.0.gyro_sigma.powi(2);
        diag(&[g, g, g])
    }
}

/// Accelerometers: `R^T (a + g e_z) + ba` (specific force in the body frame).
pub struct Accel<'a>(pub &'a ModelParams);

impl MeasurementModel for Accel<'_> {
    fn dim(&self) -> usize {
        3
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        use idx::*;
        let (f, _) = rotate_back(
            &v3(x, ATT),
            &(v3(x, A) + Vector3::new(0.0, 0.0, self.0.gravity)),
        );
        let acc = f + v3(x, BA);
        DVector::from_row_slice(&[acc.x, acc.y, acc.z])
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        use idx::*;
        let mut j = DMatrix::zeros(3, N);
        for i in 0..3 {
            j[(i, BA + i)] = 1.0;
        }
        let att = v3(x, ATT);
        let (_, ja) = rotate_back(&att, &(v3(x, A) + Vector3::new(0.0, 0.0, self.0.gravity)));
        put3(&mut j, 0, ATT, &ja);
        put3(&mut j, 0, A, &rotation(&att).transpose());
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        let a = self.0.accel_sigma.powi(2);
        diag(&[a, a, a])
    }
}

/// Inclinometer: `[roll, pitch]`.
pub struct Inclinometer<'a>(pub &'a ModelParams);

impl MeasurementModel for Inclinometer<'_> {
    fn dim(&self) -> usize {
        2
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        DVector::from_row_slice(&[x[idx::ATT], x[idx::ATT + 1]])
    }
    fn jacobian(&self, _: &DVector<f64>) -> DMatrix<f64> {
        let mut j = DMatrix::zeros(2, idx::N);
        j[(0, idx::ATT)] = 1.0;
        j[(1, idx::ATT + 1)] = 1.0;
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        let s = self.0.inclinometer_sigma.powi(2);
        diag(&[s, s])
    }
    fn residual(&self, z: &DVector<f64>, hx: &DVector<f64>) -> DVector<f64> {
        (z - hx).map(wrap_angle)
    }
}

/// 3D-Odometry: `[v_x, v_y, v_z, yaw rate]`, the velocity of O in the body frame and the rate of the
/// heading over one odometry cycle.
pub struct Odometry<'a>(pub &'a ModelParams);

impl MeasurementModel for Odometry<'_> {
    fn dim(&self) -> usize {
        4
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        use idx::*;
        let att = v3(x, ATT);
        let w = v3(x, W);
        let (vi, _) = rotate_back(&att, &v3(x, V));
        let vb = vi - w.cross(&self.0.lever_arm);
        let yaw_rate = (euler_rate_matrix(&att) * w).z;
        DVector::from_row_slice(&[(1.0 + x[SOX]) * vb.x, vb.y, (1.0 + x[SOZ]) * vb.z, yaw_rate])
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        use idx::*;
        let att = v3(x, ATT);
        let w = v3(x, W);
        let (vi, jatt) = rotate_back(&att, &v3(x, V));
        let vb = vi - w.cross(&self.0.lever_arm);
        // d(-w x r)/dw = [r]x
        let jw = hat(&self.0.lever_arm);
        let rt = rotation(&att).transpose();
        let scale = [1.0 + x[SOX], 1.0, 1.0 + x[SOZ]];
        let mut j = DMatrix::zeros(4, N);
        for r in 0..3 {
            for c in 0..3 {
                j[(r, V + c)] = scale[r] * rt[(r, c)];
                j[(r, ATT + c)] = scale[r] * jatt[(r, c)];
                j[(r, W + c)] = scale[r] * jw[(r, c)];
            }
        }
        j[(0, SOX)] = vb.x;
        j[(2, SOZ)] = vb.z;
        let e = euler_rate_matrix(&att);
        let je = euler_rate_jacobian(&att, &w);
        for c in 0..3 {
            j[(3, ATT + c)] = je[(2, c)];
            j[(3, W + c)] += e[(2, c)];
        }
        j
    }
    fn noise(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let p = self.0;
        let acc = v3(x, idx::A).norm();
        let rate = v3(x, idx::W).norm();
        let v =
            p.odometry_sigma.powi(2) + p.odometry_accel_gain * acc + p.odometry_rate_gain * rate;
        let y = p.odometry_yaw_sigma.powi(2) + p.odometry_yaw_gain * rate;
        diag(&[v, v, v, y])
    }
}

/// VME: `[t (3), r (3)]`, the motion `body_prev_from_body_curr` of O between the clone and the
/// current pose (translation in the previous body frame, rotation vector), with its covariance.
pub struct Vme {
    pub cov: DMatrix<f64>,
    pub lever_arm: Vector3<f64>,
}

impl MeasurementModel for Vme {
    fn dim(&self) -> usize {
        6
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        use idx::*;
        let catt = v3(x, CATT);
        let (t, _) = rotate_back(&catt, &(v3(x, P) - v3(x, CP)));
        let rrel = rotation(&catt).transpose() * rotation(&v3(x, ATT));
        // O moves by t - Rrel l + l when the IMU point moves by t (l the lever arm)
        let t = t - rrel * self.lever_arm + self.lever_arm;
        let r = log_so3(&rrel);
        DVector::from_row_slice(&[t.x, t.y, t.z, r.x, r.y, r.z])
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        use idx::*;
        let att = v3(x, ATT);
        let catt = v3(x, CATT);
        let (_, jc) = rotate_back(&catt, &(v3(x, P) - v3(x, CP)));
        let rct = rotation(&catt).transpose();
        let rrel = rct * rotation(&att);
        let jr = right_jacobian_inverse(&log_so3(&rrel));
        // the lever-arm term -Rc^T R l: through R (att) and through Rc^T (catt)
        let (rl, jrl) = rotate(&att, &self.lever_arm);
        let (_, jcl) = rotate_back(&catt, &rl);
        let mut j = DMatrix::zeros(6, N);
        put3(&mut j, 0, P, &rct);
        put3(&mut j, 0, CP, &(-rct));
        put3(&mut j, 0, CATT, &(jc - jcl));
        put3(&mut j, 0, ATT, &(-(rct * jrl)));
        put3(&mut j, 3, ATT, &(jr * euler_rate_inverse(&att)));
        put3(
            &mut j,
            3,
            CATT,
            &(-(jr * rrel.transpose() * euler_rate_inverse(&catt))),
        );
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        self.cov.clone()
    }
}

/// A position fix of O with covariance: `p - R l`.
pub struct Position {
    pub cov: DMatrix<f64>,
    pub lever_arm: Vector3<f64>,
}

impl MeasurementModel for Position {
    fn dim(&self) -> usize {
        3
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        let (rl, _) = rotate(&v3(x, idx::ATT), &self.lever_arm);
        let o = v3(x, idx::P) - rl;
        DVector::from_row_slice(&[o.x, o.y, o.z])
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let (_, jrl) = rotate(&v3(x, idx::ATT), &self.lever_arm);
        let mut j = DMatrix::zeros(3, idx::N);
        for i in 0..3 {
            j[(i, idx::P + i)] = 1.0;
        }
        put3(&mut j, 0, idx::ATT, &(-jrl));
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        self.cov.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_state(seed: &mut u64) -> DVector<f64> {
        DVector::from_fn(idx::N, |_, _| {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
    }

    /// Central-difference Jacobian of `h`.
    fn numeric(m: &dyn MeasurementModel, x: &DVector<f64>) -> DMatrix<f64> {
        let mut j = DMatrix::zeros(m.dim(), x.len());
        for c in 0..x.len() {
            let mut a = x.clone();
            let mut b = x.clone();
            a[c] += 1e-6;
            b[c] -= 1e-6;
            j.set_column(c, &((m.h(&a) - m.h(&b)) / 2e-6));
        }
        j
    }

    #[test]
    fn analytic_jacobians_match_finite_differences() {
        let params = ModelParams {
            lever_arm: Vector3::new(-0.03, 0.01, -0.066),
            ..ModelParams::default()
        };
        let l = params.lever_arm;
        let mut seed = 3;
        for _ in 0..20 {
            let x = random_state(&mut seed);
            let models: Vec<Box<dyn MeasurementModel>> = vec![
                Box::new(Gyro(&params)),
                Box::new(Accel(&params)),
                Box::new(Inclinometer(&params)),
                Box::new(Odometry(&params)),
                Box::new(Vme {
                    cov: DMatrix::identity(6, 6),
                    lever_arm: l,
                }),
                Box::new(Position {
                    cov: DMatrix::identity(3, 3),
                    lever_arm: l,
                }),
            ];
            for m in &models {
                let err = (m.jacobian(&x) - numeric(m.as_ref(), &x)).abs().max();
                assert!(err < 1e-7, "Jacobian error {err}");
            }
        }
    }

    #[test]
    fn the_prediction_jacobian_matches_finite_differences() {
        let params = ModelParams::default();
        let mut seed = 11;
        for clone in [false, true] {
            let x = random_state(&mut seed);
            let (_, f, _) = predict(&params, &x, 0.02, clone);
            for c in 0..idx::N {
                let mut a = x.clone();
                let mut b = x.clone();
                a[c] += 1e-6;
                b[c] -= 1e-6;
                let col = (predict(&params, &a, 0.02, clone).0
                    - predict(&params, &b, 0.02, clone).0)
                    / 2e-6;
                let err = (f.column(c) - col).abs().max();
                assert!(err < 1e-7, "column {c}: error {err}");
            }
        }
    }

    #[test]
    fn a_rover_at_rest_measures_gravity_up_and_no_rotation() {
        let params = ModelParams::default();
        let mut x = DVector::zeros(idx::N);
        x[idx::ATT + 2] = 1.0; // heading does not matter
        let z = Accel(&params).h(&x);
        assert!((z[2] - 9.81).abs() < 1e-12 && z[0].abs() < 1e-12);
        assert!(Gyro(&params).h(&x).norm() == 0.0);
        // pitched nose down by 0.1 rad: gravity appears along +x (forward) in the body frame
        x[idx::ATT + 1] = 0.1;
        let z = Accel(&params).h(&x);
        assert!((z[0] + 9.81 * 0.1f64.sin()).abs() < 1e-12, "{}", z[0]);
    }

    #[test]
    fn vme_of_a_known_relative_motion() {
        let mut x = DVector::zeros(idx::N);
        let (catt, att) = (Vector3::new(0.1, -0.2, 0.7), Vector3::new(0.15, -0.1, 0.9));
        let (cp, p) = (Vector3::new(1.0, 2.0, 0.5), Vector3::new(1.3, 2.2, 0.45));
        for i in 0..3 {
            x[idx::CATT + i] = catt[i];
            x[idx::ATT + i] = att[i];
            x[idx::CP + i] = cp[i];
            x[idx::P + i] = p[i];
        }
        let z = Vme {
            cov: DMatrix::identity(6, 6),
            lever_arm: Vector3::zeros(),
        }
        .h(&x);
        let rc = rotation(&catt);
        let t = rc.transpose() * (p - cp);
        let rrel = rc.transpose() * rotation(&att);
        let back = nalgebra::Rotation3::new(Vector3::new(z[3], z[4], z[5]));
        assert!((Vector3::new(z[0], z[1], z[2]) - t).norm() < 1e-12);
        assert!((back.matrix() - rrel).abs().max() < 1e-12);
    }

    #[test]
    fn biases_revert_to_their_means_and_the_rest_to_zero() {
        let p = ModelParams {
            gyro_bias_mean: Vector3::new(-0.077, 0.02, -0.002),
            accel_bias_mean: Vector3::new(0.0, 0.15, 0.0),
            ..ModelParams::default()
        };
        let mut x = DVector::zeros(idx::N);
        for i in 0..3 {
            x[idx::BG + i] = p.gyro_bias_mean[i];
            x[idx::BA + i] = p.accel_bias_mean[i];
            x[idx::W + i] = 0.3;
        }
        let (xn, f, _) = predict(&p, &x, 10.0, false);
        for i in 0..3 {
            assert_eq!(
                xn[idx::BG + i],
                p.gyro_bias_mean[i],
                "a bias at its mean stays there"
            );
            assert_eq!(xn[idx::BA + i], p.accel_bias_mean[i]);
            assert!(xn[idx::W + i] < 0.3 * 1e-6, "rates revert to zero");
        }
        // off the mean, the deviation decays with exp(-dt / tau); the Jacobian is that factor
        x[idx::BG] += 0.01;
        let (xn, _, _) = predict(&p, &x, 10.0, false);
        let phi = (-10.0 / p.gyro_bias.tau_s).exp();
        assert!((xn[idx::BG] - (p.gyro_bias_mean[0] + 0.01 * phi)).abs() < 1e-15);
        assert!((f[(idx::BG, idx::BG)] - phi).abs() < 1e-15);
    }

    #[test]
    fn gauss_markov_keeps_its_stationary_variance() {
        let g = GaussMarkov {
            tau_s: 2.0,
            sigma: 0.3,
        };
        let (phi, q) = g.discrete(0.01);
        let mut var = 0.09;
        for _ in 0..1000 {
            var = phi * phi * var + q;
        }
        assert!((var - 0.09).abs() < 1e-12);
    }
}
