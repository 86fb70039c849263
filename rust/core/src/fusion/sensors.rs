//! The sensors' measurement models (Sect. 5), each a [`MeasurementModel`]: the IMU (when it is
//! measured rather than an input, see [`super::params`]), the inclinometer, 3D-Odometry, VME,
//! position fixes, and the motion constraints of a ground rover (zero velocity and zero rate while
//! it stands still, no sideways or vertical motion of O while it drives).

use super::params::ModelParams;
use super::state::{
    euler_rate_inverse, euler_rate_jacobian, euler_rate_matrix, idx, log_so3, put3,
    right_jacobian_inverse, rotate, rotate_back, rotation, v3,
};
use super::MeasurementModel;
use crate::geometry::{hat, wrap_angle};
use nalgebra::{DMatrix, DVector, Vector3};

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

/// Accelerometers: `R^T (a + g e_z) + ba` (specific force in the body frame), with noise variance
/// `variance` per axis (m²/s⁴).
pub struct Accel<'a> {
    pub params: &'a ModelParams,
    pub variance: Vector3<f64>,
}

impl<'a> Accel<'a> {
    /// The accelerometers with the parameters' white noise, `accel_sigma²` on every axis.
    pub fn new(params: &'a ModelParams) -> Self {
        let v = params.accel_sigma * params.accel_sigma;
        Accel {
            params,
            variance: Vector3::new(v, v, v),
        }
    }
}

impl MeasurementModel for Accel<'_> {
    fn dim(&self) -> usize {
        3
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        use idx::*;
        let (f, _) = rotate_back(
            &v3(x, ATT),
            &(v3(x, A) + Vector3::new(0.0, 0.0, self.params.gravity)),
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
        let (_, ja) = rotate_back(
            &att,
            &(v3(x, A) + Vector3::new(0.0, 0.0, self.params.gravity)),
        );
        put3(&mut j, 0, ATT, &ja);
        put3(&mut j, 0, A, &rotation(&att).transpose());
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        diag(self.variance.as_slice())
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

/// A position fix of a body point (a GNSS antenna at `antenna`, body frame relative to O) with
/// covariance: `p + R (antenna - l)`, `p` the IMU's position and `l` its lever arm.
pub struct Position {
    pub cov: DMatrix<f64>,
    pub lever_arm: Vector3<f64>,
    pub antenna: Vector3<f64>,
}

impl MeasurementModel for Position {
    fn dim(&self) -> usize {
        3
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        let (ro, _) = rotate(&v3(x, idx::ATT), &(self.antenna - self.lever_arm));
        let o = v3(x, idx::P) + ro;
        DVector::from_row_slice(&[o.x, o.y, o.z])
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let (_, jro) = rotate(&v3(x, idx::ATT), &(self.antenna - self.lever_arm));
        let mut j = DMatrix::zeros(3, idx::N);
        for i in 0..3 {
            j[(i, idx::P + i)] = 1.0;
        }
        put3(&mut j, 0, idx::ATT, &jro);
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        self.cov.clone()
    }
}

/// Components `axes` (0 x, 1 y, 2 z) of the velocity of O in the body frame, `R^T v - w x l`,
/// measured as zero with standard deviations `sigmas` (m/s): the zero-velocity update of a rover
/// standing still (all three axes) and the non-holonomic constraint of one driving (y and z: a
/// wheeled chassis does not move sideways or off the ground).
pub struct BodyVelocity {
    pub axes: Vec<usize>,
    pub sigmas: Vec<f64>,
    pub lever_arm: Vector3<f64>,
}

impl BodyVelocity {
    fn full(&self, x: &DVector<f64>) -> Vector3<f64> {
        let (vi, _) = rotate_back(&v3(x, idx::ATT), &v3(x, idx::V));
        vi - v3(x, idx::W).cross(&self.lever_arm)
    }
}

impl MeasurementModel for BodyVelocity {
    fn dim(&self) -> usize {
        self.axes.len()
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        let v = self.full(x);
        DVector::from_iterator(self.axes.len(), self.axes.iter().map(|&a| v[a]))
    }
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
        use idx::*;
        let att = v3(x, ATT);
        let (_, jatt) = rotate_back(&att, &v3(x, V));
        let rt = rotation(&att).transpose();
        let jw = hat(&self.lever_arm);
        let mut j = DMatrix::zeros(self.axes.len(), N);
        for (r, &a) in self.axes.iter().enumerate() {
            for c in 0..3 {
                j[(r, V + c)] = rt[(a, c)];
                j[(r, ATT + c)] = jatt[(a, c)];
                j[(r, W + c)] = jw[(a, c)];
            }
        }
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        let s: Vec<f64> = self.sigmas.iter().map(|s| s * s).collect();
        diag(&s)
    }
}

/// The body angular rate, measured as zero with standard deviation `sigma` (rad/s): the zero-rate
/// update of a rover standing still. With the gyros as the input the rate state is
/// `gyro - bg`, so this is what makes the biases observable at rest.
pub struct ZeroRate {
    pub sigma: f64,
}

impl MeasurementModel for ZeroRate {
    fn dim(&self) -> usize {
        3
    }
    fn h(&self, x: &DVector<f64>) -> DVector<f64> {
        let w = v3(x, idx::W);
        DVector::from_row_slice(&[w.x, w.y, w.z])
    }
    fn jacobian(&self, _: &DVector<f64>) -> DMatrix<f64> {
        let mut j = DMatrix::zeros(3, idx::N);
        for i in 0..3 {
            j[(i, idx::W + i)] = 1.0;
        }
        j
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        let s = self.sigma * self.sigma;
        diag(&[s, s, s])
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
                Box::new(Accel::new(&params)),
                Box::new(Inclinometer(&params)),
                Box::new(Odometry(&params)),
                Box::new(Vme {
                    cov: DMatrix::identity(6, 6),
                    lever_arm: l,
                }),
                Box::new(Position {
                    cov: DMatrix::identity(3, 3),
                    lever_arm: l,
                    antenna: Vector3::new(0.1, -0.05, 0.3),
                }),
                Box::new(BodyVelocity {
                    axes: vec![0, 1, 2],
                    sigmas: vec![0.1; 3],
                    lever_arm: l,
                }),
                Box::new(BodyVelocity {
                    axes: vec![1, 2],
                    sigmas: vec![0.1; 2],
                    lever_arm: l,
                }),
                Box::new(ZeroRate { sigma: 1e-3 }),
            ];
            for m in &models {
                let err = (m.jacobian(&x) - numeric(m.as_ref(), &x)).abs().max();
                assert!(err < 1e-7, "Jacobian error {err}");
            }
        }
    }

    #[test]
    fn a_rover_at_rest_measures_gravity_up_and_no_rotation() {
        let params = ModelParams::default();
        let mut x = DVector::zeros(idx::N);
        x[idx::ATT + 2] = 1.0; // heading does not matter
        let z = Accel::new(&params).h(&x);
        assert!((z[2] - 9.81).abs() < 1e-12 && z[0].abs() < 1e-12);
        assert!(Gyro(&params).h(&x).norm() == 0.0);
        // pitched nose down by 0.1 rad: gravity appears along +x (forward) in the body frame
        x[idx::ATT + 1] = 0.1;
        let z = Accel::new(&params).h(&x);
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
}
