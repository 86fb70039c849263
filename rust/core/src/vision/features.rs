//! Interest points: the Harris corner response, non-maximum suppression, an even spread over the
//! image by a grid of cells, and sub-pixel positions from a parabola through the response.
//!
//! Harris and Stephens (1988): with the image gradients `(Ix, Iy)` (central differences) summed
//! over a `(2 r + 1)²` box into `M = [[Sxx, Sxy], [Sxy, Syy]]`, the response is
//! `R = det M - k (trace M)²`. A pixel is a corner when `R` exceeds the threshold and is the maximum
//! of its 3x3 neighbourhood; each grid cell keeps its strongest corners, so that texture-rich
//! regions do not take every feature.

use super::{check_param, parabola_offset, GrayImage, VisionError};

/// Settings of the detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorParams {
    /// Harris' k (dimensionless).
    pub harris_k: f64,
    /// Half-size of the box over which gradients are summed (pixels); the box is applied twice
    /// (a triangular window of half-size `2 r`).
    pub window_radius: usize,
    /// Minimum response, in (grey levels / pixel)⁴ summed over the box.
    pub threshold: f64,
    /// Side of a grid cell (pixels).
    pub cell_px: usize,
    /// Corners kept per cell.
    pub per_cell: usize,
    /// No corner closer than this to the image border (pixels).
    pub border: usize,
}

impl Default for DetectorParams {
    fn default() -> Self {
        DetectorParams {
            harris_k: 0.04,
            window_radius: 1,
            threshold: 2.0e4,
            cell_px: 32,
            per_cell: 3,
            border: 8,
        }
    }
}

impl DetectorParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        check_param(
            self.harris_k.is_finite() && self.harris_k > 0.0 && self.harris_k < 0.25,
            "harris_k",
            "a value in (0, 0.25)",
            self.harris_k,
        )?;
        check_param(
            (1..=7).contains(&self.window_radius),
            "harris_window_radius",
            "1..7 pixels",
            self.window_radius as f64,
        )?;
        check_param(
            self.threshold.is_finite() && self.threshold > 0.0,
            "harris_threshold",
            "a response > 0",
            self.threshold,
        )?;
        check_param(
            (4..=1024).contains(&self.cell_px),
            "cell_px",
            "4..1024 pixels",
            self.cell_px as f64,
        )?;
        check_param(
            (1..=1000).contains(&self.per_cell),
            "per_cell",
            "1..1000 corners",
            self.per_cell as f64,
        )?;
        Ok(())
    }
}

/// An interest point: integer pixel, sub-pixel position and Harris response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    pub x: usize,
    pub y: usize,
    pub u: f64,
    pub v: f64,
    pub score: f32,
}

/// The Harris response of every pixel (zero within `2 window_radius + 1` of the border).
pub fn harris_response(img: &GrayImage<'_>, k: f64, r: usize) -> Vec<f32> {
    let mut d = Detector::default();
    d.response(img, k, r, 1);
    std::mem::take(&mut d.resp)
}

/// The number type of the gradient sums: f32 where every sum is exact in it (`window_radius` 1:
/// at most `65025 * 81 < 2^24`), f64 beyond (exact to `2^53`).
trait Acc:
    Copy + Default + std::ops::AddAssign + std::ops::Mul<Output = Self> + std::ops::Sub<Output = Self>
{
    fn of(v: u8) -> Self;
    fn to_f32(self) -> f32;
}

impl Acc for f32 {
    #[inline(always)]
    fn of(v: u8) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self
    }
}

impl Acc for f64 {
    #[inline(always)]
    fn of(v: u8) -> Self {
        v as f64
    }
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self as f32
    }
}

/// The buffers of one band of rows of the Harris response: rings of horizontally filtered gradient
/// products and of their first vertical box sums, and one row of each intermediate.
#[derive(Default)]
struct Band<T> {
    /// Per channel (xx, yy, xy): `m = 2 r + 1` rows of `w`, the horizontal triangle of the products.
    hor: [Vec<T>; 3],
    /// Per channel: `m` rows of `w`, vertical box sums of `hor`.
    ver: [Vec<T>; 3],
    /// One row of gradients (x, y), of products and of the first horizontal box.
    gx: Vec<T>,
    gy: Vec<T>,
    prod: Vec<T>,
    box1: Vec<T>,
    /// Two rows for the second vertical box of the three channels.
    acc: [Vec<T>; 3],
}

