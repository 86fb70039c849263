//! The motion between two stereo frames from the same points seen in both.
//!
//! 1. Each observation `[u_left, u_right, v]` is triangulated in its own frame.
//! 2. RANSAC over minimal samples of three points: the absolute orientation of the two triplets
//!    (Umeyama's closed form, without scale) gives a hypothesis `a_from_b`; a point is an inlier when
//!    its two triangulations agree under it, in the metric of the stereo error model, and its
//!    transfer into frame a lands within the same number of σ of its observation there (image-space
//!    gate: the first-order 3D test alone accepts far false matches). A new best hypothesis is
//!    refitted to its inliers (LO-RANSAC: Gauss-Newton on the Mahalanobis cost, repeated while it
//!    gains inliers) before the adaptive stopping rule (`ransac_confidence`, at most
//!    `ransac_iterations` samples) looks at its inlier ratio.
//! 3. Refinement on the inliers: a two-view bundle adjustment over the motion and the points
//!    (points in frame b), minimising `Σ |obs_b - π(X)|² + |obs_a - π(R X + t)|²` with
//!    Levenberg-Marquardt; the points are eliminated by the Schur complement. Points that do not
//!    fit the refined motion are dropped and the refinement repeated until the set is stable
//!    (the adjustment itself: [`super::refine`]).
//! 4. Covariance of the motion: `σ² (Jᵀ J)⁻¹` restricted to the motion, i.e. the inverse of the
//!    Schur complement `S = H_mm - Σ H_mp H_pp⁻¹ H_pm` at the optimum, scaled up by the a-posteriori
//!    variance factor when the residuals show more noise than `pixel_sigma` says.
//!
//! The motion is perturbed as `R = exp([δθ]x) R_hat`, `t = t_hat + δt`; the covariance is over
//! `(δt, δθ)` (m², rad²), in frame a.

use super::camera::StereoCamera;
use super::refine::refine;
use super::{check_param, VisionError};
use crate::evaluate::align::umeyama;
use crate::geometry::{hat, so3_exp};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Gauss-Newton steps of the local optimisation of a new best RANSAC hypothesis.
const LOCAL_STEPS: usize = 2;
/// Width of the image-space gate in units of the inlier threshold: it only has to catch the gross
/// disparity errors of false far matches (many pixels); the 3D test does the fine work. Without
/// it, 2 of `bench_motion`'s 500 KITTI motions fail and one goes wrong (drift 6.8 %); at widths 1
/// and 3 none does (0.099 and 0.096 %).
const GATE_WIDTH: f64 = 3.0;
/// Largest number of refits of a new best hypothesis (each on the previous fit's inliers).
const LOCAL_ROUNDS: usize = 4;

/// A RANSAC hypothesis: inlier count, cost, rotation, translation.
type Hypothesis = (usize, f64, Matrix3<f64>, Vector3<f64>);

/// Settings of the motion stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionParams {
    /// Standard deviation of each of `u_left`, `u_right`, `v` (pixels).
    pub pixel_sigma: f64,
    /// A point is an inlier when its two triangulations agree under the motion within this many
    /// standard deviations of the stereo error model (Mahalanobis distance, 3 degrees of freedom).
    pub inlier_threshold_sigma: f64,
    /// Largest number of RANSAC samples.
    pub ransac_iterations: usize,
    /// Probability of drawing at least one all-inlier sample (stops RANSAC early).
    pub ransac_confidence: f64,
    /// Observations with a smaller disparity (pixels) are not used.
    pub min_disparity: f64,
    /// Fewer inliers than this: no motion.
    pub min_points: usize,
    /// Levenberg-Marquardt iterations of the refinement.
    pub refine_iterations: usize,
    /// Seed of the sampler (the same seed gives the same result).
    pub seed: u64,
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            pixel_sigma: 0.5,
            inlier_threshold_sigma: 4.0,
            ransac_iterations: 500,
            ransac_confidence: 0.999,
            min_disparity: 1.0,
            min_points: 6,
            refine_iterations: 20,
            seed: 0,
        }
    }
}

