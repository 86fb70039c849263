//! Temporal matching: the corners of the previous left image found again in the current one.
//!
//! Each previous corner is looked for among the current corners inside a square window around its
//! predicted position (from the last motion, or where it was), by ZNCC of the patches; a pair is
//! kept when each is the other's best candidate (mutual consistency) and the correlation is high.

use super::stereo::{stats, textured, Prepared};
use super::{check_param, VisionError};

/// Settings of the temporal matcher.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackParams {
    /// Half-size of the correlation window (pixels).
    pub patch_radius: usize,
    /// Half-size of the search window around the predicted position (pixels).
    pub search_radius_px: f64,
    /// Minimum ZNCC of a match.
    pub min_zncc: f64,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            patch_radius: 4,
            search_radius_px: 60.0,
            min_zncc: 0.8,
        }
    }
}

impl TrackParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        check_param(
            (1..=10).contains(&self.patch_radius),
            "patch_radius",
            "1..10 pixels",
            self.patch_radius as f64,
        )?;
        check_param(
            self.search_radius_px.is_finite() && self.search_radius_px >= 1.0,
            "search_radius_px",
            "a radius >= 1 pixel",
            self.search_radius_px,
        )?;
        check_param(
            self.min_zncc.is_finite() && self.min_zncc > -1.0 && self.min_zncc < 1.0,
            "track_min_zncc",
            "a correlation in (-1, 1)",
            self.min_zncc,
        )?;
        Ok(())
    }
}

/// `Σ a[k] b[k]` of two patches (pixels as i16, exact in i32), a loop that vectorises to
/// multiply-adds of pairs.
#[inline(always)]
fn dot(a: &[i16], b: &[i16]) -> i32 {
    a.iter().zip(b).map(|(&p, &q)| p as i32 * q as i32).sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dot_avx2(a: &[i16], b: &[i16]) -> i32 {
    dot(a, b)
}

fn dot_dispatch(a: &[i16], b: &[i16]) -> i32 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { dot_avx2(a, b) };
        }
    }
    dot(a, b)
}