/// `out[x] = sum_{i < taps} src[x + i]`, for every `x < out.len()`.
#[inline(always)]
fn box_row<T: Acc>(src: &[T], taps: usize, out: &mut [T]) {
    let n = out.len();
    out.copy_from_slice(&src[..n]);
    for i in 1..taps {
        for (o, v) in out.iter_mut().zip(&src[i..i + n]) {
            *o += *v;
        }
    }
}

/// The rows `[ya, yb)` of the Harris response into `out` (those rows, `w` each).
///
/// The sums are exact: the products of the raw central differences are integers below 65026 and
/// their weighted sums below `65025 (2 r + 1)^4`, below 2^24 for r = 1 (f32) and 2^53 beyond
/// (f64), so every sum, in any order, is the integer itself: for r = 1, `sxx = raw / 4` is the
/// former f32 filter's sum of `(0.5 d)^2` to the bit; for r >= 2 the former f32 sums could round,
/// these do not.
/// The box applied twice (vertically: a ring of `m` rows of box sums, each from a ring of `m`
/// horizontally filtered rows) is the triangular window of weights 1, 2, .., 2r+1, .., 2, 1.
#[inline(always)]
fn harris_band<T: Acc>(
    img: &GrayImage<'_>,
    kf: f32,
    r: usize,
    ya: usize,
    yb: usize,
    out: &mut [f32],
    b: &mut Band<T>,
) {
    let (w, h) = (img.width(), img.height());
    out.fill(0.0);
    let m = 2 * r + 1;
    if w <= 2 * m || h <= 2 * m {
        return;
    }
    let (lo, hi) = (ya.max(m), yb.min(h - m));
    if lo >= hi {
        return;
    }
    for c in 0..3 {
        b.hor[c].resize(m * w, T::default());
        b.ver[c].resize(m * w, T::default());
        b.acc[c].resize(w, T::default());
    }
    b.gx.resize(w, T::default());
    b.gy.resize(w, T::default());
    b.prod.resize(w, T::default());
    b.box1.resize(w, T::default());
    // Columns: products at [1, w - 1), first box at [r + 1, w - r - 1) (stored from index
    // r + 1), second box (the horizontal triangle) at [m, w - m) (stored at its own index).
    let n1 = w - 2 - 2 * r;
    let n2 = w - 2 * m;
    for j in lo - 2 * r..hi + 2 * r {
        let (up, row, down) = (img.row(j - 1), img.row(j), img.row(j + 1));
        for x in 1..w - 1 {
            b.gx[x] = T::of(row[x + 1]) - T::of(row[x - 1]);
            b.gy[x] = T::of(down[x]) - T::of(up[x]);
        }
        let slot = (j % m) * w;
        for c in 0..3 {
            {
                let (gx, gy, prod) = (&b.gx[1..w - 1], &b.gy[1..w - 1], &mut b.prod[1..w - 1]);
                match c {
                    0 => prod.iter_mut().zip(gx).for_each(|(p, &a)| *p = a * a),
                    1 => prod.iter_mut().zip(gy).for_each(|(p, &a)| *p = a * a),
                    _ => prod
                        .iter_mut()
                        .zip(gx.iter().zip(gy))
                        .for_each(|(p, (&a, &g))| *p = a * g),
                }
            }
            box_row(&b.prod[1..], m, &mut b.box1[r + 1..r + 1 + n1]);
            let hor = &mut b.hor[c][slot..slot + w];
            box_row(&b.box1[r + 1..], m, &mut hor[m..m + n2]);
        }
        // The vertical box of rows j - 2r ..= j is centred on j - r.
        if j < lo {
            continue;
        }
        let jj = j - r;
        let vslot = (jj % m) * w;
        for c in 0..3 {
            let (hor, ver) = (&b.hor[c], &mut b.ver[c]);
            let dst = &mut ver[vslot + m..vslot + m + n2];
            let first = ((jj - r) % m) * w + m;
            dst.copy_from_slice(&hor[first..first + n2]);
            for i in 1..m {
                let s = ((jj - r + i) % m) * w + m;
                for (o, v) in dst.iter_mut().zip(&hor[s..s + n2]) {
                    *o += *v;
                }
            }
        }
        if jj < lo + r {
            continue;
        }
        let y = jj - r;
        for c in 0..3 {
            let (ver, acc) = (&b.ver[c], &mut b.acc[c]);
            let dst = &mut acc[..n2];
            let first = ((y - r) % m) * w + m;
            dst.copy_from_slice(&ver[first..first + n2]);
            for i in 1..m {
                let s = ((y - r + i) % m) * w + m;
                for (o, v) in dst.iter_mut().zip(&ver[s..s + n2]) {
                    *o += *v;
                }
            }
        }
        let o = &mut out[(y - ya) * w + m..(y - ya) * w + m + n2];
        let (sa, sb, sc) = (&b.acc[0][..n2], &b.acc[1][..n2], &b.acc[2][..n2]);
        for (((o, &a), &bb), &c) in o.iter_mut().zip(sa).zip(sb).zip(sc) {
            let (a, bb, c) = (a.to_f32() * 0.25, bb.to_f32() * 0.25, c.to_f32() * 0.25);
            let tr = a + bb;
            *o = a * bb - c * c - kf * tr * tr;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn harris_band_avx2<T: Acc>(
    img: &GrayImage<'_>,
    kf: f32,
    r: usize,
    ya: usize,
    yb: usize,
    out: &mut [f32],
    b: &mut Band<T>,
) {
    harris_band(img, kf, r, ya, yb, out, b)
}

fn harris_band_dispatch<T: Acc>(
    img: &GrayImage<'_>,
    kf: f32,
    r: usize,
    ya: usize,
    yb: usize,
    out: &mut [f32],
    b: &mut Band<T>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { harris_band_avx2(img, kf, r, ya, yb, out, b) };
        }
    }
    harris_band(img, kf, r, ya, yb, out, b)
}

/// `dst[i] = s[i] + 2 s[i + 1] + 3 s[i + 2] + 2 s[i + 3] + s[i + 4]` (`s` 4 longer than `dst`) as
/// a box of 3 applied twice (`t` a row of scratch), loops over zipped slices that vectorise.
#[inline(always)]
fn tri5(s: &[f32], t: &mut [f32], dst: &mut [f32]) {
    let n = dst.len();
    let t = &mut t[..n + 2];
    for (((o, &a), &b), &c) in t.iter_mut().zip(s).zip(&s[1..]).zip(&s[2..]) {
        *o = a + b + c;
    }
    for (((o, &a), &b), &c) in dst.iter_mut().zip(&*t).zip(&t[1..]).zip(&t[2..]) {
        *o = a + b + c;
    }
}

/// [`harris_band`] for `window_radius` 1 (the default), fused: per row one pass for the gradient
/// products, one for the 5-tap horizontal triangle (weights 1 2 3 2 1) of the three channels into
/// a ring of five rows, and one for the vertical triangle and the response. The same exact sums
/// (integers below `65025 * 81 < 2^24` in f32) and the same response, to the bit.
#[inline(always)]
fn harris3_band(
    img: &GrayImage<'_>,
    kf: f32,
    ya: usize,
    yb: usize,
    out: &mut [f32],
    b: &mut Band<f32>,
) {
    let (w, h) = (img.width(), img.height());
    let m = 3;
    if w <= 2 * m || h <= 2 * m {
        out.fill(0.0);
        return;
    }
    let (lo, hi) = (ya.max(m), yb.min(h - m));
    if lo >= hi {
        out.fill(0.0);
        return;
    }
    // Zero only what the loop below does not write: the rows outside [lo, hi) and the three
    // columns at each end of the others.
    out[..(lo - ya) * w].fill(0.0);
    out[(hi - ya) * w..].fill(0.0);
    for y in lo..hi {
        let row = &mut out[(y - ya) * w..(y - ya + 1) * w];
        row[..m].fill(0.0);
        row[w - m..].fill(0.0);
    }
    for c in 0..3 {
        b.hor[c].resize(5 * w, 0.0);
    }
    b.gx.resize(w, 0.0);
    b.gy.resize(w, 0.0);
    b.prod.resize(w, 0.0);
    b.box1.resize(w, 0.0);
    // Products at [1, w - 1) (stored at index - 1), the triangle at [3, w - 3) (stored at its index).
    let np = w - 2;
    let n2 = w - 6;
    for j in lo - 2..hi + 2 {
        let (up, row, down) = (img.row(j - 1), img.row(j), img.row(j + 1));
        let (pxx, pyy, pxy) = (&mut b.gx[..np], &mut b.gy[..np], &mut b.prod[..np]);
        let (l, rr, u, d) = (
            &row[..np],
            &row[2..np + 2],
            &up[1..np + 1],
            &down[1..np + 1],
        );
        for x in 0..np {
            let gx = rr[x] as f32 - l[x] as f32;
            let gy = d[x] as f32 - u[x] as f32;
            pxx[x] = gx * gx;
            pyy[x] = gy * gy;
            pxy[x] = gx * gy;
        }
        let slot = (j % 5) * w;
        for (c, src) in [&b.gx, &b.gy, &b.prod].into_iter().enumerate() {
            // triangle centred on x = 3 + i: products at x - 2 ..= x + 2 (stored at x - 3 + 0..5)
            tri5(
                &src[..n2 + 4],
                &mut b.box1,
                &mut b.hor[c][slot + 3..slot + 3 + n2],
            );
        }
        if j < lo + 2 {
            continue;
        }
        // Rows j - 4 ..= j are in the ring: the triangle centred on y = j - 2.
        let y = j - 2;
        let rows = |c: usize| {
            let hc = &b.hor[c];
            let at = |k: usize| &hc[((y + k - 2) % 5) * w + 3..((y + k - 2) % 5) * w + 3 + n2];
            (at(0), at(1), at(2), at(3), at(4))
        };
        let (a0, a1, a2, a3, a4) = rows(0);
        let (b0, b1, b2, b3, b4) = rows(1);
        let (c0, c1, c2, c3, c4) = rows(2);
        let o = &mut out[(y - ya) * w + 3..(y - ya) * w + 3 + n2];
        for i in 0..n2 {
            let sa = (a0[i] + a4[i]) + 2.0 * (a1[i] + a3[i]) + 3.0 * a2[i];
            let sb = (b0[i] + b4[i]) + 2.0 * (b1[i] + b3[i]) + 3.0 * b2[i];
            let sc = (c0[i] + c4[i]) + 2.0 * (c1[i] + c3[i]) + 3.0 * c2[i];
            let (a, bb, c) = (sa * 0.25, sb * 0.25, sc * 0.25);
            let tr = a + bb;
            o[i] = a * bb - c * c - kf * tr * tr;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn harris3_band_avx2(
    img: &GrayImage<'_>,
    kf: f32,
    ya: usize,
    yb: usize,
    out: &mut [f32],
    b: &mut Band<f32>,
) {
    harris3_band(img, kf, ya, yb, out, b)
}

fn harris3_band_dispatch(
    img: &GrayImage<'_>,
    kf: f32,
    ya: usize,
    yb: usize,
    out: &mut [f32],
    b: &mut Band<f32>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { harris3_band_avx2(img, kf, ya, yb, out, b) };
        }
    }
    harris3_band(img, kf, ya, yb, out, b)
}

/// The response in one band or two (`kernel(ya, yb, rows out, buffers)`), the second on a scoped
/// thread.
fn bands<T: Send>(
    img: &GrayImage<'_>,
    threads: usize,
    resp: &mut [f32],
    b0: &mut Band<T>,
    b1: &mut Band<T>,
    kernel: impl Fn(usize, usize, &mut [f32], &mut Band<T>) + Sync,
) {
    let (w, h) = (img.width(), img.height());
    if threads >= 2 && h >= 64 {
        let mid = h / 2;
        let (top, bottom) = resp.split_at_mut(mid * w);
        std::thread::scope(|s| {
            s.spawn(|| kernel(mid, h, bottom, b1));
            kernel(0, mid, top, b0);
        });
    } else {
        kernel(0, h, resp, b0);
    }
}

/// `mask[i]` = 1 where the centre row's `cc[i]` exceeds the threshold, beats its earlier
/// neighbours (row above, left) strictly and the later ones (right, row below) or equals them: a
/// 3x3 maximum, ties to the first pixel in raster order. Rows given as `[ul, uc, ur, cl, cc, cr,
/// dl, dc, dr]`, each the neighbour at that offset of pixel i.
#[inline(always)]
fn nms_mask(thr: f32, rows: [&[f32]; 9], mask: &mut [u8]) {
    let n = mask.len();
    let [ul, uc, ur, cl, cc, cr, dl, dc, dr] = rows.map(|r| &r[..n]);
    for i in 0..n {
        let s = cc[i];
        // `&`, not `&&`: no branch per neighbour, a loop that vectorises
        mask[i] = ((s > thr)
            & (s > ul[i])
            & (s > uc[i])
            & (s > ur[i])
            & (s > cl[i])
            & (s >= cr[i])
            & (s >= dl[i])
            & (s >= dc[i])
            & (s >= dr[i])) as u8;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn nms_mask_avx2(thr: f32, rows: [&[f32]; 9], mask: &mut [u8]) {
    nms_mask(thr, rows, mask)
}

fn nms_mask_dispatch(thr: f32, rows: [&[f32]; 9], mask: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { nms_mask_avx2(thr, rows, mask) };
        }
    }
    nms_mask(thr, rows, mask)
}

/// The detector with its buffers, kept from one image to the next (no allocation per image once
/// the sizes are reached).
#[derive(Default)]
pub struct Detector {
    bands: [Band<f32>; 2],
    wide: [Band<f64>; 2],
    resp: Vec<f32>,
    cells: Vec<Vec<(f32, usize, usize)>>,
    mask: Vec<u8>,
}

impl Detector {
    /// The Harris response of `img` into `self.resp`, in `threads` (1 or 2) bands of rows.
    fn response(&mut self, img: &GrayImage<'_>, k: f64, r: usize, threads: usize) {
        let (w, h) = (img.width(), img.height());
        self.resp.resize(w * h, 0.0);
        let kf = k as f32;
        if r == 1 {
            let [b0, b1] = &mut self.bands;
            bands(img, threads, &mut self.resp, b0, b1, |ya, yb, out, b| {
                harris3_band_dispatch(img, kf, ya, yb, out, b)
            });
        } else {
            let [b0, b1] = &mut self.wide;
            bands(img, threads, &mut self.resp, b0, b1, |ya, yb, out, b| {
                harris_band_dispatch(img, kf, r, ya, yb, out, b)
            });
        }
    }

    /// Harris corners spread over the image (at most `per_cell` per cell), strongest first per
    /// cell, into `out` (cleared first).
    pub fn detect_into(&mut self, img: &GrayImage<'_>, p: &DetectorParams, out: &mut Vec<Corner>) {
        out.clear();
        let (w, h) = (img.width(), img.height());
        self.response(img, p.harris_k, p.window_radius, 1);
        let resp = &self.resp;
        let border = p.border.max(2 * p.window_radius + 2);
        if w <= 2 * border || h <= 2 * border {
            return;
        }
        let (ncx, ncy) = (w.div_ceil(p.cell_px), h.div_ceil(p.cell_px));
        self.cells.resize_with(ncx * ncy, Vec::new);
        self.cells.truncate(ncx * ncy);
        for cell in self.cells.iter_mut() {
            cell.clear();
        }
        let thr = p.threshold as f32;
        let (x0, x1) = (border, w - border);
        self.mask.resize(w, 0);
        for y in border..h - border {
            let (up, row, down) = (
                &resp[(y - 1) * w..y * w],
                &resp[y * w..(y + 1) * w],
                &resp[(y + 1) * w..(y + 2) * w],
            );
            // 3x3 non-maximum suppression; ties go to the first pixel in raster order: a maximum
            // beats the earlier neighbours strictly and the later ones or equals them.
            let cy = (y / p.cell_px) * ncx;
            let n = x1 - x0;
            let (ul, uc, ur) = (&up[x0 - 1..x1 - 1], &up[x0..x1], &up[x0 + 1..x1 + 1]);
            let (cl, cc, cr) = (&row[x0 - 1..x1 - 1], &row[x0..x1], &row[x0 + 1..x1 + 1]);
            let (dl, dc, dr) = (&down[x0 - 1..x1 - 1], &down[x0..x1], &down[x0 + 1..x1 + 1]);
            let mask = &mut self.mask[..n];
            nms_mask_dispatch(thr, [ul, uc, ur, cl, cc, cr, dl, dc, dr], mask);
            for (k, chunk) in mask.chunks(8).enumerate() {
                let mut bits = [0u8; 8];
                bits[..chunk.len()].copy_from_slice(chunk);
                let mut word = u64::from_le_bytes(bits);
                while word != 0 {
                    let x = x0 + 8 * k + (word.trailing_zeros() / 8) as usize;
                    word &= word - 1;
                    self.cells[cy + x / p.cell_px].push((row[x], x, y));
                }
            }
        }
        for cell in self.cells.iter_mut() {
            cell.sort_by(|a, b| b.0.total_cmp(&a.0));
            for &(s, x, y) in cell.iter().take(p.per_cell) {
                let at = |xx: usize, yy: usize| resp[yy * w + xx] as f64;
                let c = s as f64;
                let du = parabola_offset(at(x - 1, y), c, at(x + 1, y));
                let dv = parabola_offset(at(x, y - 1), c, at(x, y + 1));
                out.push(Corner {
                    x,
                    y,
                    u: x as f64 + du,
                    v: y as f64 + dv,
                    score: s,
                });
            }
        }
    }
}

/// Harris corners spread over the image (at most `per_cell` per cell), strongest first per cell.
pub fn detect(img: &GrayImage<'_>, p: &DetectorParams) -> Vec<Corner> {
    let mut out = Vec::new();
    Detector::default().detect_into(img, p, &mut out);
    out
}

#[cfg(test)]
mod tests;