impl MotionParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        check_param(
            self.pixel_sigma.is_finite() && self.pixel_sigma > 0.0,
            "pixel_sigma",
            "a standard deviation > 0 px",
            self.pixel_sigma,
        )?;
        check_param(
            self.inlier_threshold_sigma.is_finite() && self.inlier_threshold_sigma > 0.0,
            "inlier_threshold_sigma",
            "a threshold > 0 (standard deviations)",
            self.inlier_threshold_sigma,
        )?;
        check_param(
            (1..=1_000_000).contains(&self.ransac_iterations),
            "ransac_iterations",
            "1..1000000",
            self.ransac_iterations as f64,
        )?;
        check_param(
            self.ransac_confidence > 0.0 && self.ransac_confidence < 1.0,
            "ransac_confidence",
            "a probability in (0, 1)",
            self.ransac_confidence,
        )?;
        check_param(
            self.min_disparity.is_finite() && self.min_disparity >= 0.0,
            "min_disparity",
            "a disparity >= 0 px",
            self.min_disparity,
        )?;
        check_param(
            self.min_points >= 3,
            "min_points",
            "at least 3 points",
            self.min_points as f64,
        )?;
        check_param(
            self.refine_iterations <= 1000,
            "refine_iterations",
            "0..1000",
            self.refine_iterations as f64,
        )?;
        Ok(())
    }
}

/// The outcome of the motion stage. When `ok` is false, `rotation`, `translation` and
/// `covariance` are the identity and zeros and must not be used; `reason` says why.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    pub ok: bool,
    pub reason: String,
    /// `a_from_b`: `p_a = rotation * p_b + translation`.
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
    /// Over `(x, y, z, rx, ry, rz)` of `a_from_b` in frame a (m², rad²).
    pub covariance: Matrix6<f64>,
    /// Per input row: used in the final estimate.
    pub inliers: Vec<bool>,
    /// Rows with a usable disparity in both frames.
    pub n_valid: usize,
    pub n_inliers: usize,
    /// RMS of the stereo reprojection residuals of the inliers after refinement (pixels).
    pub rms_px: f64,
    /// The a-posteriori variance factor `s² = RSS / (σ² dof)` (1 when the noise is as stated).
    pub variance_factor: f64,
}

impl Motion {
    fn failed(n: usize, n_valid: usize, reason: String) -> Self {
        Motion {
            ok: false,
            reason,
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
            covariance: Matrix6::zeros(),
            inliers: vec![false; n],
            n_valid,
            n_inliers: 0,
            rms_px: f64::NAN,
            variance_factor: f64::NAN,
        }
    }
}

/// A small deterministic generator (SplitMix64): RANSAC needs uniform indices, not crypto.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next() >> 11) as f64 / (1u64 << 53) as f64 * n as f64) as usize % n
    }
}
/// The triangulations of the usable points in both frames and their stereo covariances, with
/// `bound[k] = thr² (tr Σ_a + tr Σ_b)`: the largest eigenvalue of `Σ_a + R Σ_b Rᵀ` is at most its
/// trace, which does not depend on `R`, so `|e|² > bound[k]` proves the Mahalanobis distance above
/// the threshold without inverting anything.
struct Points {
    pa: Vec<Vector3<f64>>,
    pb: Vec<Vector3<f64>>,
    ca: Vec<Matrix3<f64>>,
    cb: Vec<Matrix3<f64>>,
    bound: Vec<f64>,
    /// Frame a's observations of the points and the camera, for the image-space gate.
    oa: Vec<[f64; 3]>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    baseline: f64,
    thr2: f64,
    /// `GATE_WIDTH² 2 thr² σ²`: the transfer `π(R X_b + t)` must land this close to frame a's
    /// observation (px², summed over `u_left, u_right, v`; both frames' noise, hence the 2).
    gate2: f64,
}

impl Points {
    /// Squared Mahalanobis distance of point `k` under `a_from_b` = (r, t): the discrepancy
    /// `e = X_a - (R X_b + t)` of the two triangulations, weighted by `(Σ_a + R Σ_b Rᵀ)⁻¹` from the
    /// stereo error model (χ² with 3 degrees of freedom for an inlier). Infinity for a point whose
    /// transfer falls behind camera a or lands farther than the gate from frame a's observation
    /// (the first-order 3D test alone lets far false matches through: at a disparity of 1-2 px the
    /// depth variance is so large that a wrong far point "agrees" in 3D while its disparity is off
    /// by many pixels); any value above `thr²` (without computing it exactly) for a point that the
    /// trace bound already rejects.
    #[inline]
    fn distance2(&self, k: usize, r: &Matrix3<f64>, t: &Vector3<f64>) -> f64 {
        let y = r * self.pb[k] + t;
        if y.z <= 1e-9 {
            return f64::INFINITY;
        }
        let iz = 1.0 / y.z;
        let o = &self.oa[k];
        let (ul, v) = (self.fx * y.x * iz + self.cx, self.fy * y.y * iz + self.cy);
        let ur = ul - self.fx * self.baseline * iz;
        let g = (o[0] - ul) * (o[0] - ul) + (o[1] - ur) * (o[1] - ur) + (o[2] - v) * (o[2] - v);
        if g > self.gate2 {
            return f64::INFINITY;
        }
        let e = self.pa[k] - y;
        if e.norm_squared() > self.bound[k] {
            return f64::INFINITY;
        }
        let m = self.ca[k] + r * self.cb[k] * r.transpose();
        // eᵀ m⁻¹ e = eᵀ adj(m) e / det(m), m symmetric.
        let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
        let (d, f, i) = (m[(1, 1)], m[(1, 2)], m[(2, 2)]);
        let (c00, c01, c02) = (d * i - f * f, c * f - b * i, b * f - c * d);
        let (c11, c12, c22) = (a * i - c * c, b * c - a * f, a * d - b * b);
        let det = a * c00 + b * c01 + c * c02;
        if det == 0.0 {
            return f64::INFINITY;
        }
        let q = e.x * (c00 * e.x + c01 * e.y + c02 * e.z)
            + e.y * (c01 * e.x + c11 * e.y + c12 * e.z)
            + e.z * (c02 * e.x + c12 * e.y + c22 * e.z);
        q / det
    }

