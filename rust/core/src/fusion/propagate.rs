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
//! 2. *Integration*: `p += v dt + a dt²/2`, `v += a dt` (and `v_xy` turned by `(R w)_z dt` about the
//!    vertical where the velocity turns with the heading, `velocity_turns_with_heading`), `att += E(att) w dt` (the Euler-rate
//!    matrix); an input-driven block is held between samples; the Gauss-Markov blocks
//!    `x(t + dt) = m + exp(-dt / tau) (x(t) - m)` with `Var = sigma² (1 - exp(-2 dt / tau))`
//!    (`m` the bias means, zero elsewhere); small white densities on `p, v, att`.
//!
//! The step's Jacobian is `F = F_int F_ref` and its noise `Q = F_int Q_ref F_int^T + Q_int`, which
//! keeps the gyro noise of a sample correlated over the step it drives. The clone is constant,
//! except in the first step after a camera image, where it takes the pose before the step (a
//! delayed state: the old clone is marginalised out, the new one is exactly correlated with the
//! pose).

use super::eif30::Transition;
use super::params::ModelParams;
use super::state::{euler_rate_jacobian, euler_rate_matrix, idx, rotate, rotation, v3};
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

/// One prediction, filled in place (the filter keeps one and reuses it: no allocation per step):
/// the predicted mean `x`, the Jacobian `f` by its rows' nonzeros, and the process noise as its
/// diagonal `q_diag` plus rank-one terms `q_terms` (`var * c c^T` for a sparse column `c`: the
/// input's noise carried through the integration).
#[derive(Debug, Clone)]
pub struct Step {
    pub x: DVector<f64>,
    pub f: Transition,
    pub q_diag: [f64; idx::N],
    pub q_terms: Vec<(f64, SparseCol)>,
    // scratch: the refreshed state, the refresh's and the integration's Jacobians, the refresh's noise
    x_ref: DVector<f64>,
    f_ref: Transition,
    f_int: Transition,
    q_ref: Vec<(usize, f64)>,
}

/// A sparse column: its nonzeros `(row, value)` (at most 8: a column of the integration's Jacobian).
#[derive(Debug, Clone, Copy, Default)]
pub struct SparseCol {
    rows: [u8; 8],
    values: [f64; 8],
    len: u8,
}

impl SparseCol {
    /// Column `c` of `f`.
    fn of(f: &Transition, c: usize) -> Self {
        let mut s = SparseCol::default();
        for i in 0..idx::N {
            let v = f.get(i, c);
            if v != 0.0 && (s.len as usize) < s.rows.len() {
                s.rows[s.len as usize] = i as u8;
                s.values[s.len as usize] = v;
                s.len += 1;
            }
        }
        s
    }

    /// The nonzeros.
    pub fn entries(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        (0..self.len as usize).map(|k| (self.rows[k] as usize, self.values[k]))
    }
}

impl Default for Step {
    fn default() -> Self {
        Step {
            x: DVector::zeros(idx::N),
            f: Transition::identity(),
            q_diag: [0.0; idx::N],
            q_terms: Vec::with_capacity(6),
            x_ref: DVector::zeros(idx::N),
            f_ref: Transition::identity(),
            f_int: Transition::identity(),
            q_ref: Vec::with_capacity(6),
        }
    }
}

impl Step {
    /// `Q` as a dense matrix.
    pub fn q_dense(&self) -> DMatrix<f64> {
        let mut q = DMatrix::from_diagonal(&DVector::from_row_slice(&self.q_diag));
        for (var, col) in &self.q_terms {
            for (i, a) in col.entries() {
                for (j, b) in col.entries() {
                    q[(i, j)] += var * a * b;
                }
            }
        }
        q
    }
}

