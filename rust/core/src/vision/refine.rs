//! The motion stage's refinement: a two-view bundle adjustment over the motion and the points
//! (points in frame b), minimising `Σ |obs_b - π(X)|² + |obs_a - π(R X + t)|²` with
//! Levenberg-Marquardt, the points eliminated by the Schur complement; at the optimum, that
//! complement is the information of the motion ([`super::motion`] turns it into the covariance).
//!
//! The motion is perturbed as `R = exp([δθ]x) R_hat`, `t = t_hat + δt`.

use super::camera::StereoCamera;
use crate::geometry::{hat, so3_exp};
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};

type Matrix6x3 = SMatrix<f64, 6, 3>;
type Matrix3x6 = SMatrix<f64, 3, 6>;
/// The reduced system of the motion (`S`, right-hand side) and each point block's inverse.
type Reduced = (Matrix6<f64>, Vector6<f64>, Vec<Matrix3<f64>>);

/// `obs - pred` of one stereo observation `[u_left, u_right, v]`, px.
#[inline]
fn residual(obs: &[f64; 3], pred: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(obs[0] - pred[0], obs[1] - pred[1], obs[2] - pred[2])
}

/// The refined motion `a_from_b`, the residual sum of squares (px²), the Schur complement of the
/// motion at the optimum (unit weights), and each point's squared residual.
pub(super) struct Refined {
    pub(super) r: Matrix3<f64>,
    pub(super) t: Vector3<f64>,
    pub(super) rss: f64,
    pub(super) schur: Matrix6<f64>,
    /// Each point's squared residual (both frames, px²) at the optimum.
    pub(super) point_rss: Vec<f64>,
    /// The refined points (frame b), to start the next refinement from.
    pub(super) x: Vec<Vector3<f64>>,
}

/// Relative decrease of the cost below which Levenberg-Marquardt stops: at that point the step
/// moves the motion by far less than its standard deviation (the cost is a χ² of hundreds of
/// degrees of freedom; a change of 1e-7 of it is 1e-7 of a σ² per point).
const REL_DECREASE: f64 = 1e-7;

