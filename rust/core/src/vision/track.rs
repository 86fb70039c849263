//! Temporal matching: the corners of the previous left image found again in the current one.
//!
//! Each previous corner is looked for among the current corners inside a square window around its
//! predicted position (from the last motion, or where it was), by ZNCC of the patches; a pair is
//! kept when each is the other's best candidate (mutual consistency) and the correlation is high.

use super::stereo::{stats, textured, zncc, Prepared};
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
                    if (xj as f64 - pu).abs() > radius_px || (yj as f64 - pv).abs() > radius_px {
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
