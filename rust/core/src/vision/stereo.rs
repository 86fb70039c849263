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
#[cfg(test)]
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

/// Zeros after each row of a widened image (so that a 16-lane load may run past the last pixel).
const PAD: usize = 32;

/// `img` as 16-bit pixels, rows `width + PAD` apart (the padding zero), for the AVX2 dot products.
fn widen(img: &GrayImage<'_>, out: &mut Vec<i16>) {
    let (w, h) = (img.width(), img.height());
    let ws = w + PAD;
    // The padding stays zero (never written); the pixels are all rewritten.
    if out.len() != ws * h {
        out.clear();
        out.resize(ws * h, 0);
    }
    for y in 0..h {
        for (o, &p) in out[y * ws..y * ws + w].iter_mut().zip(img.row(y)) {
            *o = p as i16;
        }
    }
}

/// Lanes of one block of disparities in [`correlations`]: sixteen i32 accumulators (two AVX2
/// registers) kept in registers over the whole patch.
const LANES: usize = 16;

/// `out[k]` = the ZNCC of the patch of `a` at `(xa, y)` against the patch of `b` at `(xb0 + k, y)`
/// for `k < out.len()`, -1 where either patch is flat; `var_a` is `n ΣA² - (ΣA)²` of `a`'s patch.
///
/// The dot products are exact integers (i32: at most `441 * 255^2 < 2^31`), accumulated over the
/// patch for a block of [`LANES`] disparities at once; the patch sums of `b` come from its
/// integral rows, a slice per disparity block; every integer is exact in f64 (below 2^53), so the
/// correlation `(n ΣAB - ΣA ΣB) / sqrt(var_a var_b)` is the former per-disparity formula to the
/// bit, here four lanes at a time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn correlations<const AVX2: bool>(
    a: &Prepared<'_>,
    xa: usize,
    sa: (i64, i64),
    b: &Prepared<'_>,
    bw: &[i16],
    xb0: usize,
    y: usize,
    r: usize,
    out: &mut [f64],
    dots: &mut Vec<i32>,
) {
    let count = out.len();
    let m = 2 * r + 1;
    let n = (m * m) as f64;
    dots.clear();
    dots.resize(count, 0);
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: AVX2 is only true in `correlations_avx2`, called where the CPU has it.
        let done = unsafe { block_dots_avx2(a, xa, bw, b.img.width() + PAD, xb0, y, r, dots) };
        // Fewer than LANES disparities left (a short search): one at a time.
        single_dots(a, xa, b, xb0, y, r, dots, done);
    } else {
        let _ = bw;
        block_dots(a, xa, b, xb0, y, r, dots)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = bw;
        block_dots(a, xa, b, xb0, y, r, dots);
    }
    let (top, top_q) = b.integral.rows(y - r);
    let (bot, bot_q) = b.integral.rows(y + r + 1);
    let (lo, hi) = (xb0 - r, xb0 + r + 1);
    let box_sum = |v_top: &[u32], v_bot: &[u32], k: usize| {
        v_bot[hi + k]
            .wrapping_sub(v_top[hi + k])
            .wrapping_sub(v_bot[lo + k])
            .wrapping_add(v_top[lo + k]) as i32 as f64
    };
    let var_a = (sa.1 * (m * m) as i64 - sa.0 * sa.0) as f64;
    let sa0 = sa.0 as f64;
    for (k, (o, &dot)) in out.iter_mut().zip(dots.iter()).enumerate() {
        let sb = box_sum(top, bot, k);
        let qb = box_sum(top_q, bot_q, k);
        let var_b = n * qb - sb * sb;
        let num = n * dot as f64 - sa0 * sb;
        *o = if var_a <= 0.0 || var_b <= 0.0 {
            -1.0
        } else {
            num / (var_a * var_b).sqrt()
        };
    }
}