/// The refresh: the input-driven states of `x` from the sample `u` into `xr`, the refresh's
/// Jacobian (the identity but for the refreshed rows) into `fr`, its noise on those rows (a
/// diagonal) into `qr`.
fn refresh(
    p: &ModelParams,
    x: &DVector<f64>,
    u: &ImuInput,
    xr: &mut DVector<f64>,
    fr: &mut Transition,
    qr: &mut Vec<(usize, f64)>,
) {
    use idx::*;
    xr.copy_from(x);
    fr.reset_identity();
    qr.clear();
    if p.gyro_input {
        // a scale error near -1 would divide by zero; 0.5 is 25 of the default sigma away
        let d = 1.0 / (1.0 + x[SGZ]).max(0.5);
        let wm = u.gyro - v3(x, BG);
        let scale = [1.0, 1.0, d];
        for i in 0..3 {
            xr[W + i] = wm[i] * scale[i];
            fr.set_row(W + i, &[(BG + i, -scale[i])]);
            qr.push((W + i, p.gyro_sigma * p.gyro_sigma * scale[i] * scale[i]));
        }
        fr.set(W + 2, SGZ, -wm.z * d * d);
    }
    if p.accel_input {
        let att = v3(x, ATT);
        let fm = u.accel - v3(x, BA);
        let (ra, jatt) = rotate(&att, &fm);
        let r = rotation(&att);
        for i in 0..3 {
            xr[A + i] = ra[i] - if i == 2 { p.gravity } else { 0.0 };
            let row = [
                (ATT, jatt[(i, 0)]),
                (ATT + 1, jatt[(i, 1)]),
                (ATT + 2, jatt[(i, 2)]),
                (BA, -r[(i, 0)]),
                (BA + 1, -r[(i, 1)]),
                (BA + 2, -r[(i, 2)]),
            ];
            fr.set_row(A + i, &row);
            qr.push((A + i, p.accel_sigma * p.accel_sigma));
        }
    }
}

/// The integration over `dt` from `x`: the predicted mean into `xn`, the Jacobian into `f`, the
/// noise (diagonal) into `q`.
fn integrate(
    p: &ModelParams,
    x: &DVector<f64>,
    dt: f64,
    clone: bool,
    xn: &mut DVector<f64>,
    f: &mut Transition,
    q: &mut [f64; idx::N],
) {
    use idx::*;
    let att = v3(x, ATT);
    let w = v3(x, W);
    let e = euler_rate_matrix(&att);
    xn.copy_from(x);
    f.reset_identity();
    q.fill(0.0);
    for i in 0..3 {
        xn[P + i] = x[P + i] + x[V + i] * dt + 0.5 * x[A + i] * dt * dt;
        xn[V + i] = x[V + i] + x[A + i] * dt;
        f.set(P + i, V + i, dt);
        f.set(P + i, A + i, 0.5 * dt * dt);
        f.set(V + i, A + i, dt);
        q[P + i] = p.position_noise * dt;
        q[V + i] = p.velocity_noise * dt;
        q[ATT + i] = p.attitude_noise * dt;
    }
    if p.velocity_turns_with_heading && !p.accel_input {
        // The velocity turns about the vertical with the body, by th = Oz dt with Oz = (R w)_z
        // the world-vertical part of the body's rotation (its pitching and rolling over bumps do
        // not carry the velocity with them as a turn does): v_xy <- Rz(th) v_xy, exactly (a
        // first-order step would grow the speed on a long one).
        let v = v3(x, V);
        let (om, jom) = rotate(&att, &w);
        let r = rotation(&att);
        let (s, co) = (om.z * dt).sin_cos();
        xn[V] += (co - 1.0) * v.x - s * v.y;
        xn[V + 1] += s * v.x + (co - 1.0) * v.y;
        f.set(V, V, co);
        f.set(V, V + 1, -s);
        f.set(V + 1, V, s);
        f.set(V + 1, V + 1, co);
        // d v_xy / d th, and d th / d w = R[2, :] dt, d th / d att = jom[2, :] dt
        let (dx, dy) = (-s * v.x - co * v.y, co * v.x - s * v.y);
        for c in 0..3 {
            f.set(V, W + c, dx * r[(2, c)] * dt);
            f.set(V + 1, W + c, dy * r[(2, c)] * dt);
            f.set(V, ATT + c, dx * jom[(2, c)] * dt);
            f.set(V + 1, ATT + c, dy * jom[(2, c)] * dt);
        }
    }
    let datt = e * w * dt;
    for i in 0..3 {
        xn[ATT + i] = x[ATT + i] + datt[i];
    }
    xn[ATT + 2] = wrap_angle(xn[ATT + 2]);
    let fa = Matrix3::identity() + euler_rate_jacobian(&att, &w) * dt;
    let ed = e * dt;
    for r in 0..3 {
        for c in 0..3 {
            f.set(ATT + r, ATT + c, fa[(r, c)]);
            f.set(ATT + r, W + c, ed[(r, c)]);
        }
    }
    let zero = [0.0; 3];
    let (gbm, abm): ([f64; 3], [f64; 3]) = (p.gyro_bias_mean.into(), p.accel_bias_mean.into());
    let mut gm = [
        (BG, 3, p.gyro_bias, gbm),
        (BA, 3, p.accel_bias, abm),
        (SGZ, 1, p.gyro_scale, zero),
        (SOX, 2, p.odometry_scale, zero),
        (W, 0, p.rate, zero),
        (A, 0, p.accel, zero),
    ];
    // an input-driven block is held between samples (identity, no noise)
    if !p.gyro_input {
        gm[4].1 = 3;
    }
    if !p.accel_input {
        gm[5].1 = 3;
    }
    for (start, len, g, mean) in gm {
        if len == 0 {
            continue;
        }
        let (phi, var) = g.discrete(dt);
        for i in start..start + len {
            let m = mean[i - start];
            xn[i] = m + phi * (x[i] - m);
            f.set(i, i, phi);
            q[i] = var;
        }
    }
    if clone {
        for i in 0..3 {
            xn[CP + i] = x[P + i];
            xn[CATT + i] = x[ATT + i];
            f.set_row(CP + i, &[(P + i, 1.0)]);
            f.set_row(CATT + i, &[(ATT + i, 1.0)]);
            q[CP + i] = CLONE_JITTER * CLONE_JITTER;
            q[CATT + i] = CLONE_JITTER * CLONE_JITTER;
        }
    }
}

