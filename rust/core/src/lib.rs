//! solero-core: the numerical core of solero, free of Python.
//!
//! solero implements, reproduces and extends P. Lamon and R. Siegwart, "3D Position Tracking in
//! Challenging Terrain" (EPFL). One module per section of the paper grows here; this crate holds the
//! pieces every section shares:
//!
//! - [`geometry`]: rotations and rigid transforms on nalgebra (quaternions in `(w, x, y, z)` order at
//!   every boundary, Euler angles roll-pitch-yaw in the Z-Y-X convention, SO(3) exp/log), named by the
//!   frames they map (`world_from_body`).
//! - [`evaluate`]: trajectory evaluation as the paper reports it (error at the goal) and as the field
//!   reports it (ATE/RPE as evo defines them, KITTI-style segment drift).
//! - [`rover`]: constants shared by every array with a wheel axis.
//! - [`vision`]: stereo visual motion estimation (Sect. 5, VME): interest points, stereo matching,
//!   tracking, robust 3D motion with its covariance.
//! - [`traction`]: the quasi-static chassis model and the slip-minimising torque optimiser (Sect. 4).
//!
//! Conventions: SI units, radians, f64 throughout. World frame x forward (initial heading), y left,
//! z up; body frame x forward, y left, z up with its origin at the rover centre O.

pub mod evaluate;
pub mod fusion;
pub mod geometry;
pub mod odometry;
pub mod rover;
pub mod traction;
pub mod vision;

pub use geometry::{GeometryError, Pose};

/// A number as an error message shows it: plain where that is short (`0.25`, `-1`, `1000000`),
/// in exponent form beyond (`1e200`, `2.5e-9`), so that a message never prints hundreds of digits.
pub fn show_number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::show_number;

    #[test]
    fn numbers_in_messages_stay_short() {
        assert_eq!(show_number(1e200), "1e200");
        assert_eq!(show_number(-2.5e-9), "-2.5e-9");
        assert_eq!(show_number(1e6), "1000000");
        assert_eq!(show_number(0.25), "0.25");
        assert_eq!(show_number(-1.0), "-1");
        assert_eq!(show_number(f64::NAN), "NaN");
        assert!(show_number(f64::MAX).len() < 30);
    }
}
