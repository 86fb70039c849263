//! The rectified stereo camera: pinhole intrinsics shared by both images, and the baseline.
//!
//! A point `X = (x, y, z)` in the left camera frame (x right, y down, z forward) is observed as
//! `[u_left, u_right, v] = [fx x / z + cx, fx (x - b) / z + cx, fy y / z + cy]`; the disparity is
//! `d = u_left - u_right = fx b / z`. With independent pixel errors of standard deviation `sigma`,
//! the depth error is `sigma_z = z² / (fx b) * sqrt(2) sigma`: it grows with the depth squared.

use super::{check_param, VisionError};
use nalgebra::{Matrix3, Vector3};

/// A rectified stereo pair: focal lengths and principal point (pixels), baseline (m), image size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoCamera {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub baseline_m: f64,
    pub width: usize,
    pub height: usize,
}

impl StereoCamera {
    /// Checks every number (finite, positive focal lengths and baseline, a principal point inside
    /// the image).
    pub fn new(
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        baseline_m: f64,
        width: usize,
        height: usize,
    ) -> Result<Self, VisionError> {
        check_param(
            fx.is_finite() && fx > 0.0,
            "fx",
            "a focal length > 0 px",
            fx,
        )?;
        check_param(
            fy.is_finite() && fy > 0.0,
            "fy",
            "a focal length > 0 px",
            fy,
        )?;
        check_param(
            baseline_m.is_finite() && baseline_m > 0.0,
            "baseline_m",
            "a baseline > 0 m",
            baseline_m,
        )?;
        check_param(
            (16..=100_000).contains(&width),
            "width",
            "an image width of 16 px or more",
            width as f64,
        )?;
        check_param(
            (16..=100_000).contains(&height),
            "height",
            "an image height of 16 px or more",
            height as f64,
        )?;
        check_param(
            cx.is_finite() && cx >= 0.0 && cx <= width as f64,
            "cx",
            "a principal point inside the image",
            cx,
        )?;
        check_param(
            cy.is_finite() && cy >= 0.0 && cy <= height as f64,
            "cy",
            "a principal point inside the image",
            cy,
        )?;
        Ok(StereoCamera {
            fx,
            fy,
            cx,
            cy,
            baseline_m,
            width,
            height,
        })
    }

    /// The point in the left camera frame seen at `[u_left, u_right, v]`, or None for a disparity
    /// below `min_disparity` (at or beyond infinity).
    #[inline]
    pub fn triangulate(&self, obs: &[f64; 3], min_disparity: f64) -> Option<Vector3<f64>> {
        let d = obs[0] - obs[1];
        if d.is_nan() || d < min_disparity.max(1e-9) {
            return None;
        }
        let z = self.fx * self.baseline_m / d;
        Some(Vector3::new(
            (obs[0] - self.cx) * z / self.fx,
            (obs[2] - self.cy) * z / self.fy,
            z,
        ))
    }

    /// The stereo observation `[u_left, u_right, v]` of a point in front of the camera (z > 0).
    #[inline]
    pub fn project(&self, p: &Vector3<f64>) -> Option<[f64; 3]> {
        if p.z.is_nan() || p.z <= 1e-9 {
            return None;
        }
        let iz = 1.0 / p.z;
        Some([
            self.fx * p.x * iz + self.cx,
            self.fx * (p.x - self.baseline_m) * iz + self.cx,
            self.fy * p.y * iz + self.cy,
        ])
    }

    /// The Jacobian of [`project`](Self::project) with respect to the point, rows `u_l, u_r, v`.
    #[inline]
    pub fn project_jacobian(&self, p: &Vector3<f64>) -> Matrix3<f64> {
        let iz = 1.0 / p.z;
        let iz2 = iz * iz;
        Matrix3::new(
            self.fx * iz,
            0.0,
            -self.fx * p.x * iz2,
            self.fx * iz,
            0.0,
            -self.fx * (p.x - self.baseline_m) * iz2,
            0.0,
            self.fy * iz,
            -self.fy * p.y * iz2,
        )
    }