    /// The number of inliers and the truncated cost `Σ min(d², thr²)` under (r, t); the inliers'
    /// indices replace the contents of `inl`.
    fn score(&self, r: &Matrix3<f64>, t: &Vector3<f64>, inl: &mut Vec<usize>) -> (usize, f64) {
        inl.clear();
        let (mut count, mut cost) = (0usize, 0.0);
        for k in 0..self.pa.len() {
            let d2 = self.distance2(k, r, t);
            if d2 <= self.thr2 {
                count += 1;
                cost += d2;
                inl.push(k);
            } else {
                cost += self.thr2;
            }
        }
        (count, cost)
    }

    /// Local optimisation of a hypothesis (LO-RANSAC, Chum, Matas & Kittler 2003): Gauss-Newton
    /// steps on `Σ eᵀ (Σ_a + R Σ_b Rᵀ)⁻¹ e` over the inliers of (r, t), the weights frozen at
    /// each step. A 3-point sample fits its own three points; on noisy far points it is accurate
    /// only near them, and its inlier ratio (hence RANSAC's stopping rule) says so. Returns None
    /// when the normal equations are singular.
    fn local_fit(
        &self,
        inl: &[usize],
        mut r: Matrix3<f64>,
        mut t: Vector3<f64>,
    ) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        for _ in 0..LOCAL_STEPS {
            let mut h = Matrix6::<f64>::zeros();
            let mut g = Vector6::<f64>::zeros();
            for &k in inl {
                let rx = r * self.pb[k];
                let e = self.pa[k] - rx - t;
                let m = (self.ca[k] + r * self.cb[k] * r.transpose()).try_inverse()?;
                // e(δt, δθ) = e - δt + [R X_b]x δθ for R = exp([δθ]x) R, t = t + δt.
                let hx = hat(&rx);
                let (mh, me) = (m * hx, m * e);
                let mut blk = h.fixed_view_mut::<3, 3>(0, 0);
                blk += m;
                let mut blk = h.fixed_view_mut::<3, 3>(0, 3);
                blk -= mh;
                let mut blk = h.fixed_view_mut::<3, 3>(3, 3);
                blk -= hx * mh;
                let mut gv = g.fixed_rows_mut::<3>(0);
                gv -= me;
                let mut gv = g.fixed_rows_mut::<3>(3);
                gv += hx.transpose() * me;
            }
            let hs = Matrix3::from(h.fixed_view::<3, 3>(0, 3));
            h.fixed_view_mut::<3, 3>(3, 0).copy_from(&hs.transpose());
            let d = h.cholesky()?.solve(&(-g));
            t += Vector3::new(d[0], d[1], d[2]);
            r = so3_exp(&Vector3::new(d[3], d[4], d[5]))
                .to_rotation_matrix()
                .into_inner()
                * r;
        }
        Some((r, t))
    }

    /// The indices of the inliers under (r, t).
    fn inliers(&self, r: &Matrix3<f64>, t: &Vector3<f64>) -> Vec<usize> {
        (0..self.pa.len())
            .filter(|&k| self.distance2(k, r, t) <= self.thr2)
            .collect()
    }
}

