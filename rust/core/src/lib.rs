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
