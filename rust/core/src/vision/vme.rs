//! The online stereo visual motion estimator: one rectified pair at a time.
//!
//! Per pair: Harris corners in the left image, their stereo observations (ZNCC along the row),
//! matching against the previous frame's corners around the position predicted by the last motion,
//! then the robust motion `cam_prev_from_cam_curr` with its covariance. The quality is judged as the
//! paper does in zone C of Fig. 10: with fewer than `min_tracked3` points tracked across three
//! consecutive images the estimate is marked unreliable and its covariance inflated, so that a
//! filter gives it less weight; with too few points to solve there is no motion, and a reason. A
//! frame with too few stereo points (black, textureless) does not replace the previous frame, so
//! the next motion spans the gap (its `t0` says from when).

use super::camera::StereoCamera;
use super::features::{Corner, Detector, DetectorParams};
use super::image::Integral;
use super::motion::{estimate_motion, Motion, MotionParams};
use super::stereo::{Matcher, Prepared, StereoParams};
use super::track::{match_frames, TrackParams};
use super::{check_param, GrayImage, VisionError};
use crate::geometry::{so3_exp, so3_log};
use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3};

/// Every setting of the estimator, each stage's in its own struct.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VmeParams {
    pub detector: DetectorParams,
    pub stereo: StereoParams,
    pub track: TrackParams,
    pub motion: MotionParams,
    /// Search half-size (pixels) when there is no motion to predict from (the first pair, or after
    /// a failure); a last retry searches 2.5 times wider.
    pub initial_search_radius_px: f64,
    /// The paper's zone C threshold: fewer points tracked across three images make the estimate
    /// unreliable.
    pub min_tracked3: usize,
    /// An unreliable estimate's covariance is multiplied by this times `min_tracked3 / n` (n the
    /// count that fell short).
    pub unreliable_inflation: f64,
}

impl Default for VmeParams {
    fn default() -> Self {
        VmeParams {
            detector: DetectorParams::default(),
            stereo: StereoParams::default(),
            track: TrackParams::default(),
            motion: MotionParams::default(),
            initial_search_radius_px: 100.0,
            min_tracked3: 30,
            unreliable_inflation: 10.0,
        }
    }
}

impl VmeParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        self.detector.validate()?;
        self.stereo.validate()?;
        self.track.validate()?;
        self.motion.validate()?;
        check_param(
            self.initial_search_radius_px.is_finite() && self.initial_search_radius_px >= 1.0,
            "initial_search_radius_px",
            "a radius >= 1 pixel",
            self.initial_search_radius_px,
        )?;
        check_param(
            self.unreliable_inflation.is_finite() && self.unreliable_inflation >= 1.0,
            "unreliable_inflation",
            "a factor >= 1",
            self.unreliable_inflation,
        )?;
        Ok(())
    }
}

/// One motion estimate between two frames.
///
/// `rotation` and `translation` are `a_from_b` = `cam_prev_from_cam_curr` (`p_prev = R p_curr + t`,
/// metres); `covariance` is over `(x, y, z, rx, ry, rz)` in the previous camera frame (m², rad²),
/// already inflated when `reliable` is false. When `ok` is false there is no motion: the
/// rotation, translation and covariance are the identity and zeros and `reason` says why.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionEstimate {
    pub ok: bool,
    pub reliable: bool,
    pub reason: String,
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
    pub covariance: Matrix6<f64>,
    pub t0: f64,
    pub t1: f64,
    pub n_features: usize,
    pub n_stereo: usize,
    pub n_tracked: usize,
    pub n_tracked3: usize,
    pub n_inliers: usize,
    pub rms_px: f64,
    pub variance_factor: f64,
}