/// Levenberg-Marquardt on the motion and the points (in frame b, starting from `xb`); returns the
/// motion, the residual sum of squares (px²) and the Schur complement of the motion at the optimum
/// (unit weights).
pub(super) fn refine(
    cam: &StereoCamera,
    r0: Matrix3<f64>,
    t0: Vector3<f64>,
    xb: &[Vector3<f64>],
    oa: &[[f64; 3]],
    ob: &[[f64; 3]],
    iterations: usize,
) -> Option<Refined> {
    let n = xb.len();
    let mut r = r0;
    let mut t = t0;
    let mut x: Vec<Vector3<f64>> = xb.to_vec();
    let cost = |r: &Matrix3<f64>, t: &Vector3<f64>, x: &[Vector3<f64>]| -> f64 {
        let mut c = 0.0;
        for i in 0..n {
            let (Some(pa), Some(pb)) = (cam.project(&(r * x[i] + t)), cam.project(&x[i])) else {
                return f64::INFINITY;
            };
            c += residual(&oa[i], &pa).norm_squared() + residual(&ob[i], &pb).norm_squared();
        }
        c
    };
    // Normal equations at the current estimate: H_mm, g_m, and per point H_pp, H_mp, g_p.
    struct Blocks {
        hmm: Matrix6<f64>,
        gm: Vector6<f64>,
        hpp: Vec<Matrix3<f64>>,
        hmp: Vec<Matrix6x3>,
        gp: Vec<Vector3<f64>>,
        /// Each point's squared residual (both frames, px²) and their sum.
        point_rss: Vec<f64>,
        rss: f64,
    }
    let blocks = |r: &Matrix3<f64>, t: &Vector3<f64>, x: &[Vector3<f64>]| -> Option<Blocks> {
        let mut b = Blocks {
            hmm: Matrix6::zeros(),
            gm: Vector6::zeros(),
            hpp: Vec::with_capacity(n),
            hmp: Vec::with_capacity(n),
            gp: Vec::with_capacity(n),
            point_rss: Vec::with_capacity(n),
            rss: 0.0,
        };
        for i in 0..n {
            let rx = r * x[i];
            let y = rx + t;
            let ra = residual(&oa[i], &cam.project(&y)?);
            let rb = residual(&ob[i], &cam.project(&x[i])?);
            let jy = cam.project_jacobian(&y);
            // dY/d(δt, δθ) = [I, -[R X]x], so J_m = [J_y, -J_y [R X]x].
            let mut jm = Matrix3x6::zeros();
            jm.fixed_view_mut::<3, 3>(0, 0).copy_from(&jy);
            jm.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(jy * (-hat(&rx))));
            let e2 = ra.norm_squared() + rb.norm_squared();
            b.point_rss.push(e2);
            b.rss += e2;
            let jxa = jy * r;
            let jxb = cam.project_jacobian(&x[i]);
            b.hmm += jm.transpose() * jm;
            b.gm += jm.transpose() * ra;
            b.hpp.push(jxa.transpose() * jxa + jxb.transpose() * jxb);
            b.hmp.push(jm.transpose() * jxa);
            b.gp.push(jxa.transpose() * ra + jxb.transpose() * rb);
        }
        Some(b)
    };
    let schur = |b: &Blocks, lambda: f64| -> Option<Reduced> {
        let mut s = b.hmm;
        for k in 0..6 {
            s[(k, k)] += lambda * b.hmm[(k, k)].max(1e-12);
        }
        let mut rhs = b.gm;
        let mut inv = Vec::with_capacity(n);
        for i in 0..n {
            let mut hpp = b.hpp[i];
            for k in 0..3 {
                hpp[(k, k)] += lambda * b.hpp[i][(k, k)].max(1e-12);
            }
            let hi = hpp.try_inverse()?;
            let w = b.hmp[i] * hi;
            let hmp = &b.hmp[i];
            // S is symmetric: the lower triangle here, mirrored below.
            for c in 0..6 {
                for r in c..6 {
                    s[(r, c)] -=
                        w[(r, 0)] * hmp[(c, 0)] + w[(r, 1)] * hmp[(c, 1)] + w[(r, 2)] * hmp[(c, 2)];
                }
            }
            rhs -= w * b.gp[i];
            inv.push(hi);
        }
        for c in 0..6 {
            for r in c + 1..6 {
                s[(c, r)] = s[(r, c)];
            }
        }
        Some((s, rhs, inv))
    };
    // The blocks at the current estimate (their residuals give its cost); None when a point is
    // behind a camera there.
    let mut b = blocks(&r, &t, &x)?;
    let mut c = b.rss;
    let mut lambda = 1e-4;
    for _ in 0..iterations {
        let mut improved = false;
        for _ in 0..10 {
            let (s, rhs, inv) = schur(&b, lambda)?;
            let Some(dm) = s.cholesky().map(|ch| ch.solve(&rhs)) else {
                lambda *= 10.0;
                continue;
            };
            let dt = Vector3::new(dm[0], dm[1], dm[2]);
            let dth = Vector3::new(dm[3], dm[4], dm[5]);
            let r_new = so3_exp(&dth).to_rotation_matrix().into_inner() * r;
            let t_new = t + dt;
            let x_new: Vec<Vector3<f64>> = (0..n)
                .map(|i| x[i] + inv[i] * (b.gp[i] - b.hmp[i].transpose() * dm))
                .collect();
            let c_new = cost(&r_new, &t_new, &x_new);
            if c_new < c {
                let small = c - c_new <= REL_DECREASE * c.max(1e-300) || dm.norm() < 1e-14;
                r = r_new;
                t = t_new;
                x = x_new;
                b = blocks(&r, &t, &x)?;
                c = b.rss;
                lambda = (lambda * 0.1).max(1e-12);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let (s, _, _) = schur(&b, 0.0)?;
    Some(Refined {
        r,
        t,
        rss: c,
        schur: s,
        point_rss: b.point_rss,
        x,
    })
}
