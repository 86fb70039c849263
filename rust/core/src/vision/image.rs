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
#[derive(Default)]
pub(crate) struct Integral {
    width: usize,
    sum: Vec<u32>,
    sq: Vec<u64>,
}

impl Integral {
    pub(crate) fn new(img: &GrayImage<'_>) -> Self {
        let (w, h) = (img.width(), img.height());
        let w1 = w + 1;
        let mut sum = vec![0u32; w1 * (h + 1)];
        let mut sq = vec![0u64; w1 * (h + 1)];
        for y in 0..h {
            let row = img.row(y);
            let (mut rs, mut rq) = (0u32, 0u64);
            for x in 0..w {
                let p = row[x] as u32;
                rs += p;
                rq += (p * p) as u64;
                sum[(y + 1) * w1 + x + 1] = sum[y * w1 + x + 1] + rs;
                sq[(y + 1) * w1 + x + 1] = sq[y * w1 + x + 1] + rq;
            }
        }
        Integral { width: w1, sum, sq }
    }

    /// Sum and sum of squares over the box `[x0, x1) x [y0, y1)`.
    #[inline]
    pub(crate) fn box_stats(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> (i64, i64) {
        let w = self.width;
        let s = self.sum[y1 * w + x1] as i64 + self.sum[y0 * w + x0] as i64
            - self.sum[y0 * w + x1] as i64
            - self.sum[y1 * w + x0] as i64;
        let q = self.sq[y1 * w + x1] as i64 + self.sq[y0 * w + x0] as i64
            - self.sq[y0 * w + x1] as i64
            - self.sq[y1 * w + x0] as i64;
        (s, q)
    }
}