impl MotionEstimate {
    /// The estimate from a motion, judged on `count` (points tracked across three images, or the
    /// inliers where no third image exists) against `min_count`.
    pub fn judge(
        m: &Motion,
        t0: f64,
        t1: f64,
        count: usize,
        what: &str,
        min_count: usize,
        inflation: f64,
    ) -> Self {
        let mut e = MotionEstimate {
            ok: m.ok,
            reliable: false,
            reason: m.reason.clone(),
            rotation: m.rotation,
            translation: m.translation,
            covariance: m.covariance,
            t0,
            t1,
            n_features: 0,
            n_stereo: 0,
            n_tracked: m.inliers.len(),
            n_tracked3: 0,
            n_inliers: m.n_inliers,
            rms_px: m.rms_px,
            variance_factor: m.variance_factor,
        };
        if !m.ok {
            return e;
        }
        if count >= min_count {
            e.reliable = true;
        } else {
            let factor = inflation * (min_count as f64 / count.max(1) as f64);
            e.covariance *= factor;
            e.reason = format!(
                "unreliable: {count} {what} (fewer than {min_count}); covariance inflated x{factor:.1}"
            );
        }
        e
    }

    fn failed(t0: f64, t1: f64, reason: String) -> Self {
        MotionEstimate {
            ok: false,
            reliable: false,
            reason,
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
            covariance: Matrix6::zeros(),
            t0,
            t1,
            n_features: 0,
            n_stereo: 0,
            n_tracked: 0,
            n_tracked3: 0,
            n_inliers: 0,
            rms_px: f64::NAN,
            variance_factor: f64::NAN,
        }
    }
}

struct Frame {
    t: f64,
    index: usize,
    left: Vec<u8>,
    integral: Integral,
    corners: Vec<(usize, usize)>,
    obs: Vec<[f64; 3]>,
    track_len: Vec<u32>,
}

/// The buffers of the per-pair stages, kept from one pair to the next (no allocation per pair
/// once the sizes are reached).
#[derive(Default)]
struct Work {
    detector: Detector,
    matchers: [Matcher; 2],
    corners: Vec<Corner>,
    stereo: [Vec<Option<[f64; 3]>>; 2],
    /// Integral images and left-image copies of frames gone, to be refilled.
    integrals: Vec<Integral>,
    lefts: Vec<Vec<u8>>,
}

/// The online estimator. Feed it rectified pairs in time order with [`StereoVme::process`].
pub struct StereoVme {
    camera: StereoCamera,
    params: VmeParams,
    prev: Option<Frame>,
    /// The last motion and the time it spanned, for predicting where corners go.
    last: Option<(Matrix3<f64>, Vector3<f64>, f64)>,
    /// Threads of the per-pair stages (1 or 2, see `set_threads`); the results do not depend on it.
    threads: usize,
    work: Work,
}

impl StereoVme {
    pub fn new(camera: StereoCamera, params: VmeParams) -> Result<Self, VisionError> {
        params.validate()?;
        Ok(StereoVme {
            camera,
            params,
            prev: None,
            last: None,
            threads: 1,
            work: Work::default(),
        })
    }

