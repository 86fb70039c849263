//! A borrowed 8-bit grey image: the pixels stay where the caller keeps them (numpy, a file buffer).

use super::VisionError;

/// A read-only view of an 8-bit grey image, row-major with a row stride (in pixels).
#[derive(Debug, Clone, Copy)]
pub struct GrayImage<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    stride: usize,
}

impl<'a> GrayImage<'a> {
    /// A view of `data` as `height` rows of `width` pixels, rows `stride` pixels apart.
    pub fn new(
        data: &'a [u8],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, VisionError> {
        if width == 0 || height == 0 || stride < width {
            return Err(VisionError::ShapeMismatch {
                what: "image".into(),
                expected: "a non-empty image with a row stride >= its width".into(),
                got: format!("{width}x{height}, stride {stride}"),
            });
        }
        let needed = (height - 1) * stride + width;
        if data.len() < needed {
            return Err(VisionError::ShapeMismatch {
                what: "image".into(),
                expected: format!("at least {needed} bytes for {width}x{height}, stride {stride}"),
                got: format!("{} bytes", data.len()),
            });
        }
        Ok(GrayImage {
            data,
            width,
            height,
            stride,
        })
    }

    /// A contiguous image (stride = width).
    pub fn contiguous(data: &'a [u8], width: usize, height: usize) -> Result<Self, VisionError> {
        Self::new(data, width, height, width)
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Row `y` as a slice of `width` pixels.
    #[inline]
    pub fn row(&self, y: usize) -> &'a [u8] {
        let s = y * self.stride;
        &self.data[s..s + self.width]
    }

    #[inline]
    pub fn at(&self, x: usize, y: usize) -> u8 {
        self.data[y * self.stride + x]
    }
}

/// Integral images of the intensities and of their squares, for O(1) patch statistics.
///
/// Both are kept modulo 2^32 (wrapping u32): a box's sum and sum of squares come out exact for any
/// box of at most 66051 pixels (`66051 * 255^2 < 2^32`), far more than a correlation patch.
#[derive(Default)]
pub(crate) struct Integral {
    width: usize,
    pub(crate) sum: Vec<u32>,
    pub(crate) sq: Vec<u32>,
}

/// The boxes `box_stats` may be asked about: at most this many pixels.
pub(crate) const MAX_BOX_PIXELS: usize = 66051;

impl Integral {
    pub(crate) fn new(img: &GrayImage<'_>) -> Self {
        let mut i = Integral::default();
        i.compute(img);
        i
    }

    /// Recomputes the integral images of `img`, reusing the buffers.
    pub(crate) fn compute(&mut self, img: &GrayImage<'_>) {
        let (w, h) = (img.width(), img.height());
        let w1 = w + 1;
        self.width = w1;
        // Every entry but the first row and column is written below: no zeroing of the rest when
        // the buffers already have the size.
        let n = w1 * (h + 1);
        if self.sum.len() != n || self.sq.len() != n {
            self.sum.clear();
            self.sum.resize(n, 0);
            self.sq.clear();
            self.sq.resize(n, 0);
        }
        self.sum[..w1].fill(0);
        self.sq[..w1].fill(0);
        for y in 0..h {
            let row = img.row(y);
            // The row's running sums (a dependency chain) plus the row above.
            let (above, cur) = self.sum.split_at_mut((y + 1) * w1);
            let (above_q, cur_q) = self.sq.split_at_mut((y + 1) * w1);
            cur[0] = 0;
            cur_q[0] = 0;
            let (cur, cur_q) = (&mut cur[1..w1], &mut cur_q[1..w1]);
            let (up, up_q) = (
                &above[y * w1 + 1..(y + 1) * w1],
                &above_q[y * w1 + 1..(y + 1) * w1],
            );
            let (mut rs, mut rq) = (0u32, 0u32);
            for ((((o, q), &p), &u), &uq) in cur
                .iter_mut()
                .zip(cur_q.iter_mut())
                .zip(row)
                .zip(up)
                .zip(up_q)
            {
                let p = p as u32;
                rs = rs.wrapping_add(p);
                rq = rq.wrapping_add(p * p);
                *o = rs.wrapping_add(u);
                *q = rq.wrapping_add(uq);
            }
        }
    }

    /// The row `y` of the integral images (`width + 1` entries each).
    #[inline]
    pub(crate) fn rows(&self, y: usize) -> (&[u32], &[u32]) {
        let w = self.width;
        (&self.sum[y * w..(y + 1) * w], &self.sq[y * w..(y + 1) * w])
    }

    /// Sum and sum of squares over the box `[x0, x1) x [y0, y1)` (at most [`MAX_BOX_PIXELS`]).
    #[inline]
    pub(crate) fn box_stats(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> (i64, i64) {
        debug_assert!((x1 - x0) * (y1 - y0) <= MAX_BOX_PIXELS);
        let w = self.width;
        let corners = |v: &[u32]| {
            v[y1 * w + x1]
                .wrapping_add(v[y0 * w + x0])
                .wrapping_sub(v[y0 * w + x1])
                .wrapping_sub(v[y1 * w + x0]) as i64
        };
        (corners(&self.sum), corners(&self.sq))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_sums_are_exact_and_buffers_are_reused_cleanly() {
        let (w, h) = (37usize, 23usize);
        let mut st = 5u64;
        let mut px = |_| {
            st ^= st << 13;
            st ^= st >> 7;
            st ^= st << 17;
            st as u8
        };
        let a: Vec<u8> = (0..w * h).map(&mut px).collect();
        let b: Vec<u8> = (0..w * h).map(&mut px).collect();
        let mut integral = Integral::new(&GrayImage::contiguous(&b, w, h).unwrap());
        // recomputed over the same buffers for another image, then checked against plain sums
        integral.compute(&GrayImage::contiguous(&a, w, h).unwrap());
        for (x0, y0, x1, y1) in [(0, 0, w, h), (3, 4, 12, 13), (10, 0, 11, 1), (0, 5, 7, 23)] {
            let (mut s, mut q) = (0i64, 0i64);
            for y in y0..y1 {
                for x in x0..x1 {
                    let p = a[y * w + x] as i64;
                    s += p;
                    q += p * p;
                }
            }
            assert_eq!(integral.box_stats(x0, y0, x1, y1), (s, q));
        }
    }
}