/// `dots[k]` = Σ patch(a at (xa, y)) · patch(b at (xb0 + k, y)), exact (i32): blocks of
/// [`LANES`] disparities accumulated over the whole patch, then one at a time for the rest.
#[inline(always)]
fn block_dots(
    a: &Prepared<'_>,
    xa: usize,
    b: &Prepared<'_>,
    xb0: usize,
    y: usize,
    r: usize,
    dots: &mut [i32],
) {
    let count = dots.len();
    let m = 2 * r + 1;
    // Blocks of LANES disparities; the last one shifted back to end at `count` (recomputing a few).
    let mut k0 = 0;
    while k0 < count {
        let k = if k0 + LANES <= count {
            k0
        } else if count >= LANES {
            count - LANES
        } else {
            break;
        };
        let mut acc = [0i32; LANES];
        for dy in 0..m {
            let ra = &a.img.row(y + dy - r)[xa - r..xa - r + m];
            let rb = &b.img.row(y + dy - r)[xb0 - r + k..];
            for (dx, &pa) in ra.iter().enumerate() {
                let pa = pa as i32;
                let q: &[u8; LANES] = rb[dx..dx + LANES].try_into().unwrap();
                for l in 0..LANES {
                    acc[l] += pa * q[l] as i32;
                }
            }
        }
        dots[k..k + LANES].copy_from_slice(&acc);
        k0 = k + LANES;
    }
    single_dots(a, xa, b, xb0, y, r, dots, k0);
}

/// `dots[k]` for `k >= from`, one at a time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn single_dots(
    a: &Prepared<'_>,
    xa: usize,
    b: &Prepared<'_>,
    xb0: usize,
    y: usize,
    r: usize,
    dots: &mut [i32],
    from: usize,
) {
    let m = 2 * r + 1;
    for (k, d) in dots.iter_mut().enumerate().skip(from) {
        let mut acc = 0i32;
        for dy in 0..m {
            let ra = &a.img.row(y + dy - r)[xa - r..xa - r + m];
            let rb = &b.img.row(y + dy - r)[xb0 - r + k..xb0 - r + k + m];
            acc += ra
                .iter()
                .zip(rb)
                .map(|(&p, &q)| p as i32 * q as i32)
                .sum::<i32>();
        }
        *d = acc;
    }
}

