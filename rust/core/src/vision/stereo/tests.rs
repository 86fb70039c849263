//! Unit tests of stereo.rs, in a file of their own.

use super::*;

// The implementation before the blocked, vectorised one: the reference it must equal.
/// `dots[k]` = Σ patch(a at (xa, y)) · patch(b at (xb0 + k, y)) for k in 0..count; the patches of
/// `b` slide along the row, so each step is a multiply-add over contiguous pixels.
#[allow(clippy::too_many_arguments)]
fn reference_sliding_dots(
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
fn reference_search_row(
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
    reference_sliding_dots(a, x, b, xb0, y, dmax + 1, r, dots);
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
fn reference_match_corners(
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
            let d = reference_search_row(left, right, x, y, -1, p, &mut costs, &mut dots)?;
            if d == 0 || d + 1 >= costs.len() || costs[d] < p.min_zncc {
                return None;
            }
            // Left-right consistency: the right patch's best match back in the left image.
            let xr = x - d;
            let d_back = reference_search_row(right, left, xr, y, 1, p, &mut back, &mut dots)?;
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

#[test]
fn matches_equal_the_reference_to_the_bit() {
    // Textures with plateaus (exact ties of the correlation) and noise, shifted by a few
    // disparities, every corner of a grid; radii and ranges that leave short searches too.
    for (seed, (w, h)) in [(1u64, (200usize, 60usize)), (2, (97, 40)), (3, (40, 30))] {
        let mut st = seed;
        let mut next = move || {
            st ^= st << 13;
            st ^= st >> 7;
            st ^= st << 17;
            st
        };
        let l: Vec<u8> = (0..w * h)
            .map(|i| {
                let v = next();
                if (i / 3) % 4 == 0 {
                    100
                } else {
                    (v % 256) as u8
                }
            })
            .collect();
        let mut rimg = vec![0u8; w * h];
        for y in 0..h {
            let d = 5 + y % 13;
            for x in 0..w {
                rimg[y * w + x] = if x + d < w {
                    l[y * w + x + d]
                } else {
                    (next() % 256) as u8
                };
            }
        }
        let (li, ri) = (
            Prepared::new(GrayImage::contiguous(&l, w, h).unwrap()),
            Prepared::new(GrayImage::contiguous(&rimg, w, h).unwrap()),
        );
        let corners: Vec<Corner> = (0..h)
            .step_by(3)
            .flat_map(|y| (0..w).step_by(7).map(move |x| (x, y)))
            .map(|(x, y)| Corner {
                x,
                y,
                u: x as f64 + 0.25,
                v: y as f64 - 0.125,
                score: 1.0,
            })
            .collect();
        for (r, dmax) in [(4, 160), (1, 20), (3, 9), (10, 40), (2, 2)] {
            let p = StereoParams {
                patch_radius: r,
                max_disparity: dmax,
                min_zncc: 0.3,
                ..Default::default()
            };
            let a = match_corners(&li, &ri, &corners, &p);
            let b = reference_match_corners(&li, &ri, &corners, &p);
            assert!(
                a.iter().flatten().count() > 3 || w < 50 || r > 4 || dmax < 18,
                "r {r}: few matches"
            );
            assert_eq!(a, b, "{w}x{h}, r {r}, dmax {dmax}");
        }
    }
}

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