/// Pairs `(i_previous, j_current)` of mutually best matches.
///
/// `prev` and `curr` are integer pixel positions; `predicted[i]` is where previous corner `i` is
/// expected in the current image; `radius_px` the search half-size.
pub fn match_frames(
    prev_img: &Prepared<'_>,
    prev: &[(usize, usize)],
    predicted: &[(f64, f64)],
    curr_img: &Prepared<'_>,
    curr: &[(usize, usize)],
    p: &TrackParams,
    radius_px: f64,
) -> Vec<(usize, usize)> {
    let r = p.patch_radius;
    let (w, h) = (curr_img.img.width(), curr_img.img.height());
    let inside = |x: usize, y: usize| x >= r && y >= r && x + r < w && y + r < h;
    // A grid of the current corners, cells of the search radius.
    let cell = radius_px.max(8.0);
    let (ncx, ncy) = (
        (w as f64 / cell).ceil() as usize,
        (h as f64 / cell).ceil() as usize,
    );
    // The cells as one array (each cell's corners in index order, as pushing them did), with the
    // positions as floats beside the index, read in order while scanning a cell.
    let cell_of = |x: usize, y: usize| {
        let (cx, cy) = ((x as f64 / cell) as usize, (y as f64 / cell) as usize);
        cy.min(ncy - 1) * ncx + cx.min(ncx - 1)
    };
    let mut start = vec![0usize; ncx * ncy + 1];
    for &(x, y) in curr {
        if inside(x, y) {
            start[cell_of(x, y) + 1] += 1;
        }
    }
    for c in 0..ncx * ncy {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut entries = vec![(0usize, 0f64, 0f64); start[ncx * ncy]];
    for (j, &(x, y)) in curr.iter().enumerate() {
        if inside(x, y) {
            let c = cell_of(x, y);
            entries[fill[c]] = (j, x as f64, y as f64);
            fill[c] += 1;
        }
    }
    // Every patch once, as 16-bit pixels in rows of `stride` (a multiple of 16), with its sums:
    // each correlation is then one exact integer dot product of two short vectors.
    let m = 2 * r + 1;
    let stride = (m * m).div_ceil(16) * 16;
    let patches = |img: &Prepared<'_>, pts: &[(usize, usize)]| {
        let mut v = vec![0i16; pts.len() * stride];
        let mut st = vec![(0i64, 0i64); pts.len()];
        for (k, &(x, y)) in pts.iter().enumerate() {
            if !inside(x, y) {
                continue;
            }
            let dst = &mut v[k * stride..k * stride + m * m];
            for dy in 0..m {
                let row = &img.img.row(y + dy - r)[x - r..x + r + 1];
                for (o, &q) in dst[dy * m..(dy + 1) * m].iter_mut().zip(row) {
                    *o = q as i16;
                }
            }
            st[k] = stats(img, x, y, r);
        }
        (v, st)
    };
    let (pa, _) = patches(prev_img, prev);
    let (pb, sb) = patches(curr_img, curr);
    let n = (m * m) as i64;
    let zncc = |i: usize, sa: (i64, i64), j: usize| -> f64 {
        let s_b = sb[j];
        let var_a = n * sa.1 - sa.0 * sa.0;
        let var_b = n * s_b.1 - s_b.0 * s_b.0;
        if var_a <= 0 || var_b <= 0 {
            return -1.0;
        }
        let dot = dot_dispatch(
            &pa[i * stride..(i + 1) * stride],
            &pb[j * stride..(j + 1) * stride],
        );
        let num = (n * dot as i64 - sa.0 * s_b.0) as f64;
        num / ((var_a as f64) * (var_b as f64)).sqrt()
    };
    let mut best_prev = vec![(f64::NEG_INFINITY, usize::MAX); curr.len()];
    let mut best_curr = vec![(f64::NEG_INFINITY, usize::MAX); prev.len()];
    for (i, (&(x, y), &(pu, pv))) in prev.iter().zip(predicted).enumerate() {
        if !inside(x, y) || !pu.is_finite() || !pv.is_finite() {
            continue;
        }
        let sa = stats(prev_img, x, y, r);
        if !textured(sa, r, 1.0) {
            continue;
        }
        let c0x = ((pu - radius_px) / cell).floor().max(0.0) as usize;
        let c1x = (((pu + radius_px) / cell).floor().max(0.0) as usize).min(ncx - 1);
        let c0y = ((pv - radius_px) / cell).floor().max(0.0) as usize;
        let c1y = (((pv + radius_px) / cell).floor().max(0.0) as usize).min(ncy - 1);
        if c0x > c1x || c0y > c1y {
            continue;
        }
        for cy in c0y..=c1y {
            for cx in c0x..=c1x {
                let c = cy * ncx + cx;
                for &(j, xj, yj) in &entries[start[c]..start[c + 1]] {
                    if (xj - pu).abs() > radius_px || (yj - pv).abs() > radius_px {
                        continue;
                    }
                    let s = zncc(i, sa, j);
                    if s > best_curr[i].0 {
                        best_curr[i] = (s, j);
                    }
                    if s > best_prev[j].0 {
                        best_prev[j] = (s, i);
                    }
                }
            }
        }
    }
    best_curr
        .iter()
        .enumerate()
        .filter_map(|(i, &(s, j))| {
            (j != usize::MAX && s >= p.min_zncc && best_prev[j].1 == i).then_some((i, j))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::stereo::zncc;
    use crate::vision::GrayImage;

    // The implementation before the precomputed patches: the reference it must equal.
    /// Pairs `(i_previous, j_current)` of mutually best matches.
    ///
    /// `prev` and `curr` are integer pixel positions; `predicted[i]` is where previous corner `i` is
    /// expected in the current image; `radius_px` the search half-size.
    fn reference_match_frames(
        prev_img: &Prepared<'_>,
        prev: &[(usize, usize)],
        predicted: &[(f64, f64)],
        curr_img: &Prepared<'_>,
        curr: &[(usize, usize)],
        p: &TrackParams,
        radius_px: f64,
    ) -> Vec<(usize, usize)> {
        let r = p.patch_radius;
        let (w, h) = (curr_img.img.width(), curr_img.img.height());
        let inside = |x: usize, y: usize| x >= r && y >= r && x + r < w && y + r < h;
        // A grid of the current corners, cells of the search radius.
        let cell = radius_px.max(8.0);
        let (ncx, ncy) = (
            (w as f64 / cell).ceil() as usize,
            (h as f64 / cell).ceil() as usize,
        );
        let mut grid: Vec<Vec<usize>> = vec![Vec::new(); ncx * ncy];
        for (j, &(x, y)) in curr.iter().enumerate() {
            if inside(x, y) {
                let (cx, cy) = ((x as f64 / cell) as usize, (y as f64 / cell) as usize);
                grid[cy.min(ncy - 1) * ncx + cx.min(ncx - 1)].push(j);
            }
        }
        let mut best_prev = vec![(f64::NEG_INFINITY, usize::MAX); curr.len()];
        let mut best_curr = vec![(f64::NEG_INFINITY, usize::MAX); prev.len()];
        for (i, (&(x, y), &(pu, pv))) in prev.iter().zip(predicted).enumerate() {
            if !inside(x, y) || !pu.is_finite() || !pv.is_finite() {
                continue;
            }
            let sa = stats(prev_img, x, y, r);
            if !textured(sa, r, 1.0) {
                continue;
            }
            let c0x = ((pu - radius_px) / cell).floor().max(0.0) as usize;
            let c1x = (((pu + radius_px) / cell).floor().max(0.0) as usize).min(ncx - 1);
            let c0y = ((pv - radius_px) / cell).floor().max(0.0) as usize;
            let c1y = (((pv + radius_px) / cell).floor().max(0.0) as usize).min(ncy - 1);
            if c0x > c1x || c0y > c1y {
                continue;
            }
            for cy in c0y..=c1y {
                for cx in c0x..=c1x {
                    for &j in &grid[cy * ncx + cx] {
                        let (xj, yj) = curr[j];
                        if (xj as f64 - pu).abs() > radius_px || (yj as f64 - pv).abs() > radius_px
                        {
                            continue;
                        }
                        let s = zncc(prev_img, x, y, sa, curr_img, xj, yj, r);
                        if s > best_curr[i].0 {
                            best_curr[i] = (s, j);
                        }
                        if s > best_prev[j].0 {
                            best_prev[j] = (s, i);
                        }
                    }
                }
            }
        }
        best_curr
            .iter()
            .enumerate()
            .filter_map(|(i, &(s, j))| {
                (j != usize::MAX && s >= p.min_zncc && best_prev[j].1 == i).then_some((i, j))
            })
            .collect()
    }

    #[test]
    fn matches_equal_the_reference() {
        let (w, h) = (160usize, 120usize);
        let mut st = 77u64;
        let mut next = move || {
            st ^= st << 13;
            st ^= st >> 7;
            st ^= st << 17;
            st
        };
        let a: Vec<u8> = (0..w * h)
            .map(|i| if (i / 5) % 3 == 0 { 90 } else { next() as u8 })
            .collect();
        // the same texture moved by (3, 2) pixels
        let b: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if x >= 3 && y >= 2 {
                    a[(y - 2) * w + x - 3]
                } else {
                    next() as u8
                }
            })
            .collect();
        let (pa, pb) = (
            Prepared::new(GrayImage::contiguous(&a, w, h).unwrap()),
            Prepared::new(GrayImage::contiguous(&b, w, h).unwrap()),
        );
        let prev: Vec<(usize, usize)> = (0..200)
            .map(|_| ((next() % w as u64) as usize, (next() % h as u64) as usize))
            .collect();
        let curr: Vec<(usize, usize)> = prev
            .iter()
            .map(|&(x, y)| (x + 3, y + 2))
            .chain(prev.iter().take(50).map(|&(x, y)| (y, x)))
            .collect();
        let predicted: Vec<(f64, f64)> = prev
            .iter()
            .map(|&(x, y)| (x as f64 + 2.0, y as f64 + 1.0))
            .collect();
        for r in [1, 4, 7] {
            let p = TrackParams {
                patch_radius: r,
                min_zncc: 0.5,
                ..Default::default()
            };
            for radius in [5.0, 60.0] {
                let got = match_frames(&pa, &prev, &predicted, &pb, &curr, &p, radius);
                assert!(got.len() > 50, "{} matches", got.len());
                assert_eq!(
                    got,
                    reference_match_frames(&pa, &prev, &predicted, &pb, &curr, &p, radius)
                );
            }
        }
    }
}