/// The motion `a_from_b` from `obs_a[i]` and `obs_b[i]`, rows `[u_left, u_right, v]` of the same
/// point `i` in frames a and b; robust to outlying rows.
///
/// Returns an error only for mismatched inputs or bad settings; a motion that cannot be estimated
/// (too few usable points, degenerate geometry) comes back with `ok = false` and a reason.
pub fn estimate_motion(
    obs_a: &[[f64; 3]],
    obs_b: &[[f64; 3]],
    cam: &StereoCamera,
    p: &MotionParams,
) -> Result<Motion, VisionError> {
    p.validate()?;
    if obs_a.len() != obs_b.len() {
        return Err(VisionError::ShapeMismatch {
            what: "obs_b".into(),
            expected: format!("{} rows, one per row of obs_a", obs_a.len()),
            got: format!("{} rows", obs_b.len()),
        });
    }
    let n = obs_a.len();
    if let Some(i) = obs_a
        .iter()
        .chain(obs_b)
        .position(|o| o.iter().any(|v| !v.is_finite()))
    {
        return Err(VisionError::InvalidParameter {
            name: if i < n { "obs_a" } else { "obs_b" }.into(),
            expected: "finite observations".into(),
            got: format!("NaN or infinity in row {}", i % n.max(1)),
        });
    }
    let thr2 = p.inlier_threshold_sigma * p.inlier_threshold_sigma;
    let mut valid = Vec::new();
    let mut pts = Points {
        pa: Vec::with_capacity(n),
        pb: Vec::with_capacity(n),
        ca: Vec::with_capacity(n),
        cb: Vec::with_capacity(n),
        bound: Vec::with_capacity(n),
        oa: Vec::with_capacity(n),
        fx: cam.fx,
        fy: cam.fy,
        cx: cam.cx,
        cy: cam.cy,
        baseline: cam.baseline_m,
        thr2,
        gate2: GATE_WIDTH * GATE_WIDTH * 2.0 * thr2 * p.pixel_sigma * p.pixel_sigma,
    };
    for i in 0..n {
        if let (Some(a), Some(b), Some(sa), Some(sb)) = (
            cam.triangulate(&obs_a[i], p.min_disparity),
            cam.triangulate(&obs_b[i], p.min_disparity),
            cam.point_covariance(&obs_a[i], p.pixel_sigma),
            cam.point_covariance(&obs_b[i], p.pixel_sigma),
        ) {
            valid.push(i);
            pts.pa.push(a);
            pts.pb.push(b);
            pts.bound.push(thr2 * (sa.trace() + sb.trace()));
            pts.oa.push(obs_a[i]);
            pts.ca.push(sa);
            pts.cb.push(sb);
        }
    }
    let (pa, pb) = (&pts.pa, &pts.pb);
    let nv = valid.len();
    if nv < p.min_points {
        return Ok(Motion::failed(
            n,
            nv,
            format!(
                "too few points to solve: {nv} of {n} rows have a disparity >= {} px in both frames, {} needed",
                p.min_disparity, p.min_points
            ),
        ));
    }
    // RANSAC over 3-point absolute orientations.
    let mut rng = SplitMix(p.seed ^ 0x5EED_0F50_1E60);
    let mut best: Option<Hypothesis> = None;
    // The inliers of the current sample, of a trial fit, and of the best hypothesis.
    let (mut cur, mut trial, mut best_inl) = (Vec::new(), Vec::new(), Vec::new());
    let mut needed = p.ransac_iterations as f64;
    let mut it = 0usize;
    let scale = pb.iter().map(|q| q.norm()).fold(0.0, f64::max).max(1e-9);
    while (it as f64) < needed.min(p.ransac_iterations as f64) {
        it += 1;
        let i0 = rng.below(nv);
        let mut i1 = rng.below(nv);
        let mut i2 = rng.below(nv);
        if nv >= 3 {
            while i1 == i0 {
                i1 = rng.below(nv);
            }
            while i2 == i0 || i2 == i1 {
                i2 = rng.below(nv);
            }
        }
        let (b0, b1, b2) = (pb[i0], pb[i1], pb[i2]);
        if (b1 - b0).cross(&(b2 - b0)).norm() < 1e-6 * scale * scale {
            continue;
        }
        let Ok(sim) = umeyama(&[b0, b1, b2], &[pa[i0], pa[i1], pa[i2]], false) else {
            continue;
        };
        let (mut r, mut t) = (sim.rotation, sim.translation);
        let (mut count, mut cost) = pts.score(&r, &t, &mut cur);
        let beats = |count: usize, cost: f64, best: &Option<Hypothesis>| match best {
            None => true,
            Some((bn, bc, _, _)) => count > *bn || (count == *bn && cost < *bc),
        };
        if beats(count, cost, &best) {
            // A new best: fit it to its inliers and keep the fit where it scores better.
            // Repeated while it gains inliers: each fit's inliers reach farther from the sample.
            for _ in 0..LOCAL_ROUNDS {
                if count < 3 {
                    break;
                }
                let Some((r2, t2)) = pts.local_fit(&cur, r, t) else {
                    break;
                };
                let (c2, k2) = pts.score(&r2, &t2, &mut trial);
                if !(c2 > count || (c2 == count && k2 < cost)) {
                    break;
                }
                let gained = c2 > count;
                (r, t, count, cost) = (r2, t2, c2, k2);
                std::mem::swap(&mut cur, &mut trial);
                if !gained {
                    break;
                }
            }
            let w = count as f64 / nv as f64;
            if w > 0.0 {
                let den = (1.0 - w.powi(3)).max(1e-12).ln();
                needed = if den < 0.0 {
                    ((1.0 - p.ransac_confidence).ln() / den).ceil().max(1.0)
                } else {
                    needed
                };
            }
            best = Some((count, cost, r, t));
            std::mem::swap(&mut best_inl, &mut cur);
        }
    }
    let Some((_, _, mut r, mut t)) = best else {
        return Ok(Motion::failed(
            n,
            nv,
            "degenerate geometry: every sample of three points was (nearly) collinear".into(),
        ));
    };
    let mut inl = best_inl;
    // Refine, then re-classify: a point must agree in 3D under the refined motion (Mahalanobis) and,
    // if it took part in the refinement, fit it: its residual at the optimum, with the point
    // re-estimated, is χ² with 3 degrees of freedom in units of σ². Repeat until the set is stable.
    let sigma2 = p.pixel_sigma * p.pixel_sigma;
    let mut refined = None;
    // Each round starts from the points the previous one refined (the triangulations of frame b
    // for the points new to the set).
    let mut xcur = pb.clone();
    for _round in 0..4 {
        if inl.len() < p.min_points {
            refined = None;
            break;
        }
        let xb: Vec<Vector3<f64>> = inl.iter().map(|&k| xcur[k]).collect();
        let oa: Vec<[f64; 3]> = inl.iter().map(|&k| obs_a[valid[k]]).collect();
        let ob: Vec<[f64; 3]> = inl.iter().map(|&k| obs_b[valid[k]]).collect();
        let Some(rf) = refine(cam, r, t, &xb, &oa, &ob, p.refine_iterations) else {
            break;
        };
        r = rf.r;
        t = rf.t;
        for (&k, x) in inl.iter().zip(&rf.x) {
            xcur[k] = *x;
        }
        let mut fit = vec![true; nv];
        for (&k, &e2) in inl.iter().zip(&rf.point_rss) {
            fit[k] = e2 <= thr2 * sigma2;
        }
        let agree = pts.inliers(&r, &t);
        let new_inl: Vec<usize> = agree.into_iter().filter(|&k| fit[k]).collect();
        refined = Some((inl.clone(), rf));
        if new_inl == inl {
            break;
        }
        inl = new_inl;
    }
    let Some((inl, rf)) = refined else {
        return Ok(Motion::failed(
            n,
            nv,
            format!(
                "too few inliers: {} of {nv} points agree on a motion within {} sigma, {} needed",
                inl.len(),
                p.inlier_threshold_sigma,
                p.min_points
            ),
        ));
    };
    let ni = inl.len();
    let dof = (3 * ni).saturating_sub(6).max(1) as f64;
    let s2 = rf.rss / (sigma2 * dof);
    let Some(info_inv) = rf.schur.try_inverse() else {
        return Ok(Motion::failed(
            n,
            nv,
            "singular motion problem: the points do not constrain all six degrees of freedom"
                .into(),
        ));
    };
    let mut cov = info_inv * (sigma2 * s2.max(1.0));
    cov = 0.5 * (cov + cov.transpose());
    if !cov.iter().all(|v| v.is_finite()) || (0..6).any(|k| cov[(k, k)] <= 0.0) {
        return Ok(Motion::failed(
            n,
            nv,
            "singular motion problem: the covariance is not positive definite".into(),
        ));
    }
    let mut mask = vec![false; n];
    for &k in &inl {
        mask[valid[k]] = true;
    }
    Ok(Motion {
        ok: true,
        reason: String::new(),
        rotation: rf.r,
        translation: rf.t,
        covariance: cov,
        inliers: mask,
        n_valid: nv,
        n_inliers: ni,
        rms_px: (rf.rss / (6 * ni) as f64).sqrt(),
        variance_factor: s2,
    })
}

#[cfg(test)]
mod tests;
