//! Unit tests of motion.rs, in a file of their own.

use super::*;
use crate::geometry::so3_log;
use nalgebra::{UnitQuaternion, Vector6};

fn cam() -> StereoCamera {
    StereoCamera::new(580.0, 580.0, 319.5, 239.5, 0.1, 640, 480).unwrap()
}

struct Gauss(SplitMix);
impl Gauss {
    fn uniform(&mut self) -> f64 {
        (self.0.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Points in frame b, their observations in both frames under `a_from_b` = (r, t).
fn scene(
    g: &mut Gauss,
    n: usize,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let c = cam();
    let (mut oa, mut ob) = (Vec::new(), Vec::new());
    while oa.len() < n {
        let p = Vector3::new(
            g.uniform() * 3.0 - 1.5,
            g.uniform() * 2.0 - 1.0,
            1.0 + g.uniform() * 4.0,
        );
        let (Some(a), Some(b)) = (c.project(&(r * p + t)), c.project(&p)) else {
            continue;
        };
        if a[0] < 0.0 || a[0] > 640.0 || b[0] < 0.0 || b[0] > 640.0 || a[1] < 0.0 || b[1] < 0.0 {
            continue;
        }
        oa.push(a);
        ob.push(b);
    }
    (oa, ob)
}

fn truth() -> (Matrix3<f64>, Vector3<f64>) {
    let q = UnitQuaternion::from_euler_angles(0.02, -0.05, 0.03);
    (
        q.to_rotation_matrix().into_inner(),
        Vector3::new(0.04, -0.01, 0.12),
    )
}

#[test]
fn noise_free_motion_is_recovered_exactly_despite_outliers() {
    let mut g = Gauss(SplitMix(1));
    let (r, t) = truth();
    let (mut oa, ob) = scene(&mut g, 100, &r, &t);
    for o in oa.iter_mut().take(30) {
        // 30 % gross outliers: random observations anywhere in the image.
        let d = 2.0 + g.uniform() * 60.0;
        let u = g.uniform() * 600.0 + 20.0;
        *o = [u, u - d, g.uniform() * 440.0 + 20.0];
    }
    let m = estimate_motion(&oa, &ob, &cam(), &MotionParams::default()).unwrap();
    assert!(m.ok, "{}", m.reason);
    assert!(
        (m.translation - t).norm() < 1e-9,
        "t error {}",
        (m.translation - t).norm()
    );
    assert!((m.rotation - r).norm() < 1e-9);
    assert!(
        m.n_inliers >= 69 && m.n_inliers <= 71,
        "{} inliers",
        m.n_inliers
    );
    assert!(m.inliers[30..].iter().all(|&b| b));
}

#[test]
fn noisy_errors_are_consistent_with_the_covariance() {
    let (r, t) = truth();
    let mut g = Gauss(SplitMix(7));
    let sigma = 0.5;
    let trials = 200;
    let mut chi2 = Vec::new();
    for k in 0..trials {
        let (mut oa, mut ob) = scene(&mut g, 80, &r, &t);
        for o in oa.iter_mut().chain(ob.iter_mut()) {
            for v in o.iter_mut() {
                *v += sigma * g.normal();
            }
        }
        for o in oa.iter_mut().take(24) {
            let u = g.uniform() * 600.0 + 20.0;
            *o = [u, u - 2.0 - g.uniform() * 60.0, g.uniform() * 440.0 + 20.0];
        }
        let p = MotionParams {
            pixel_sigma: sigma,
            seed: k,
            ..Default::default()
        };
        let m = estimate_motion(&oa, &ob, &cam(), &p).unwrap();
        assert!(m.ok, "{}", m.reason);
        let dth = so3_log(&UnitQuaternion::from_matrix(&(r * m.rotation.transpose())));
        let e = Vector6::new(
            t.x - m.translation.x,
            t.y - m.translation.y,
            t.z - m.translation.z,
            dth.x,
            dth.y,
            dth.z,
        );
        chi2.push((e.transpose() * m.covariance.try_inverse().unwrap() * e)[(0, 0)]);
    }
    let mean = chi2.iter().sum::<f64>() / trials as f64;
    let above = chi2.iter().filter(|&&c| c > 12.59).count() as f64 / trials as f64;
    eprintln!(
        "{trials} trials: mean chi2 {mean:.2} (6 expected), {above:.3} above the 95 % quantile"
    );
    assert!((4.8..7.2).contains(&mean), "mean chi2 {mean} (6 expected)");
    assert!(above < 0.1, "{above} above the 95 % quantile");
}

#[test]
fn too_few_points_give_no_motion_and_say_why() {
    let (r, t) = truth();
    let mut g = Gauss(SplitMix(3));
    let (oa, ob) = scene(&mut g, 4, &r, &t);
    let m = estimate_motion(&oa, &ob, &cam(), &MotionParams::default()).unwrap();
    assert!(!m.ok);
    assert!(m.reason.contains("too few"), "{}", m.reason);
    // Every row at infinity (zero disparity).
    let inf = vec![[100.0, 100.0, 50.0]; 20];
    let m = estimate_motion(&inf, &inf, &cam(), &MotionParams::default()).unwrap();
    assert!(!m.ok && m.reason.contains("disparity"));
}

#[test]
fn mismatched_rows_are_an_error() {
    let a = vec![[10.0, 5.0, 3.0]; 5];
    let b = vec![[10.0, 5.0, 3.0]; 4];
    assert!(estimate_motion(&a, &b, &cam(), &MotionParams::default()).is_err());
}

#[test]
fn collinear_points_are_refused() {
    let c = cam();
    let (oa, ob): (Vec<_>, Vec<_>) = (0..20)
        .map(|k| {
            let p = Vector3::new(0.1 * k as f64 - 1.0, 0.0, 3.0);
            (c.project(&p).unwrap(), c.project(&p).unwrap())
        })
        .unzip();
    let m = estimate_motion(&oa, &ob, &c, &MotionParams::default()).unwrap();
    assert!(!m.ok, "collinear points gave a motion");
}
