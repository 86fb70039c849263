//! Unit tests of features.rs, in a file of their own.

use super::*;

// The implementation before the streaming, vectorised one: the reference it must equal.
/// The Harris response of every pixel (zero within `2 window_radius + 1` of the border).
fn reference_response(img: &GrayImage<'_>, k: f64, r: usize) -> Vec<f32> {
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
fn reference_detect(img: &GrayImage<'_>, p: &DetectorParams) -> Vec<Corner> {
    let (w, h) = (img.width(), img.height());
    let resp = reference_response(img, p.harris_k, p.window_radius);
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

/// Value noise with sharp steps: many corners, many ties of equal responses.
fn noisy(w: usize, h: usize, seed: u64) -> Vec<u8> {
    let mut s = seed;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let coarse: Vec<u8> = (0..(w / 4 + 2) * (h / 4 + 2))
        .map(|_| next() as u8)
        .collect();
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let c = coarse[(y / 4) * (w / 4 + 2) + x / 4] as u32;
            // blocks (plateaus, exact ties) with fine noise on some of them
            if c % 3 == 0 {
                (c as u8).wrapping_add((next() % 7) as u8)
            } else {
                c as u8
            }
        })
        .collect()
}

#[test]
fn the_response_and_the_corners_equal_the_reference_to_the_bit() {
    for &(w, h) in &[(640usize, 480usize), (97, 61), (33, 30), (12, 12), (5, 200)] {
        let data = noisy(w, h, 7 + w as u64);
        let img = GrayImage::contiguous(&data, w, h).unwrap();
        for r in 1..=7 {
            let a = harris_response(&img, 0.04, r);
            let b = reference_response(&img, 0.04, r);
            if r >= 2 {
                // The former f32 sums round where they exceed 2^24; these are exact.
                let top = b.iter().fold(0f32, |m, v| m.max(v.abs()));
                assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-5 * top));
                continue;
            }
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{w}x{h}, r {r}"
            );
            let mut d = Detector::default();
            let mut two = Vec::new();
            d.response(&img, 0.04, r, 2);
            assert!(d
                .resp
                .iter()
                .zip(&b)
                .all(|(x, y)| x.to_bits() == y.to_bits()));
            let p = DetectorParams {
                window_radius: r,
                threshold: 1.0e3,
                ..Default::default()
            };
            d.detect_into(&img, &p, &mut two);
            assert_eq!(two, reference_detect(&img, &p), "{w}x{h}, r {r}");
            assert_eq!(detect(&img, &p), two);
        }
    }
    // Smooth images (gradients below 16 grey levels): the former sums were exact too, and
    // every radius gives the same bits and the same corners.
    for &(w, h) in &[(200usize, 150usize), (61, 40)] {
        let data: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                (128.0 + 60.0 * (0.11 * x + 0.05 * y).sin() * (0.09 * y - 0.03 * x).cos()) as u8
            })
            .collect();
        let img = GrayImage::contiguous(&data, w, h).unwrap();
        for r in 1..=7 {
            let a = harris_response(&img, 0.04, r);
            let b = reference_response(&img, 0.04, r);
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "r {r}"
            );
            let p = DetectorParams {
                window_radius: r,
                threshold: 1.0,
                ..Default::default()
            };
            let c = detect(&img, &p);
            assert!(!c.is_empty() || w < 100);
            assert_eq!(c, reference_detect(&img, &p), "{w}x{h}, r {r}");
        }
    }
    // A strided view (rows wider than the image).
    let data = noisy(130, 50, 3);
    let img = GrayImage::new(&data, 100, 50, 130).unwrap();
    let p = DetectorParams::default();
    assert_eq!(detect(&img, &p), reference_detect(&img, &p));
}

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
