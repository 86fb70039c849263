//! Wheel-slip minimisation (paper Sect. 4): the quasi-static model of the chassis and the
//! slip-minimising torque optimiser.
//!
//! - [`model`]: `M (15 x 20) · U = R` (Eq. 1) from the geometry, the part masses and the state.
//! - [`problem`]: the optimiser's LPs from the model (the equilibrium eliminated on its null space).
//! - [`lp`]: a dense simplex solver for those small LPs (warm-started; clarabel is the fallback).
//! - [`optimise`]: the torques minimising `max_i T_i / N_i` (Eq. 2) under equilibrium, `N_i >= 0`
//!   and the motors' limits, by a Dinkelbach-type iteration of LPs.
//!
//! The controllers built on them (Eq. 3 and the reactive baseline) live in Python
//! (`solero.traction`), since they only combine the optimiser with a speed loop.

pub mod lp;
pub mod model;
pub mod optimise;
mod problem;

pub use model::{quasi_static_model, PartMasses, QuasiStaticModel, TractionState, Variant};
pub use optimise::{OptimiserSettings, Status, TorqueOptimiser, TorqueSolution};

use thiserror::Error;

/// What can be wrong with the optimiser's input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TractionError {
    /// A state, mass or setting out of range.
    #[error("{name}: expected {expected}")]
    Invalid { name: String, expected: String },
    /// A geometry the model cannot use.
    #[error(transparent)]
    Geometry(#[from] crate::rover::RoverError),
}