    /// The threads the per-pair stages use (`n` clamped to 1..=2; the estimates are the same for
    /// any count). One by default: on the shared two-core benchmark machine (load 2.5-2.9) the
    /// second thread made a pair slower and far less steady (side_by_side, alternating runs: 7.4
    /// and 11.6 ms per pair with two threads, 5.4 and 5.9 ms with one), since each scoped join waits
    /// for a thread the scheduler may not run for a while; two pay off on an idle machine only.
    pub fn set_threads(&mut self, n: usize) {
        self.threads = n.clamp(1, 2);
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn camera(&self) -> &StereoCamera {
        &self.camera
    }

    pub fn params(&self) -> &VmeParams {
        &self.params
    }

    /// Forgets the previous frame (the next pair starts afresh).
    pub fn reset(&mut self) {
        self.prev = None;
        self.last = None;
    }

    /// The motion from the previous pair to this one (`t`, seconds).
    ///
    /// Errors: images whose size differs from each other or from the camera, or a time that does
    /// not follow the previous frame's.
    pub fn process(
        &mut self,
        t: f64,
        left: &GrayImage<'_>,
        right: &GrayImage<'_>,
    ) -> Result<MotionEstimate, VisionError> {
        let cam = self.camera;
        let size = |img: &GrayImage<'_>| (img.width(), img.height());
        for (name, img) in [("left", left), ("right", right)] {
            if size(img) != (cam.width, cam.height) {
                return Err(VisionError::ShapeMismatch {
                    what: name.into(),
                    expected: format!(
                        "an image of the camera's size (H, W) = ({}, {})",
                        cam.height, cam.width
                    ),
                    got: format!("({}, {})", img.height(), img.width()),
                });
            }
        }
        if !t.is_finite() {
            return Err(VisionError::InvalidParameter {
                name: "t".into(),
                expected: "a finite time (s)".into(),
                got: format!("{t}"),
            });
        }
        if let Some(p) = &self.prev {
            if t <= p.t {
                return Err(VisionError::TimeNotIncreasing {
                    previous: p.t,
                    got: t,
                });
            }
        }
        let pr = &self.params;
        let work = &mut self.work;
        let two = self.threads >= 2;
        // Detection in the left image; meanwhile (on a second thread) both integral images.
        let (mut li, mut ri) = (
            work.integrals.pop().unwrap_or_default(),
            work.integrals.pop().unwrap_or_default(),
        );
        let mut left_copy = work.lefts.pop().unwrap_or_default();
        left_copy.clear();
        {
            let copy_and_integrate = |li: &mut Integral, ri: &mut Integral, copy: &mut Vec<u8>| {
                li.compute(left);
                ri.compute(right);
                for y in 0..cam.height {
                    copy.extend_from_slice(left.row(y));
                }
            };
            let (detector, corners) = (&mut work.detector, &mut work.corners);
            if two {
                std::thread::scope(|s| {
                    s.spawn(|| copy_and_integrate(&mut li, &mut ri, &mut left_copy));
                    detector.detect_into(left, &pr.detector, corners);
                });
            } else {
                detector.detect_into(left, &pr.detector, corners);
                copy_and_integrate(&mut li, &mut ri, &mut left_copy);
            }
        }
        let lp = Prepared {
            img: *left,
            integral: li,
        };
        let rp = Prepared {
            img: *right,
            integral: ri,
        };
        // Stereo matching, the corners in two halves on two threads.
        let corners = &work.corners;
        {
            let [m0, m1] = &mut work.matchers;
            let [s0, s1] = &mut work.stereo;
            if two && corners.len() >= 32 {
                let (c0, c1) = corners.split_at(corners.len() / 2);
                std::thread::scope(|s| {
                    s.spawn(|| m1.match_into(&lp, &rp, c1, &pr.stereo, s1));
                    m0.match_into(&lp, &rp, c0, &pr.stereo, s0);
                });
            } else {
                m0.match_into(&lp, &rp, corners, &pr.stereo, s0);
                s1.clear();
            }
        }
        work.integrals.push(rp.integral);
        let mut pts = Vec::new();
        let mut obs = Vec::new();
        for (c, o) in corners
            .iter()
            .zip(work.stereo[0].iter().chain(&work.stereo[1]))
        {
            if let Some(o) = o {
                pts.push((c.x, c.y));
                obs.push(*o);
            }
        }
        let (n_features, n_stereo) = (corners.len(), pts.len());
        let Some(mut prev) = self.prev.take() else {
            let n = pts.len();
            self.prev = Some(Frame {
                t,
                index: 0,
                left: left_copy,
                integral: lp.integral,
                corners: pts,
                obs,
                track_len: vec![1; n],
            });
            let mut e = MotionEstimate::failed(
                t,
                t,
                "first frame: no previous frame to measure a motion from".into(),
            );
            e.n_features = n_features;
            e.n_stereo = n_stereo;
            return Ok(e);
        };
        let identical = prev.left == left_copy;
        let prev_img = Prepared {
            img: GrayImage::contiguous(&prev.left, cam.width, cam.height)?,
            integral: std::mem::take(&mut prev.integral),
        };
        let dt = t - prev.t;
        let predict = |last: Option<(Matrix3<f64>, Vector3<f64>, f64)>| -> Vec<(f64, f64)> {
            // Constant velocity: the last motion scaled to this interval (once, not per point).
            let scaled = last.map(|(r, tr, dt_last)| {
                let s = (dt / dt_last).clamp(0.0, 3.0);
                let phi = so3_log(&UnitQuaternion::from_matrix(&r)) * s;
                let rs = so3_exp(&phi).to_rotation_matrix().into_inner();
                (rs.transpose(), tr * s)
            });
            prev.obs
                .iter()
                .zip(&prev.corners)
                .map(|(o, &(x, y))| {
                    let fallback = (x as f64, y as f64);
                    let Some((rt, ts)) = scaled else {
                        return fallback;
                    };
                    let Some(p) = cam.triangulate(o, pr.stereo.min_disparity) else {
                        return fallback;
                    };
                    match cam.project(&(rt * (p - ts))) {
                        Some(q) => (q[0], q[2]),
                        None => fallback,
                    }
                })
                .collect()
        };
        let attempt = |last: Option<(Matrix3<f64>, Vector3<f64>, f64)>,
                       radius: f64|
         -> Result<(Vec<(usize, usize)>, Motion), VisionError> {
            let predicted = predict(last);
            let pairs = match_frames(
                &prev_img,
                &prev.corners,
                &predicted,
                &lp,
                &pts,
                &pr.track,
                radius,
            );
            let oa: Vec<[f64; 3]> = pairs.iter().map(|&(i, _)| prev.obs[i]).collect();
            let ob: Vec<[f64; 3]> = pairs.iter().map(|&(_, j)| obs[j]).collect();
            let m = estimate_motion(&oa, &ob, &cam, &pr.motion)?;
            Ok((pairs, m))
        };
        let (mut pairs, mut m) = if self.last.is_some() {
            attempt(self.last, pr.track.search_radius_px)?
        } else {
            attempt(None, pr.initial_search_radius_px)?
        };
        // The prediction may be what failed (a sudden tilt): search again around the old positions,
        // then, as a last resort, in a window 2.5 times wider (a fast rotation between frames).
        let retries = [
            (self.last.is_some(), pr.initial_search_radius_px),
            (true, 2.5 * pr.initial_search_radius_px),
        ];
        for (when, radius) in retries {
            if when && (!m.ok || m.n_inliers < pr.min_tracked3) {
                let (p2, m2) = attempt(None, radius)?;
                if m2.ok && (!m.ok || m2.n_inliers > m.n_inliers) {
                    pairs = p2;
                    m = m2;
                }
            }
        }
        prev.integral = prev_img.integral;
        let mut track_len = vec![1u32; pts.len()];
        let mut n3 = 0;
        for (k, &(i, j)) in pairs.iter().enumerate() {
            if m.ok && m.inliers[k] {
                track_len[j] = prev.track_len[i] + 1;
                if prev.track_len[i] >= 2 {
                    n3 += 1;
                }
            }
        }
        let three_images = prev.index >= 1;
        let (count, what) = if three_images {
            (n3, "points tracked across three images")
        } else {
            (m.n_inliers, "inliers (first motion: no third image yet)")
        };
        let mut e = MotionEstimate::judge(
            &m,
            prev.t,
            t,
            count,
            what,
            pr.min_tracked3,
            pr.unreliable_inflation,
        );
        if !m.ok {
            e.reason = if n_features == 0 {
                "no interest points in the left image (black or textureless?)".into()
            } else if n_stereo < pr.motion.min_points {
                format!(
                    "too few stereo matches: {n_stereo} of {n_features} interest points ({} needed); {}",
                    pr.motion.min_points, m.reason
                )
            } else {
                format!(
                    "{} matched to the previous frame; {}",
                    pairs.len(),
                    m.reason
                )
            };
        } else if identical {
            e.reliable = false;
            e.covariance = m.covariance * pr.unreliable_inflation;
            e.reason = format!(
                "identical frames: the image did not change at all (a frozen camera?); zero motion, covariance inflated x{}",
                pr.unreliable_inflation
            );
        }
        e.n_features = n_features;
        e.n_stereo = n_stereo;
        e.n_tracked = pairs.len();
        e.n_tracked3 = n3;
        if n_stereo < pr.motion.min_points {
            // This frame cannot anchor the next motion: the previous frame stays the reference, so
            // that the next motion spans the gap.
            e.reason
                .push_str("; the previous frame stays the reference");
            self.prev = Some(prev);
            self.work.integrals.push(lp.integral);
            self.work.lefts.push(left_copy);
            return Ok(e);
        }
        self.last = if m.ok {
            Some((m.rotation, m.translation, dt))
        } else {
            None
        };
        self.work.integrals.push(std::mem::take(&mut prev.integral));
        self.work.lefts.push(std::mem::take(&mut prev.left));
        self.prev = Some(Frame {
            t,
            index: prev.index + 1,
            left: left_copy,
            integral: lp.integral,
            corners: pts,
            obs,
            track_len,
        });
        Ok(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 320;
    const H: usize = 240;
    const F: f64 = 300.0;
    const B: f64 = 0.1;
    const Z: f64 = 1.5;

    fn cam() -> StereoCamera {
        StereoCamera::new(F, F, 159.5, 119.5, B, W, H).unwrap()
    }

    /// A smooth random texture (a sum of sinusoids), defined at any real position.
    fn texture() -> impl Fn(f64, f64) -> u8 {
        let mut s: u64 = 99;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let waves: Vec<(f64, f64, f64, f64)> = (0..60)
            .map(|_| {
                let a = next() * std::f64::consts::TAU;
                let k = 0.08 + 0.5 * next();
                (
                    k * a.cos(),
                    k * a.sin(),
                    next() * std::f64::consts::TAU,
                    next(),
                )
            })
            .collect();
        move |x, y| {
            let v: f64 = waves
                .iter()
                .map(|(a, b, ph, amp)| amp * (a * x + b * y + ph).sin())
                .sum();
            (128.0 + 25.0 * v).clamp(0.0, 255.0) as u8
        }
    }

    /// The pair seen by the rig translated by `tx` metres along its x axis, facing a fronto-parallel
    /// textured plane at depth Z: the plane shifts by `F tx / Z` pixels, disparity `F B / Z`.
    fn pair(tex: &impl Fn(f64, f64) -> u8, tx: f64) -> (Vec<u8>, Vec<u8>) {
        let shift = F * tx / Z;
        let d = F * B / Z;
        let mut l = vec![0u8; W * H];
        let mut r = vec![0u8; W * H];
        for y in 0..H {
            for x in 0..W {
                l[y * W + x] = tex(x as f64 + shift, y as f64);
                r[y * W + x] = tex(x as f64 + shift + d, y as f64);
            }
        }
        (l, r)
    }

    fn feed(vme: &mut StereoVme, t: f64, p: &(Vec<u8>, Vec<u8>)) -> MotionEstimate {
        let l = GrayImage::contiguous(&p.0, W, H).unwrap();
        let r = GrayImage::contiguous(&p.1, W, H).unwrap();
        vme.process(t, &l, &r).unwrap()
    }

    #[test]
    fn a_sideways_motion_over_a_plane_is_measured_and_three_image_tracks_counted() {
        let tex = texture();
        let mut vme = StereoVme::new(cam(), VmeParams::default()).unwrap();
        let first = feed(&mut vme, 0.0, &pair(&tex, 0.0));
        assert!(!first.ok && first.reason.contains("first frame"));
        let steps = [0.02, 0.045, 0.07];
        let mut prev = 0.0;
        for (k, &tx) in steps.iter().enumerate() {
            let e = feed(&mut vme, (k + 1) as f64, &pair(&tex, tx));
            assert!(e.ok, "{}", e.reason);
            // cam_prev_from_cam_curr: the current camera sits (tx - prev) to the right.
            let err = (e.translation - Vector3::new(tx - prev, 0.0, 0.0)).norm();
            assert!(
                err < 2e-3,
                "step {k}: translation {:?}, error {err}",
                e.translation
            );
            assert!((e.rotation - Matrix3::identity()).norm() < 5e-3);
            assert!(e.n_inliers >= 30, "{} inliers", e.n_inliers);
            if k == 0 {
                assert_eq!(e.n_tracked3, 0);
            } else {
                assert!(e.n_tracked3 >= 30, "{} three-image tracks", e.n_tracked3);
                assert!(e.reliable, "{}", e.reason);
            }
            prev = tx;
        }
    }

    #[test]
    fn one_thread_and_two_give_the_same_estimates() {
        let tex = texture();
        let mut one = StereoVme::new(cam(), VmeParams::default()).unwrap();
        one.set_threads(1);
        let mut two = StereoVme::new(cam(), VmeParams::default()).unwrap();
        two.set_threads(2);
        assert_eq!((one.threads(), two.threads()), (1, 2));
        let black = (vec![0u8; W * H], vec![0u8; W * H]);
        for (k, tx) in [0.0, 0.02, -1.0, 0.045, 0.07].into_iter().enumerate() {
            let p = if tx < 0.0 {
                black.clone()
            } else {
                pair(&tex, tx)
            };
            let (a, b) = (feed(&mut one, k as f64, &p), feed(&mut two, k as f64, &p));
            // (Debug prints every f64 to the bit, and NaN like NaN)
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "pair {k}");
            assert!(k == 0 || tx < 0.0 || a.ok, "{}", a.reason);
        }
    }

    #[test]
    fn a_black_frame_gives_no_motion_and_does_not_replace_the_reference() {
        let tex = texture();
        let mut vme = StereoVme::new(cam(), VmeParams::default()).unwrap();
        feed(&mut vme, 0.0, &pair(&tex, 0.0));
        let black = (vec![0u8; W * H], vec![0u8; W * H]);
        let e = feed(&mut vme, 1.0, &black);
        assert!(
            !e.ok && e.reason.contains("no interest points"),
            "{}",
            e.reason
        );
        let e = feed(&mut vme, 2.0, &pair(&tex, 0.03));
        assert!(e.ok && e.t0 == 0.0 && e.t1 == 2.0, "{}", e.reason);
        assert!((e.translation.x - 0.03).abs() < 2e-3);
    }

    #[test]
    fn identical_frames_are_not_trusted() {
        let tex = texture();
        let p = pair(&tex, 0.0);
        let mut vme = StereoVme::new(cam(), VmeParams::default()).unwrap();
        feed(&mut vme, 0.0, &p);
        let e = feed(&mut vme, 1.0, &p);
        assert!(e.ok && !e.reliable && e.reason.contains("identical"));
        assert!(e.translation.norm() < 1e-9);
    }

    #[test]
    fn wrong_sizes_and_times_are_errors() {
        let tex = texture();
        let p = pair(&tex, 0.0);
        let mut vme = StereoVme::new(cam(), VmeParams::default()).unwrap();
        let l = GrayImage::contiguous(&p.0, W, H).unwrap();
        let small = GrayImage::contiguous(&p.1[..W * (H - 1)], W, H - 1).unwrap();
        assert!(matches!(
            vme.process(0.0, &l, &small),
            Err(VisionError::ShapeMismatch { .. })
        ));
        let r = GrayImage::contiguous(&p.1, W, H).unwrap();
        vme.process(1.0, &l, &r).unwrap();
        assert!(matches!(
            vme.process(1.0, &l, &r),
            Err(VisionError::TimeNotIncreasing { .. })
        ));
        assert!(vme.process(f64::NAN, &l, &r).is_err());
        let bad = VmeParams {
            unreliable_inflation: 0.5,
            ..Default::default()
        };
        assert!(StereoVme::new(cam(), bad).is_err());
    }
}
