//! Inputs shared by the criterion benchmarks.
//!
//! The rover geometry is solero's MuJoCo model (`models/solero.xml`) as `solero.sim.load_geometry()`
//! reads it (printed with `.to_dict()`): the Rust core has no reader of the model, and the benchmarks
//! must not depend on Python.

use nalgebra::Vector3;
use solero_core::rover::{ForkGeometry, RoverGeometry};
use std::time::Duration;

/// The settings every group uses: quick runs on a shared two-core machine.
pub fn quick() -> criterion::Criterion {
    criterion::Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

/// The SOLERO model's geometry (body frame, m; origin O between the bogie pivots).
#[allow(dead_code)] // the vision and fusion benchmarks drive no chassis
pub fn solero_geometry() -> RoverGeometry {
    let v = Vector3::new;
    RoverGeometry {
        wheel_radius_m: 0.058,
        wheel_positions: [
            v(0.271, 0.0, -0.1615),
            v(0.089, 0.182, -0.1615),
            v(0.089, -0.182, -0.1615),
            v(-0.089, 0.182, -0.1615),
            v(-0.089, -0.182, -0.1615),
            v(-0.252, 0.0, -0.1615),
        ],
        bogie_pivots: [v(0.0, 0.1465, 0.0), v(0.0, -0.1465, 0.0)],
        bogie_half_length_m: 0.089,
        fork: ForkGeometry {
            upper_pivot: v(0.053, 0.0, 0.0),
            lower_pivot: v(0.072, 0.0, -0.05),
            upper_pin: v(0.149752, 0.0, 0.049104),
            lower_pin: v(0.187666, 0.0, -0.011516),
            steering_axis: v(0.271, 0.0, -0.0815),
        },
        rear_steering_axis: v(-0.252, 0.0, -0.0815),
        mass_kg: 7.3869,
        centre_of_mass: v(
            -0.004833380714508116,
            0.0007229013523941045,
            -0.0832738889114514,
        ),
        max_wheel_torque_nm: 0.754,
    }
}
