//! Sensor fusion with an Extended Information Filter (paper Sect. 5).
//!
//! - [`information`]: the EIF itself (information matrix `Y = P^-1` and vector `y = Y x`), whose
//!   updates add, as the paper's distributed scheme needs.
//! - [`MeasurementModel`]: a sensor is an implementation (`h`, its Jacobian, its noise, and the
//!   residual, where angle wrapping hooks in).
//! - [`model`]: the paper's state (pose, velocity, rates, accelerations, biases, scale errors as
//!   Gauss-Markov processes, and a clone of the pose for VME) and its sensors (IMU, inclinometer,
//!   3D-Odometry, VME, position fixes).
//! - [`filter`]: the rover's filter online ([`RoverFilter`]) and over a whole log ([`filter::run`]).

pub mod filter;
pub mod information;
pub mod model;

pub use filter::{Event, Gates, RoverFilter, Sensor};
pub use information::{InformationFilter, UpdateReport};
pub use model::ModelParams;

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// What can go wrong in the filter.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FusionError {
    /// A matrix that must be symmetric positive definite is not.
    #[error("{what}: expected a symmetric positive definite matrix")]
    NotPositiveDefinite { what: String },
    /// Dimensions that do not fit together.
    #[error("{what}: expected dimension {expected}, got {got}")]
    Dimension {
        what: String,
        expected: usize,
        got: usize,
    },
    /// NaN or infinity.
    #[error("{what}: expected finite values")]
    NonFinite { what: String },
    /// A model parameter out of its domain.
    #[error("params: {what}")]
    Parameter { what: String },
    /// A measurement older than the filter's time.
    #[error("t: {t} is before the filter's time {current}; measurements must come in time order")]
    OutOfOrder { t: f64, current: f64 },
    /// A VME motion whose first image is not the clone's.
    #[error("t0: the VME motion starts at {t0} but the filter's clone is of the image at {clone}; mark_image(t0) first")]
    NoClone { t0: f64, clone: f64 },
}

/// A sensor's measurement model: `z = h(x) + v`, `v ~ N(0, R(x))`.
pub trait MeasurementModel {
    /// Dimension of the measurement.
    fn dim(&self) -> usize;
    /// The predicted measurement at state `x`.
    fn h(&self, x: &DVector<f64>) -> DVector<f64>;
    /// The Jacobian `dh/dx` at `x`, `(dim, n)`.
    fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64>;
    /// The measurement noise covariance `R` at `x`, `(dim, dim)`.
    fn noise(&self, x: &DVector<f64>) -> DMatrix<f64>;
    /// The innovation `z - h(x)`; override to wrap angles.
    fn residual(&self, z: &DVector<f64>, hx: &DVector<f64>) -> DVector<f64> {
        z - hx
    }
}
