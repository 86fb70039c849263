//! 3D-Odometry and the standard method (paper Sect. 3).
//!
//! - [`settings`]: which method, and its settings ([`OdometrySettings`]).
//! - [`bogie`]: the kinematics of one bogie, from wheel encoders and the bogie angle.
//! - [`fork`]: the front fork's four-bar, for the front wheel's motion.
//! - [`ground`]: 3D-Odometry's estimate of the ground under each bogie's wheels.
//! - [`three_d`]: one step of 3D-Odometry (the bogies' motions, the slip check, contact angles).
//! - `rear_track`: the ground under the rear wheel, from the track its bogie wheels left.
//! - [`standard`]: one step of the standard method (planar odometry).
//! - [`integrate`]: the two odometries, cycle by cycle ([`Odometry`]) or over a whole log.

pub mod bogie;
pub mod fork;
pub mod ground;
pub mod integrate;
mod rear_track;
pub mod settings;
pub mod standard;
pub mod three_d;

pub use integrate::{Odometry, Reading, Step};
pub use settings::{Method, OdometrySettings};

use thiserror::Error;

/// What can go wrong in odometry.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OdometryError {
    /// A reading with NaN or infinity.
    #[error("{what}: expected finite readings, found NaN or infinity at cycle {index}")]
    NonFinite { what: String, index: usize },
    /// A timestamp not after the previous one.
    #[error("t: expected strictly increasing timestamps, but cycle {index} is at {t} s after {previous} s")]
    NotIncreasing { index: usize, t: f64, previous: f64 },
    /// Settings outside their range.
    #[error("{name}: expected {expected}, got {got}")]
    InvalidSetting {
        name: String,
        expected: String,
        got: String,
    },
    /// A geometry that odometry cannot use.
    #[error(transparent)]
    Geometry(#[from] crate::rover::RoverError),
}

#[cfg(test)]
mod tests;
