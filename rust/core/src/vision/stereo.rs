//! Stereo matching on a rectified pair: ZNCC correlation along the epipolar row, a left-right
//! consistency check, and a parabola through the correlation peak for sub-pixel disparity.
//!
//! For a left patch `L` and a right patch `R` of `n` pixels the zero-mean normalised
//! cross-correlation is `(n ΣLR - ΣL ΣR) / sqrt((n ΣL² - (ΣL)²)(n ΣR² - (ΣR)²))`, in [-1, 1];
//! patch sums come from integral images, so only `ΣLR` is computed per disparity.

use super::camera::StereoCamera;
use super::features::Corner;
use super::image::Integral;
use super::{check_param, parabola_offset, GrayImage, VisionError};
use nalgebra::{Matrix3, Vector3};

/// Settings of the stereo matcher.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoParams {
    /// Half-size of the correlation window (pixels).
    pub patch_radius: usize,
    /// Largest disparity searched (pixels).
    pub max_disparity: usize,
    /// Smallest disparity accepted (pixels): farther points carry little depth.
    pub min_disparity: f64,
    /// Minimum ZNCC of a match.
    pub min_zncc: f64,
    /// Minimum standard deviation of a patch (grey levels): flatter patches cannot be matched.
    pub min_patch_std: f64,
}

impl Default for StereoParams {
    fn default() -> Self {
        StereoParams {
            patch_radius: 4,
            max_disparity: 160,
            min_disparity: 1.0,
            min_zncc: 0.8,
            min_patch_std: 3.0,
        }
    }
}

impl StereoParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        check_param(
            (1..=10).contains(&self.patch_radius),
            "patch_radius",
            "1..10 pixels",
            self.patch_radius as f64,
        )?;
        check_param(
            (2..=2000).contains(&self.max_disparity),
            "max_disparity",
            "2..2000 pixels",
            self.max_disparity as f64,
        )?;
        check_param(
            self.min_disparity.is_finite()
                && self.min_disparity >= 0.0
                && self.min_disparity < self.max_disparity as f64,
            "min_disparity",
            "a disparity >= 0 below max_disparity",
            self.min_disparity,
        )?;
        check_param(
            self.min_zncc.is_finite() && self.min_zncc > -1.0 && self.min_zncc < 1.0,
            "stereo_min_zncc",
            "a correlation in (-1, 1)",
            self.min_zncc,
        )?;
        check_param(
            self.min_patch_std.is_finite() && self.min_patch_std >= 0.0,
            "min_patch_std",
            "a standard deviation >= 0 (grey levels)",
            self.min_patch_std,
        )?;
        Ok(())
    }
}

/// An image with its integral images, ready for correlations.
pub struct Prepared<'a> {
    pub img: GrayImage<'a>,
    pub(crate) integral: Integral,
}

impl<'a> Prepared<'a> {
    pub fn new(img: GrayImage<'a>) -> Self {
        let integral = Integral::new(&img);
        Prepared { img, integral }
    }
}

/// Sum, sum of squares and count of the `(2r+1)²` patch centred on `(x, y)` (inside the image).
#[inline]
pub(crate) fn stats(p: &Prepared<'_>, x: usize, y: usize, r: usize) -> (i64, i64) {
    p.integral.box_stats(x - r, y - r, x + r + 1, y + r + 1)
}

/// ZNCC between the patch of `a` at `(xa, ya)` and the patch of `b` at `(xb, yb)`; both inside
/// their images. `sa` are `a`'s patch statistics. Returns -1 for a flat patch.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn zncc(
    a: &Prepared<'_>,
    xa: usize,
    ya: usize,
    sa: (i64, i64),
    b: &Prepared<'_>,
    xb: usize,
    yb: usize,
    r: usize,
) -> f64 {
    let n = ((2 * r + 1) * (2 * r + 1)) as i64;
    let (sb, qb) = stats(b, xb, yb, r);
    let var_a = n * sa.1 - sa.0 * sa.0;
    let var_b = n * qb - sb * sb;
    if var_a <= 0 || var_b <= 0 {
        return -1.0;
    }
    let mut dot: u32 = 0;
    for dy in 0..=2 * r {
        let ra = &a.img.row(ya + dy - r)[xa - r..=xa + r];
        let rb = &b.img.row(yb + dy - r)[xb - r..=xb + r];
        dot += ra
            .iter()
            .zip(rb)
            .map(|(&p, &q)| p as u32 * q as u32)
            .sum::<u32>();
    }
    let num = (n * dot as i64 - sa.0 * sb) as f64;
    num / ((var_a as f64) * (var_b as f64)).sqrt()
}