/// One prediction step over `dt` (>= 0) into `step`, driven by the IMU sample `input` where the
/// parameters make it an input. With `clone` the clone blocks take the pose before the step.
pub fn predict_into(
    p: &ModelParams,
    x: &DVector<f64>,
    dt: f64,
    clone: bool,
    input: Option<&ImuInput>,
    step: &mut Step,
) {
    step.q_terms.clear();
    let Some(u) = input.filter(|_| p.gyro_input || p.accel_input) else {
        integrate(p, x, dt, clone, &mut step.x, &mut step.f, &mut step.q_diag);
        return;
    };
    let Step {
        x: xn,
        f,
        q_diag,
        q_terms,
        x_ref,
        f_ref,
        f_int,
        q_ref,
    } = step;
    refresh(p, x, u, x_ref, f_ref, q_ref);
    integrate(p, x_ref, dt, clone, xn, f_int, q_diag);
    // F = F_int F_ref; Q = Q_int + F_int Q_ref F_int^T, Q_ref diagonal on the refreshed rows: each
    // a rank-one term with column r of F_int
    f_int.then_into(f_ref, f);
    for &(r, var) in q_ref.iter() {
        q_terms.push((var, SparseCol::of(f_int, r)));
    }
}

/// [`predict_into`] with dense matrices (for tests and the dynamic filter): `(x, F, Q)`.
pub fn predict(
    p: &ModelParams,
    x: &DVector<f64>,
    dt: f64,
    clone: bool,
    input: Option<&ImuInput>,
) -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut step = Step::default();
    predict_into(p, x, dt, clone, input, &mut step);
    let q = step.q_dense();
    (step.x, step.f.to_dense(), q)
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
        let (_, f, q) = predict(&params, &x, 0.01, false, Some(&u));
        let (mut xr, mut fr, mut qr) = (DVector::zeros(idx::N), Transition::identity(), Vec::new());
        refresh(&params, &x, &u, &mut xr, &mut fr, &mut qr);
        let (mut xn, mut fi, mut qi) = (
            DVector::zeros(idx::N),
            Transition::identity(),
            [0.0; idx::N],
        );
        integrate(&params, &xr, 0.01, false, &mut xn, &mut fi, &mut qi);
        let fi = fi.to_dense();
        let mut qref = DMatrix::zeros(idx::N, idx::N);
        for (r, v) in qr {
            qref[(r, r)] = v;
        }
        let dense =
            &fi * qref * fi.transpose() + DMatrix::from_diagonal(&DVector::from_row_slice(&qi));
        assert!((q - dense).abs().max() < 1e-15);
        // and F = F_int F_ref
        assert!((f - &fi * fr.to_dense()).abs().max() < 1e-15);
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
