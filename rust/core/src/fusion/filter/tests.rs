//! Tests of the rover filter.

use super::*;

fn start() -> RoverFilter {
    let mut p0 = DMatrix::identity(idx::N, idx::N) * 1e-2;
    for i in idx::BG..idx::BG + 3 {
        p0[(i, i)] = 1e-4;
    }
    RoverFilter::new(
        0.0,
        DVector::zeros(idx::N),
        &p0,
        ModelParams::default(),
        Gates::default(),
    )
    .unwrap()
}

#[test]
fn out_of_order_measurements_are_errors() {
    let mut f = start();
    f.update_imu(0.1, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    let err = f.update_inclinometer(0.05, 0.0, 0.0).unwrap_err();
    assert!(matches!(err, FusionError::OutOfOrder { .. }));
    // equal times are fine
    f.update_inclinometer(0.1, 0.0, 0.0).unwrap();
}

#[test]
fn a_still_rover_estimates_its_gyro_bias() {
    let mut f = start();
    let bias = [0.004, -0.003, 0.002];
    for k in 1..=6000 {
        let t = k as f64 * 0.01;
        f.update_imu(t, bias, [0.0, 0.0, 9.81]).unwrap();
        if k % 5 == 0 {
            f.update_inclinometer(t, 0.0, 0.0).unwrap();
            f.update_odometry(t, [0.0; 3], 0.0).unwrap();
        }
    }
    for (i, b) in bias.iter().enumerate() {
        let est = f.x()[idx::BG + i];
        assert!((est - b).abs() < 3e-4, "bias {i}: {est} vs {b}");
    }
}

/// Drives straight at 0.2 m/s with a perfect IMU and fixes every 3 s on the true path, the
/// `k`-th displaced by `jump(k)` m sideways; returns the velocity scale after each fix.
fn scale_under_fixes(c: Constraints, jump: impl Fn(usize) -> f64) -> Vec<f64> {
    let mut p0 = DMatrix::identity(idx::N, idx::N) * 1e-6;
    for i in idx::BG..idx::BG + 3 {
        p0[(i, i)] = 1e-8;
    }
    let mut x0 = DVector::zeros(idx::N);
    x0[idx::V] = 0.2;
    let params = ModelParams::default();
    let mut f = RoverFilter::with_constraints(0.0, x0, &p0, params, Gates::default(), c).unwrap();
    let cov = DMatrix::identity(3, 3) * 1e-4;
    let mut out = Vec::new();
    for k in 1..=9000 {
        let t = k as f64 * 0.01;
        // the drive's vibration (zero mean), so that the still detector sees a moving rover
        let (a, w) = (0.3 * (37.0 * t).sin(), 0.01 * (53.0 * t).sin());
        f.update_imu(t, [w, w, w], [a, a, 9.81 + a]).unwrap();
        if k % 300 == 0 {
            let n = k / 300;
            f.update_position(t, [0.2 * t, jump(n), 0.0], &cov).unwrap();
            out.push(f.velocity_scale());
        }
    }
    out
}

#[test]
fn a_steady_drive_narrows_the_speeds_wander_and_a_jump_does_not_widen_it() {
    // fixes on the path: the NIS is far below its expectation, the scale falls to its floor
    let c = Constraints::default();
    let steady = scale_under_fixes(c.clone(), |_| 0.0);
    // the first fix only starts the clock
    assert!(steady[0] == 1.0 && steady[1] < 1.0 && steady.windows(2).all(|w| w[1] <= w[0]));
    assert!((steady.last().unwrap() - c.velocity_noise_min_scale).abs() < 1e-12);
    // fixes 0.5 m off from the 10th on: the NIS is huge, and the scale stays at most 1
    let jumped = scale_under_fixes(c.clone(), |n| if n >= 10 { 0.5 } else { 0.0 });
    assert!(jumped[12] > steady[12] && jumped.iter().all(|&s| s <= 1.0));
    // switched off, the parameter is used as given
    let off = Constraints {
        velocity_noise_adapt_s: 0.0,
        ..c
    };
    assert!(scale_under_fixes(off, |_| 0.0).iter().all(|&s| s == 1.0));
}

#[test]
fn vme_needs_the_clone_of_its_first_image() {
    let mut f = start();
    let cov = DMatrix::identity(6, 6) * 1e-6;
    let err = f
        .update_vme(0.0, 0.5, [0.0; 3], [0.0; 3], &cov)
        .unwrap_err();
    assert!(matches!(err, FusionError::NoClone { .. }));
    f.mark_image(0.2).unwrap();
    f.update_imu(0.3, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    assert_eq!(f.clone_time(), Some(0.2));
    f.update_vme(0.2, 0.7, [0.0; 3], [0.0; 3], &cov).unwrap();
    f.update_imu(0.8, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    assert_eq!(f.clone_time(), Some(0.7));
}

#[test]
fn a_vme_motion_moves_the_estimate_and_an_outlier_is_gated() {
    let mut f = start();
    f.mark_image(0.0).unwrap();
    let cov = DMatrix::identity(6, 6) * 1e-6;
    let r = f
        .update_vme(0.0, 0.5, [0.05, 0.0, 0.0], [0.0; 3], &cov)
        .unwrap();
    assert!(r.accepted);
    assert!((f.x()[idx::P] - 0.05).abs() < 5e-3, "{}", f.x()[idx::P]);
    let r = f
        .update_vme(0.5, 1.0, [5.0, 0.0, 0.0], [0.0; 3], &cov)
        .unwrap();
    assert!(!r.accepted && r.nis > 22.458);
}

#[test]
fn the_information_matrix_stays_positive_definite_over_a_long_run() {
    let mut f = start();
    let cov = DMatrix::identity(6, 6) * 1e-6;
    f.mark_image(0.0).unwrap();
    let mut t_img = 0.0;
    for k in 1..=20_000 {
        let t = k as f64 * 0.01;
        let s = (t * 0.7).sin();
        f.update_imu(t, [0.01 * s, 0.0, 0.05 * s], [0.1 * s, 0.0, 9.81])
            .unwrap();
        if k % 2 == 0 {
            f.update_inclinometer(t, 0.0, 0.0).unwrap();
            f.update_odometry(t, [0.1, 0.0, 0.0], 0.0).unwrap();
        }
        if k % 50 == 0 {
            f.update_vme(t_img, t, [0.05, 0.0, 0.0], [0.0; 3], &cov)
                .unwrap();
            t_img = t;
        }
    }
    let y = f.filter().information().unwrap();
    assert!((&y - y.transpose()).abs().max() == 0.0);
    assert!(nalgebra::Cholesky::new(y.clone()).is_some());
    assert!(f.x().iter().all(|v| v.is_finite()));
}