/// Whether the patch at `(x, y)` has at least `min_std` grey levels of standard deviation.
#[inline]
pub(crate) fn textured(s: (i64, i64), r: usize, min_std: f64) -> bool {
    let n = ((2 * r + 1) * (2 * r + 1)) as f64;
    let var = (s.1 as f64 - (s.0 as f64).powi(2) / n) / n;
    var > min_std * min_std && var > 0.0
}

/// `dots[k]` = Σ patch(a at (xa, y)) · patch(b at (xb0 + k, y)) for k in 0..count; the patches of
/// `b` slide along the row, so each step is a multiply-add over contiguous pixels.
#[allow(clippy::too_many_arguments)]
fn sliding_dots(
    a: &Prepared<'_>,
    xa: usize,
    b: &Prepared<'_>,
    xb0: usize,
    y: usize,
    count: usize,
    r: usize,
    dots: &mut Vec<u32>,
) {
    dots.clear();
    dots.resize(count, 0);
    for dy in 0..=2 * r {
        let ra = &a.img.row(y + dy - r)[xa - r..=xa + r];
        let rb = b.img.row(y + dy - r);
        for (dx, &p) in ra.iter().enumerate() {
            let p = p as u32;
            let seg = &rb[xb0 - r + dx..xb0 - r + dx + count];
            for (acc, &q) in dots.iter_mut().zip(seg) {
                *acc += p * q as u32;
            }
        }
    }
}

/// The ZNCC of the patch of `a` at `(x, y)` against the patches of `b` along the same row, at
/// disparities `0..=dmax` in the direction `sign` (-1: b is the right image, to the left of x).
/// Returns the best disparity; `costs[d]` holds every correlation.
#[allow(clippy::too_many_arguments)]
fn search_row(
    a: &Prepared<'_>,
    b: &Prepared<'_>,
    x: usize,
    y: usize,
    sign: isize,
    p: &StereoParams,
    costs: &mut Vec<f64>,
    dots: &mut Vec<u32>,
) -> Option<usize> {
    let r = p.patch_radius;
    let w = b.img.width();
    let dmax = if sign < 0 {
        p.max_disparity.min(x.checked_sub(r)?)
    } else {
        p.max_disparity.min((w - 1 - r).checked_sub(x)?)
    };
    let n = ((2 * r + 1) * (2 * r + 1)) as i64;
    let sa = stats(a, x, y, r);
    let var_a = n * sa.1 - sa.0 * sa.0;
    // The leftmost patch of b searched, and where disparity d sits in `dots`.
    let xb0 = if sign < 0 { x - dmax } else { x };
    sliding_dots(a, x, b, xb0, y, dmax + 1, r, dots);
    costs.clear();
    for d in 0..=dmax {
        let k = if sign < 0 { dmax - d } else { d };
        let xb = xb0 + k;
        let (sb, qb) = stats(b, xb, y, r);
        let var_b = n * qb - sb * sb;
        costs.push(if var_a <= 0 || var_b <= 0 {
            -1.0
        } else {
            (n * dots[k] as i64 - sa.0 * sb) as f64 / ((var_a as f64) * (var_b as f64)).sqrt()
        });
    }
    let (best, _) = costs.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    Some(best)
}

