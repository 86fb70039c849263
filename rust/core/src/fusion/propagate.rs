//! The state prediction model (Sect. 5): strapdown integration of position, velocity and attitude,
//! and first-order Gauss-Markov processes for everything the paper models as one.
//!
//! One step over `dt`, optionally with an IMU sample `u` (body frame) that drives the prediction:
//!
//! 1. *Input refresh* (with `u`): where the gyros are the input (`gyro_input`), the rate state is
//!    replaced by `w = D (gyro - bg)`, `D = diag(1, 1, 1 / (1 + sgz))`, with the gyro noise
//!    `gyro_sigma²` per sample; where the accelerometers are (`accel_input`), the acceleration by
//!    `a = R(att) (accel - ba) - g e_z` with `accel_sigma²`. The sample describes the interval that
//!    ends at it (as an IMU's decimation filter reports), so it drives the step that ends at it.
//! 2. *Integration*: `p += v dt + a dt²/2`, `v += a dt`, `att += E(att) w dt` (the Euler-rate
//!    matrix); an input-driven block is held between samples; the Gauss-Markov blocks
//!    `x(t + dt) = m + exp(-dt / tau) (x(t) - m)` with `Var = sigma² (1 - exp(-2 dt / tau))`
//!    (`m` the bias means, zero elsewhere); small white densities on `p, v, att`.
//!
//! The step's Jacobian is `F = F_int F_ref` and its noise `Q = F_int Q_ref F_int^T + Q_int`, which
//! keeps the gyro noise of a sample correlated over the step it drives. The clone is constant,
//! except in the first step after a camera image, where it takes the pose before the step (a
//! delayed state: the old clone is marginalised out, the new one is exactly correlated with the
//! pose).

use super::params::ModelParams;
use super::state::{euler_rate_jacobian, euler_rate_matrix, idx, put3, rotate, rotation, v3};
use crate::geometry::wrap_angle;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Standard deviation (m, rad) added to the clone when it is taken: a copy exactly correlated with
/// the pose has a singular covariance, which the information form cannot invert after a short step.
pub const CLONE_JITTER: f64 = 1e-6;

/// One IMU sample in the body frame (already rotated from the IMU's axes): rad/s and m/s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuInput {
    pub gyro: Vector3<f64>,
    pub accel: Vector3<f64>,
}

/// The refreshed state and the refresh's Jacobian rows and noise: `(x_ref, rows, F_ref, Q_ref)`.
fn refresh(
    p: &ModelParams,
    x: &DVector<f64>,
    u: &ImuInput,
) -> (DVector<f64>, Vec<usize>, DMatrix<f64>, DMatrix<f64>) {
    use idx::*;
    let mut xr = x.clone();
    let mut rows = Vec::with_capacity(6);
    let mut fr = DMatrix::<f64>::identity(N, N);
    let mut qr = DMatrix::<f64>::zeros(N, N);
    if p.gyro_input {
        // a scale error near -1 would divide by zero; 0.5 is 25 of the default sigma away
        let d = 1.0 / (1.0 + x[SGZ]).max(0.5);
        let wm = u.gyro - v3(x, BG);
        let scale = [1.0, 1.0, d];
        for i in 0..3 {
            xr[W + i] = wm[i] * scale[i];
            fr.row_mut(W + i).fill(0.0);
            fr[(W + i, BG + i)] = -scale[i];
            qr[(W + i, W + i)] = p.gyro_sigma * p.gyro_sigma * scale[i] * scale[i];
            rows.push(W + i);
        }
        fr[(W + 2, SGZ)] = -wm.z * d * d;
    }
    if p.accel_input {
        let att = v3(x, ATT);
        let fm = u.accel - v3(x, BA);
        let (ra, jatt) = rotate(&att, &fm);
        let r = rotation(&att);
        for i in 0..3 {
            xr[A + i] = ra[i] - if i == 2 { p.gravity } else { 0.0 };
            fr.row_mut(A + i).fill(0.0);
            for c in 0..3 {
                fr[(A + i, ATT + c)] = jatt[(i, c)];
                fr[(A + i, BA + c)] = -r[(i, c)];
            }
            qr[(A + i, A + i)] = p.accel_sigma * p.accel_sigma;
            rows.push(A + i);
        }
    }
    (xr, rows, fr, qr)
}

/// The integration over `dt` from `x`: predicted mean, Jacobian and noise.
fn integrate(
    p: &ModelParams,
    x: &DVector<f64>,
    dt: f64,
    clone: bool,
) -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    use idx::*;
    let att = v3(x, ATT);
    let w = v3(x, W);
    let e = euler_rate_matrix(&att);
    let mut xn = x.clone();
    let mut f = DMatrix::<f64>::identity(N, N);
    let mut q = DMatrix::<f64>::zeros(N, N);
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
    let mut gm = vec![
        (BG, 3, p.gyro_bias, &gbm),
        (BA, 3, p.accel_bias, &abm),
        (SGZ, 1, p.gyro_scale, &zero),
        (SOX, 2, p.odometry_scale, &zero),
    ];
    // an input-driven block is held between samples (identity, no noise)
    if !p.gyro_input {
        gm.push((W, 3, p.rate, &zero));
    }
    if !p.accel_input {
        gm.push((A, 3, p.accel, &zero));
    }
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

