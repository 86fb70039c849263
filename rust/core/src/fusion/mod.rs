//! Sensor fusion with an Extended Information Filter (paper Sect. 5).
//!
//! - [`information`]: the EIF itself (information matrix `Y = P^-1` and vector `y = Y x`), whose
//!   updates add, as the paper's distributed scheme needs.
//! - [`MeasurementModel`]: a sensor is an implementation (`h`, its Jacobian, its noise, and the
//!   residual, where angle wrapping hooks in).
//! - [`state`]: the paper's state (pose, velocity, rates, accelerations, biases, scale errors, and
//!   a clone of the pose for VME) and its Euler-angle rotation algebra.
//! - [`params`]: the process model and sensor noise, and how the IMU enters (input or measurement).
//! - [`propagate`]: the prediction (strapdown integration, Gauss-Markov processes).
//! - [`sensors`]: the measurement models (IMU, inclinometer, 3D-Odometry, VME, position fixes, and
//!   a ground rover's motion constraints).
//! - [`still`]: the still detector and the constraints' settings.
//! - [`init`]: what a log says before the filter starts (static alignment, heading from a GNSS
//!   course, the offset between two clocks).
//! - [`monitor`]: windowed consistency tests of the innovations.
//! - [`filter`]: the rover's filter online ([`RoverFilter`]).
//! - [`batch`]: the rover's filter over a whole log ([`batch::run`], also `filter::run`).
//! - [`report`]: the sensors by name and code, their gates, and what an update reports.

pub mod batch;
pub mod eif30;
pub mod filter;
pub mod information;
pub mod init;
pub mod monitor;
pub mod params;
pub mod propagate;
pub mod report;
pub mod sensors;
pub mod state;
pub mod still;

pub use filter::{Event, Gates, ImuReport, RoverFilter, RunOptions, Sensor};
pub use information::{InformationFilter, UpdateReport};
pub use params::ModelParams;
pub use still::Constraints;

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
    /// The filter's own arithmetic broke down: a covariance it computed is no longer positive
    /// definite or finite (a diverging filter, or parameters that make it ill-conditioned).
    #[error("{what}: the filter's covariance is no longer finite and positive definite (the filter diverged; check the noise parameters and the measurements' units)")]
    Numerical { what: String },
    /// A time so far after the filter's that no prediction spans it.
    #[error("t: {t} is {} s after the filter's time {current}; expected a gap below {max} s (timestamps in seconds?)", t - current)]
    Gap { t: f64, current: f64, max: f64 },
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