/// [`block_dots`] with AVX2 multiply-adds of pairs of 16-bit pixels (`vpmaddwd`) from the widened
/// image `bw` (rows `ws` apart): per pair of patch columns two plain loads, 16 pixels from the
/// even and from the odd column on, each multiply-added against the two left pixels: the even
/// disparities of the block in one register, the odd ones in the other, no shuffle in the loop.
/// Returns where the blocks stopped (the rest is for [`single_dots`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn block_dots_avx2(
    a: &Prepared<'_>,
    xa: usize,
    bw: &[i16],
    ws: usize,
    xb0: usize,
    y: usize,
    r: usize,
    dots: &mut [i32],
) -> usize {
    use std::arch::x86_64::*;
    let count = dots.len();
    let m = 2 * r + 1;
    // The left patch's pixels as broadcast pairs (column 2j in the low half, 2j + 1 in the high
    // half, 0 past the last column), once per search.
    let pairs = m.div_ceil(2);
    let mut coef = [_mm256_setzero_si256(); 21 * 11];
    for dy in 0..m {
        let ra = &a.img.row(y + dy - r)[xa - r..xa - r + m];
        for j in 0..pairs {
            let hi = if 2 * j + 1 < m {
                ra[2 * j + 1] as i32
            } else {
                0
            };
            coef[dy * pairs + j] = _mm256_set1_epi32(ra[2 * j] as i32 | (hi << 16));
        }
    }
    let mut k0 = 0;
    while k0 < count {
        let k = if k0 + LANES <= count {
            k0
        } else if count >= LANES {
            count - LANES
        } else {
            break;
        };
        // Sixteen 16-bit pixels from column 2j (2j + 1) on: multiply-added in pairs against
        // (column 2j, column 2j + 1) of the left patch, lane i is disparity k + 2i (k + 2i + 1).
        let (mut even, mut odd) = (_mm256_setzero_si256(), _mm256_setzero_si256());
        for dy in 0..m {
            let base = (y + dy - r) * ws + xb0 - r + k;
            let row = &bw[base..base + 2 * pairs + LANES];
            let load = |o: usize| {
                let q: &[i16; LANES] = row[o..o + LANES].try_into().unwrap();
                // SAFETY: `q` is 16 readable i16; an unaligned load.
                unsafe { _mm256_loadu_si256(q.as_ptr() as *const __m256i) }
            };
            for (j, &c) in coef[dy * pairs..(dy + 1) * pairs].iter().enumerate() {
                even = _mm256_add_epi32(even, _mm256_madd_epi16(load(2 * j), c));
                odd = _mm256_add_epi32(odd, _mm256_madd_epi16(load(2 * j + 1), c));
            }
        }
        // Interleave: (e0 o0 e1 o1 | e4 o4 e5 o5) and (e2 o2 e3 o3 | e6 o6 e7 o7), then the halves.
        let lo = _mm256_unpacklo_epi32(even, odd);
        let hi = _mm256_unpackhi_epi32(even, odd);
        let first = _mm256_permute2x128_si256(lo, hi, 0x20);
        let second = _mm256_permute2x128_si256(lo, hi, 0x31);
        let out: &mut [i32; LANES] = (&mut dots[k..k + LANES]).try_into().unwrap();
        // SAFETY: `out` is 16 writable i32; unaligned stores.
        unsafe {
            _mm256_storeu_si256(out.as_mut_ptr() as *mut __m256i, first);
            _mm256_storeu_si256(out.as_mut_ptr().add(8) as *mut __m256i, second);
        }
        k0 = k + LANES;
    }
    k0
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn correlations_avx2(
    a: &Prepared<'_>,
    xa: usize,
    sa: (i64, i64),
    b: &Prepared<'_>,
    bw: &[i16],
    xb0: usize,
    y: usize,
    r: usize,
    out: &mut [f64],
    dots: &mut Vec<i32>,
) {
    correlations::<true>(a, xa, sa, b, bw, xb0, y, r, out, dots)
}

#[allow(clippy::too_many_arguments)]
fn correlations_dispatch(
    a: &Prepared<'_>,
    xa: usize,
    sa: (i64, i64),
    b: &Prepared<'_>,
    bw: &[i16],
    xb0: usize,
    y: usize,
    r: usize,
    out: &mut [f64],
    dots: &mut Vec<i32>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { correlations_avx2(a, xa, sa, b, bw, xb0, y, r, out, dots) };
        }
    }
    correlations::<false>(a, xa, sa, b, bw, xb0, y, r, out, dots)
}

/// The buffers of the stereo search, kept from one pair to the next.
#[derive(Default)]
pub struct Matcher {
    costs: Vec<f64>,
    dots: Vec<i32>,
    /// The pair as 16-bit pixels (left, right), for the AVX2 dot products.
    wide: [Vec<i16>; 2],
}

/// The largest of `v` (no NaN in it), in eight independent lanes (`maxpd`).
#[inline]
fn largest(v: &[f64]) -> f64 {
    let mut acc = [f64::NEG_INFINITY; 8];
    let mut blocks = v.chunks_exact(8);
    for b in &mut blocks {
        for l in 0..8 {
            acc[l] = if b[l] > acc[l] { b[l] } else { acc[l] };
        }
    }
    for &x in blocks.remainder() {
        acc[0] = if x > acc[0] { x } else { acc[0] };
    }
    acc.iter()
        .fold(f64::NEG_INFINITY, |m, &x| if x > m { x } else { m })
}