/// One prediction step over `dt` (>= 0), driven by the IMU sample `input` where the parameters
/// make it an input: the predicted mean, the Jacobian `F` and the process noise `Q`. With `clone`
/// the clone blocks take the pose before the step.
pub fn predict(
    p: &ModelParams,
    x: &DVector<f64>,
    dt: f64,
    clone: bool,
    input: Option<&ImuInput>,
) -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    let Some(u) = input.filter(|_| p.gyro_input || p.accel_input) else {
        return integrate(p, x, dt, clone);
    };
    let (xr, rows, fr, qr) = refresh(p, x, u);
    let (xn, fi, mut q) = integrate(p, &xr, dt, clone);
    // F = F_int F_ref, where F_ref differs from the identity only in `rows`
    let mut f = fi.clone();
    for &r in &rows {
        for c in 0..idx::N {
            let d = fr[(r, c)] - if r == c { 1.0 } else { 0.0 };
            if d != 0.0 {
                for i in 0..idx::N {
                    f[(i, c)] += fi[(i, r)] * d;
                }
            }
        }
    }
    // Q = Q_int + F_int Q_ref F_int^T, Q_ref nonzero only in `rows`
    let fc = fi.select_columns(&rows);
    let qrr = qr.select_rows(&rows).select_columns(&rows);
    q += &fc * qrr * fc.transpose();
    (xn, f, q)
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

    fn modes() -> Vec<ModelParams> {
        let mut out = Vec::new();
        for gyro_input in [false, true] {
            for accel_input in [false, true] {
                out.push(ModelParams {
                    gyro_input,
                    accel_input,
                    ..ModelParams::default()
                });
            }
        }
        out
    }

    #[test]
    fn the_prediction_jacobian_matches_finite_differences_in_every_mode() {
        let mut seed = 11;
        let u = ImuInput {
            gyro: Vector3::new(0.1, -0.2, 0.3),
            accel: Vector3::new(0.5, 0.2, 9.7),
        };
        let mut checked = 0;
        for params in modes() {
            for clone in [false, true] {
                for input in [None, Some(&u)] {
                    let x = random_state(&mut seed);
                    let (_, f, _) = predict(&params, &x, 0.02, clone, input);
                    for c in 0..idx::N {
                        let mut a = x.clone();
                        let mut b = x.clone();
                        a[c] += 1e-6;
                        b[c] -= 1e-6;
                        let col = (predict(&params, &a, 0.02, clone, input).0
                            - predict(&params, &b, 0.02, clone, input).0)
                            / 2e-6;
                        let err = (f.column(c) - col).abs().max();
                        assert!(err < 1e-7, "column {c}: error {err}");
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 16);
    }

    #[test]
    fn strapdown_noise_is_the_refresh_noise_carried_through_the_step() {
        // Q must equal F_int Q_ref F_int^T + Q_int, computed here densely
        let params = ModelParams {
            accel_input: true,
            ..ModelParams::default()
        };
        let mut seed = 5;
        let x = random_state(&mut seed);
        let u = ImuInput {
            gyro: Vector3::new(0.02, 0.01, -0.3),
            accel: Vector3::new(0.1, 0.0, 9.8),
        };
        let (_, _, q) = predict(&params, &x, 0.01, false, Some(&u));
        let (xr, _, _, qr) = refresh(&params, &x, &u);
        let (_, fi, qi) = integrate(&params, &xr, 0.01, false);
        let dense = &fi * qr * fi.transpose() + qi;
        assert!((q - dense).abs().max() < 1e-15);
    }

    #[test]
    fn a_perfect_gyro_turn_integrates_exactly() {
        // 0.1 rad/s about z for 10 s at 100 Hz: yaw 1.0 rad, no bias involved
        let params = ModelParams::default();
        let mut x = DVector::zeros(idx::N);
        let u = ImuInput {
            gyro: Vector3::new(0.0, 0.0, 0.1),
            accel: Vector3::new(0.0, 0.0, 9.81),
        };
        for _ in 0..1000 {
            x = predict(&params, &x, 0.01, false, Some(&u)).0;
        }
        assert!((x[idx::ATT + 2] - 1.0).abs() < 1e-12, "{}", x[idx::ATT + 2]);
        assert_eq!(x[idx::BG + 2], 0.0);
    }

    #[test]
    fn biases_revert_to_their_means_and_the_rest_to_zero() {
        let p = ModelParams {
            gyro_input: false,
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
        let (xn, f, _) = predict(&p, &x, 10.0, false, None);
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
        let (xn, _, _) = predict(&p, &x, 10.0, false, None);
        let phi = (-10.0 / p.gyro_bias.tau_s).exp();
        assert!((xn[idx::BG] - (p.gyro_bias_mean[0] + 0.01 * phi)).abs() < 1e-15);
        assert!((f[(idx::BG, idx::BG)] - phi).abs() < 1e-15);
        // with the gyros as the input, the rate is held between samples
        let held = ModelParams::default();
        let (xn, f, q) = predict(&held, &x, 10.0, false, None);
        assert_eq!(xn[idx::W], x[idx::W]);
        assert_eq!((f[(idx::W, idx::W)], q[(idx::W, idx::W)]), (1.0, 0.0));
    }
}
