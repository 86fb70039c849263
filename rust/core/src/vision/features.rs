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
    let (w, h) = (img.width(), img.height());
    let n = w * h;
    let mut xx = vec![0f32; n];
    let mut yy = vec![0f32; n];
    let mut xy = vec![0f32; n];
    for y in 1..h.saturating_sub(1) {
        let (up, row, down) = (img.row(y - 1), img.row(y), img.row(y + 1));
        let o = y * w;
        for x in 1..w - 1 {
            let gx = 0.5 * (row[x + 1] as f32 - row[x - 1] as f32);
            let gy = 0.5 * (down[x] as f32 - up[x] as f32);
            xx[o + x] = gx * gx;
            yy[o + x] = gy * gy;
            xy[o + x] = gx * gy;
        }
    }
    // The box applied twice is a triangular window of weights 1, 2, .., 2r+1, .., 2, 1 (so that a
    // corner has a single peak); filtered horizontally then vertically, loops that vectorise.
    let weights: Vec<f32> = (0..=4 * r)
        .map(|i| (2 * r + 1) as f32 - (i as f32 - 2.0 * r as f32).abs())
        .collect();
    let half = 2 * r;
    let filtered = |src: &[f32]| -> Vec<f32> {
        let mut tmp = vec![0f32; n];
        if w > 2 * half {
            for y in 0..h {
                let s = &src[y * w..(y + 1) * w];
                let t = &mut tmp[y * w + half..(y + 1) * w - half];
                for (i, &wt) in weights.iter().enumerate() {
                    for (o, v) in t.iter_mut().zip(&s[i..]) {
                        *o += wt * *v;
                    }
                }
            }
        }
        let mut out = vec![0f32; n];
        if h > 2 * half {
            for y in half..h - half {
                let o = &mut out[y * w..(y + 1) * w];
                for (i, &wt) in weights.iter().enumerate() {
                    let row = &tmp[(y + i - half) * w..(y + i - half + 1) * w];
                    for (a, v) in o.iter_mut().zip(row) {
                        *a += wt * *v;
                    }
                }
            }
        }
        out
    };
    let (sxx, syy, sxy) = (filtered(&xx), filtered(&yy), filtered(&xy));
    let kf = k as f32;
    let m = 2 * r + 1;
    let mut resp = vec![0f32; n];
    for y in m..h.saturating_sub(m) {
        for x in m..w.saturating_sub(m) {
            let i = y * w + x;
            let (a, b, c) = (sxx[i], syy[i], sxy[i]);
            let tr = a + b;
            resp[i] = a * b - c * c - kf * tr * tr;
        }
    }
    resp
}

/// Harris corners spread over the image (at most `per_cell` per cell), strongest first per cell.
pub fn detect(img: &GrayImage<'_>, p: &DetectorParams) -> Vec<Corner> {
    let (w, h) = (img.width(), img.height());
    let resp = harris_response(img, p.harris_k, p.window_radius);
    let border = p.border.max(2 * p.window_radius + 2);
    if w <= 2 * border || h <= 2 * border {
        return Vec::new();
    }
    let (ncx, ncy) = (w.div_ceil(p.cell_px), h.div_ceil(p.cell_px));
    let mut cells: Vec<Vec<(f32, usize, usize)>> = vec![Vec::new(); ncx * ncy];
    let thr = p.threshold as f32;
    for y in border..h - border {
        let o = y * w;
        for x in border..w - border {
            let s = resp[o + x];
            if s <= thr {
                continue;
            }
            // 3x3 non-maximum suppression; ties go to the first pixel in raster order.
            let mut is_max = true;
            'nb: for dy in [-1isize, 0, 1] {
                for dx in [-1isize, 0, 1] {
                    if dx == 0 && dy == 0 {
                        continue;
                    }
                    let j = ((y as isize + dy) as usize) * w + (x as isize + dx) as usize;
                    let q = resp[j];
                    if q > s || (q == s && (dy < 0 || (dy == 0 && dx < 0))) {
                        is_max = false;
                        break 'nb;
                    }
                }
            }
            if is_max {
                cells[(y / p.cell_px) * ncx + x / p.cell_px].push((s, x, y));
            }
        }
    }
    let mut out = Vec::new();
    for cell in cells.iter_mut() {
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
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkerboard of `sq`-pixel squares, offset by `(ox, oy)` pixels.
    fn checker(w: usize, h: usize, sq: usize, ox: usize, oy: usize) -> Vec<u8> {
        let mut v = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let on = (((x + ox) / sq) + ((y + oy) / sq)) % 2 == 0;
                v[y * w + x] = if on { 200 } else { 40 };
            }
        }
        v
    }

    #[test]
    fn corners_of_a_checkerboard_are_found_at_its_corners() {
        let (w, h) = (160, 120);
        let data = checker(w, h, 20, 0, 0);
        let img = GrayImage::contiguous(&data, w, h).unwrap();
        let c = detect(&img, &DetectorParams::default());
        assert!(c.len() >= 20, "{} corners", c.len());
        for k in &c {
            // The grid corners sit between pixels 19 and 20 (at 19.5 + 20 n).
            let du = ((k.u + 0.5) / 20.0 - ((k.u + 0.5) / 20.0).round()).abs() * 20.0;
            let dv = ((k.v + 0.5) / 20.0 - ((k.v + 0.5) / 20.0).round()).abs() * 20.0;
            assert!(du < 0.6 && dv < 0.6, "corner at ({}, {})", k.u, k.v);
        }
    }

    #[test]
    fn a_flat_image_has_no_corners() {
        let data = vec![128u8; 64 * 64];
        let img = GrayImage::contiguous(&data, 64, 64).unwrap();
        assert!(detect(&img, &DetectorParams::default()).is_empty());
        let black = vec![0u8; 64 * 64];
        let img = GrayImage::contiguous(&black, 64, 64).unwrap();
        assert!(detect(&img, &DetectorParams::default()).is_empty());
    }

    #[test]
    fn the_grid_caps_corners_per_cell() {
        let (w, h) = (128, 128);
        let data = checker(w, h, 4, 0, 0);
        let img = GrayImage::contiguous(&data, w, h).unwrap();
        let p = DetectorParams {
            per_cell: 2,
            ..Default::default()
        };
        let c = detect(&img, &p);
        let mut counts = std::collections::HashMap::new();
        for k in &c {
            *counts.entry((k.x / 32, k.y / 32)).or_insert(0) += 1;
        }
        assert!(!counts.is_empty());
        assert!(counts.values().all(|&n| n <= 2), "{counts:?}");
    }

    #[test]
    fn bad_settings_are_refused() {
        let p = DetectorParams {
            harris_k: 0.3,
            ..Default::default()
        };
        assert!(p.validate().is_err());
        let p = DetectorParams {
            per_cell: 0,
            ..Default::default()
        };
        assert!(p.validate().is_err());
    }
}