/// The stereo observation `[u_left, u_right, v]` of each corner, or None where it has no
/// reliable match (flat patch, weak or ambiguous correlation, failed left-right check, peak at
/// the end of the search range, or a disparity below `min_disparity`).
pub fn match_corners(
    left: &Prepared<'_>,
    right: &Prepared<'_>,
    corners: &[Corner],
    p: &StereoParams,
) -> Vec<Option<[f64; 3]>> {
    let r = p.patch_radius;
    let (w, h) = (left.img.width(), left.img.height());
    let mut costs = Vec::with_capacity(p.max_disparity + 1);
    let mut back = Vec::with_capacity(p.max_disparity + 1);
    let mut dots = Vec::with_capacity(p.max_disparity + 1);
    corners
        .iter()
        .map(|c| {
            let (x, y) = (c.x, c.y);
            if x < r || y < r || x + r >= w || y + r >= h {
                return None;
            }
            if !textured(stats(left, x, y, r), r, p.min_patch_std) {
                return None;
            }
            let d = search_row(left, right, x, y, -1, p, &mut costs, &mut dots)?;
            if d == 0 || d + 1 >= costs.len() || costs[d] < p.min_zncc {
                return None;
            }
            // Left-right consistency: the right patch's best match back in the left image.
            let xr = x - d;
            let d_back = search_row(right, left, xr, y, 1, p, &mut back, &mut dots)?;
            if d_back.abs_diff(d) > 1 {
                return None;
            }
            let disparity = d as f64 + parabola_offset(costs[d - 1], costs[d], costs[d + 1]);
            if disparity < p.min_disparity {
                return None;
            }
            Some([c.u, c.u - disparity, c.v])
        })
        .collect()
}

/// The triangulated point (left camera frame, m) and its covariance (m²) for each observation.
pub fn triangulate_all(
    cam: &StereoCamera,
    obs: &[[f64; 3]],
    sigma_px: f64,
    min_disparity: f64,
) -> Vec<Option<(Vector3<f64>, Matrix3<f64>)>> {
    obs.iter()
        .map(|o| {
            let p = cam.triangulate(o, min_disparity)?;
            Some((p, cam.point_covariance(o, sigma_px)?))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random texture and the same texture shifted left by `d` pixels (a fronto-parallel plane).
    fn pair(w: usize, h: usize, d: f64) -> (Vec<u8>, Vec<u8>) {
        let mut s: u64 = 12345;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        // Smooth texture: a sum of random sinusoids, evaluated at sub-pixel shifts exactly.
        let waves: Vec<(f64, f64, f64, f64)> = (0..40)
            .map(|_| {
                (
                    next() * 0.6 + 0.05,
                    next() * 0.6 + 0.05,
                    next() * std::f64::consts::TAU,
                    next(),
                )
            })
            .collect();
        let tex = |x: f64, y: f64| {
            let v: f64 = waves
                .iter()
                .map(|(a, b, ph, amp)| amp * (a * x + b * y + ph).sin())
                .sum();
            (128.0 + 12.0 * v).clamp(0.0, 255.0) as u8
        };
        let mut l = vec![0u8; w * h];
        let mut r = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                l[y * w + x] = tex(x as f64, y as f64);
                r[y * w + x] = tex(x as f64 + d, y as f64);
            }
        }
        (l, r)
    }

    #[test]
    fn disparity_of_a_shifted_texture_is_recovered_to_sub_pixel() {
        let (w, h) = (200, 80);
        let (l, r) = pair(w, h, 17.3);
        let (li, ri) = (
            Prepared::new(GrayImage::contiguous(&l, w, h).unwrap()),
            Prepared::new(GrayImage::contiguous(&r, w, h).unwrap()),
        );
        let corners: Vec<Corner> = (0..10)
            .map(|k| Corner {
                x: 60 + 10 * k,
                y: 40,
                u: (60 + 10 * k) as f64,
                v: 40.0,
                score: 1.0,
            })
            .collect();
        let p = StereoParams {
            max_disparity: 40,
            ..Default::default()
        };
        let m = match_corners(&li, &ri, &corners, &p);
        let found: Vec<f64> = m.iter().flatten().map(|o| o[0] - o[1]).collect();
        assert!(found.len() >= 8, "{} of 10 matched", found.len());
        for d in found {
            assert!((d - 17.3).abs() < 0.25, "disparity {d}");
        }
    }

    #[test]
    fn a_flat_pair_gives_no_match() {
        let (w, h) = (100, 40);
        let l = vec![90u8; w * h];
        let (li, ri) = (
            Prepared::new(GrayImage::contiguous(&l, w, h).unwrap()),
            Prepared::new(GrayImage::contiguous(&l, w, h).unwrap()),
        );
        let c = [Corner {
            x: 50,
            y: 20,
            u: 50.0,
            v: 20.0,
            score: 1.0,
        }];
        assert!(match_corners(&li, &ri, &c, &StereoParams::default())[0].is_none());
    }
}