/// The ZNCC of the patch of `a` at `(x, y)` against the patches of `b` along the same row, at
/// disparities `0..=dmax` in the direction `sign` (-1: b is the right image, to the left of x).
/// Returns the best disparity (the last of equal maxima), `dmax`, and the correlations at the best
/// disparity - 1, itself and + 1 (NaN beyond the range).
///
/// The correlations are finite, never NaN nor -0 (a zero numerator gives +0), so the largest by
/// `==` and `>` is the largest by `total_cmp`, as before.
#[allow(clippy::too_many_arguments)]
fn search_row(
    a: &Prepared<'_>,
    b: &Prepared<'_>,
    bw: &[i16],
    x: usize,
    y: usize,
    sign: isize,
    p: &StereoParams,
    costs: &mut Vec<f64>,
    dots: &mut Vec<i32>,
) -> Option<(usize, usize, [f64; 3])> {
    let r = p.patch_radius;
    let w = b.img.width();
    let dmax = if sign < 0 {
        p.max_disparity.min(x.checked_sub(r)?)
    } else {
        p.max_disparity.min((w - 1 - r).checked_sub(x)?)
    };
    let sa = stats(a, x, y, r);
    // The leftmost patch of b searched; disparity d sits at k = d (sign > 0) or dmax - d.
    let xb0 = if sign < 0 { x - dmax } else { x };
    costs.clear();
    costs.resize(dmax + 1, 0.0);
    correlations_dispatch(a, x, sa, b, bw, xb0, y, r, costs, dots);
    let top = largest(costs);
    let at = |k: Option<usize>| k.filter(|&k| k <= dmax).map_or(f64::NAN, |k| costs[k]);
    if sign < 0 {
        // the last maximum in disparity is the first in k
        let k = costs.iter().position(|&c| c == top)?;
        Some((dmax - k, dmax, [at(Some(k + 1)), top, at(k.checked_sub(1))]))
    } else {
        let d = costs.iter().rposition(|&c| c == top)?;
        Some((d, dmax, [at(d.checked_sub(1)), top, at(Some(d + 1))]))
    }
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
    let mut out = Vec::with_capacity(corners.len());
    Matcher::default().match_into(left, right, corners, p, &mut out);
    out
}

impl Matcher {
    /// [`match_corners`] into `out` (cleared first), with the buffers kept.
    pub fn match_into(
        &mut self,
        left: &Prepared<'_>,
        right: &Prepared<'_>,
        corners: &[Corner],
        p: &StereoParams,
        out: &mut Vec<Option<[f64; 3]>>,
    ) {
        out.clear();
        let avx2 = {
            #[cfg(target_arch = "x86_64")]
            {
                std::arch::is_x86_feature_detected!("avx2")
            }
            #[cfg(not(target_arch = "x86_64"))]
            {
                false
            }
        };
        let mut wide = std::mem::take(&mut self.wide);
        if avx2 && !corners.is_empty() {
            widen(&left.img, &mut wide[0]);
            widen(&right.img, &mut wide[1]);
        }
        out.extend(corners.iter().map(|c| self.one(left, right, &wide, c, p)));
        self.wide = wide;
    }

    fn one(
        &mut self,
        left: &Prepared<'_>,
        right: &Prepared<'_>,
        wide: &[Vec<i16>; 2],
        c: &Corner,
        p: &StereoParams,
    ) -> Option<[f64; 3]> {
        let r = p.patch_radius;
        let (w, h) = (left.img.width(), left.img.height());
        let (x, y) = (c.x, c.y);
        if x < r || y < r || x + r >= w || y + r >= h {
            return None;
        }
        if !textured(stats(left, x, y, r), r, p.min_patch_std) {
            return None;
        }
        let Matcher { costs, dots, .. } = self;
        let (d, dmax, cd) = search_row(left, right, &wide[1], x, y, -1, p, costs, dots)?;
        if d == 0 || d >= dmax || cd[1] < p.min_zncc {
            return None;
        }
        // Left-right consistency: the right patch's best match back in the left image.
        let xr = x - d;
        let (d_back, _, _) = search_row(right, left, &wide[0], xr, y, 1, p, costs, dots)?;
        if d_back.abs_diff(d) > 1 {
            return None;
        }
        let disparity = d as f64 + parabola_offset(cd[0], cd[1], cd[2]);
        if disparity < p.min_disparity {
            return None;
        }
        Some([c.u, c.u - disparity, c.v])
    }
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
mod tests;
