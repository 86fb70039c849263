//! Stereo visual motion estimation (VME), the exteroceptive sensor of the paper's Sect. 5.
//!
//! The method follows Jung and Lacroix (the paper's reference [12]): interest points in the left
//! image, stereo matching along the epipolar row of a rectified pair, tracking between consecutive
//! frames, and a robust 3D motion between the two clouds of stereo points with its uncertainty.
//!
//! - [`camera`]: the rectified stereo camera (pinhole intrinsics, baseline), triangulation and the
//!   stereo error model (depth error grows with depth squared).
//! - [`features`]: Harris interest points with non-maximum suppression, spread over the image by a
//!   grid of cells, refined to sub-pixel positions.
//! - [`stereo`]: ZNCC correlation along the row, left-right consistency, parabola sub-pixel disparity.
//! - [`track`]: matching between consecutive left images; track lengths (the paper's zone C criterion
//!   counts the points tracked across three images).
//! - [`motion`]: RANSAC over 3-point absolute orientations, then a two-view refinement of the motion
//!   and the points on the stereo reprojection error `(u_left, u_right, v)` in both frames
//!   ([`refine`]), and the 6x6 covariance of the motion from that problem.
//! - [`vme`]: the online estimator ([`StereoVme`]) that strings the stages together.
//!
//! Conventions: camera frames are vision frames (x right, y down, z forward). A motion is
//! `a_from_b`: the pose of the camera at time `b` in the camera frame at time `a`, so that
//! `world_from_b = world_from_a * a_from_b`. Its covariance is over `(x, y, z, rx, ry, rz)`: the
//! translation in frame `a` and a rotation vector on the left, `R = exp([r]x) R_hat`, in m² and rad²,
//! as `Trajectory` covariances are.

pub mod camera;
pub mod features;
pub mod image;
pub mod motion;
pub mod refine;
pub mod stereo;
pub mod track;
pub mod vme;

pub use camera::StereoCamera;
pub use image::GrayImage;
pub use motion::{estimate_motion, Motion, MotionParams};
pub use vme::{MotionEstimate, StereoVme, VmeParams};

use thiserror::Error;

/// What can be wrong with the input of the vision stages.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum VisionError {
    /// A parameter outside its valid range.
    #[error("{name}: expected {expected}, got {got}")]
    InvalidParameter {
        name: String,
        expected: String,
        got: String,
    },
    /// Images or arrays whose sizes do not agree with each other or with the camera.
    #[error("{what}: expected {expected}, got {got}")]
    ShapeMismatch {
        what: String,
        expected: String,
        got: String,
    },
    /// A timestamp that does not follow the previous one.
    #[error("t: expected a time after the previous frame's {previous} s, got {got} s")]
    TimeNotIncreasing { previous: f64, got: f64 },
}

/// The sub-pixel offset of a peak at the middle of three samples `(minus, centre, plus)`: the
/// vertex of the parabola through them, within half a sample (0 where they are not a peak).
pub(crate) fn parabola_offset(minus: f64, centre: f64, plus: f64) -> f64 {
    let den = minus - 2.0 * centre + plus;
    if den < 0.0 {
        (0.5 * (minus - plus) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

pub(crate) fn check_param(
    ok: bool,
    name: &str,
    expected: &str,
    got: f64,
) -> Result<(), VisionError> {
    if ok {
        Ok(())
    } else {
        Err(VisionError::InvalidParameter {
            name: name.into(),
            expected: expected.into(),
            got: format!("{got}"),
        })
    }
}