    /// The covariance (m²) of the triangulated point from independent pixel errors of standard
    /// deviation `sigma_px` on `u_left`, `u_right` and `v` (first-order propagation, `J sigma² Jᵀ`).
    pub fn point_covariance(&self, obs: &[f64; 3], sigma_px: f64) -> Option<Matrix3<f64>> {
        let d = obs[0] - obs[1];
        if d.is_nan() || d <= 1e-9 {
            return None;
        }
        let b = self.baseline_m;
        let (xl, yv) = (obs[0] - self.cx, obs[2] - self.cy);
        let r = self.fx / self.fy;
        let d2 = d * d;
        // Columns: d/du_left, d/du_right, d/dv of (x, y, z) = (xl b / d, r yv b / d, fx b / d).
        let j = Matrix3::new(
            b / d - xl * b / d2,
            xl * b / d2,
            0.0,
            -r * yv * b / d2,
            r * yv * b / d2,
            r * b / d,
            -self.fx * b / d2,
            self.fx * b / d2,
            0.0,
        );
        Some(j * j.transpose() * (sigma_px * sigma_px))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> StereoCamera {
        StereoCamera::new(500.0, 480.0, 320.0, 240.0, 0.12, 640, 480).unwrap()
    }

    #[test]
    fn triangulation_inverts_projection() {
        let c = cam();
        let p = Vector3::new(0.3, -0.2, 2.5);
        let obs = c.project(&p).unwrap();
        let q = c.triangulate(&obs, 0.1).unwrap();
        assert!((p - q).norm() < 1e-12, "{p} vs {q}");
    }

    #[test]
    fn projection_jacobian_matches_finite_differences() {
        let c = cam();
        let p = Vector3::new(0.4, 0.1, 1.7);
        let j = c.project_jacobian(&p);
        for k in 0..3 {
            let mut dp = Vector3::zeros();
            dp[k] = 1e-6;
            let a = c.project(&(p + dp)).unwrap();
            let b = c.project(&(p - dp)).unwrap();
            for r in 0..3 {
                let fd = (a[r] - b[r]) / 2e-6;
                assert!(
                    (fd - j[(r, k)]).abs() < 1e-5,
                    "J[{r},{k}] {fd} vs {}",
                    j[(r, k)]
                );
            }
        }
    }

    #[test]
    fn depth_error_grows_with_depth_squared() {
        let c = cam();
        let s = |z: f64| {
            let obs = c.project(&Vector3::new(0.0, 0.0, z)).unwrap();
            c.point_covariance(&obs, 0.5).unwrap()[(2, 2)].sqrt()
        };
        let ratio = s(4.0) / s(2.0);
        assert!(
            (ratio - 4.0).abs() < 1e-9,
            "sigma_z(4 m) / sigma_z(2 m) = {ratio}"
        );
        let expected = 2.0f64.powi(2) / (500.0 * 0.12) * 2f64.sqrt() * 0.5;
        assert!((s(2.0) - expected).abs() < 1e-12);
    }

    #[test]
    fn bad_intrinsics_are_refused() {
        assert!(StereoCamera::new(0.0, 1.0, 1.0, 1.0, 0.1, 64, 64).is_err());
        assert!(StereoCamera::new(1.0, 1.0, 1.0, 1.0, -0.1, 64, 64).is_err());
        assert!(StereoCamera::new(1.0, 1.0, 100.0, 1.0, 0.1, 64, 64).is_err());
        assert!(StereoCamera::new(f64::NAN, 1.0, 1.0, 1.0, 0.1, 64, 64).is_err());
    }

    #[test]
    fn no_point_beyond_infinity() {
        assert!(cam().triangulate(&[100.0, 100.5, 50.0], 0.1).is_none());
    }
}
