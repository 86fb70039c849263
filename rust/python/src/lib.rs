//! `solero._core`: the pyo3 skin over `solero-core`.
//!
//! One small file per core module: convert and validate the arguments (`arrays`), call the core,
//! convert back; core errors become Python exceptions in one place (`errors`). No algorithm lives here.
//! The classes with state keep it in a mutex (`locked`): one object used from several threads
//! serialises its calls.

mod arrays;
mod errors;
mod evaluate;
mod fusion;
mod fusion_init;
mod geometry;
mod locked;
mod odometry;
mod rover;
mod traction;
mod vision;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("WHEEL_NAMES", solero_core::rover::WHEEL_NAMES.to_vec())?;
    m.add_class::<rover::PyRoverGeometry>()?;
    m.add_function(wrap_pyfunction!(rover::wheel_setpoints, m)?)?;
    m.add_function(wrap_pyfunction!(rover::wheel_contact_summary, m)?)?;
    m.add_class::<odometry::PyOdometry>()?;
    m.add_class::<fusion::PyInformationFilter>()?;
    m.add_class::<fusion::PyFilterParams>()?;
    m.add_class::<fusion::PyRoverFilter>()?;
    m.add_function(wrap_pyfunction!(fusion::fusion_run, m)?)?;
    m.add_function(wrap_pyfunction!(fusion::consistency_windows, m)?)?;
    m.add("STATE_LAYOUT", fusion::state_layout())?;
    m.add("SENSOR_NAMES", fusion::sensor_names())?;
    m.add_function(wrap_pyfunction!(fusion_init::static_alignment, m)?)?;
    m.add_function(wrap_pyfunction!(fusion_init::integrated_heading, m)?)?;
    m.add_function(wrap_pyfunction!(fusion_init::course_chords, m)?)?;
    m.add_function(wrap_pyfunction!(fusion_init::heading_from_course, m)?)?;
    m.add_function(wrap_pyfunction!(fusion_init::clock_offset, m)?)?;
    m.add_function(wrap_pyfunction!(odometry::odometry_run, m)?)?;
    m.add_function(wrap_pyfunction!(odometry::fork_front_wheel, m)?)?;
    m.add_function(wrap_pyfunction!(odometry::odometry_default_settings, m)?)?;
    m.add_function(wrap_pyfunction!(geometry::quat_to_rotation_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(geometry::rotation_matrix_to_quat, m)?)?;
    m.add_function(wrap_pyfunction!(geometry::euler_zyx_from_quat, m)?)?;
    m.add_function(wrap_pyfunction!(geometry::quat_from_euler_zyx, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::associate, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::umeyama, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::align_poses, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::ape, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::relative_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::rpe, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::segment_drift, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::interpolate_poses, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::goal_error, m)?)?;
    // Stereo visual motion estimation (Sect. 5, VME).
    m.add_class::<vision::PyStereoVme>()?;
    m.add_function(wrap_pyfunction!(vision::estimate_motion, m)?)?;
    m.add_function(wrap_pyfunction!(vision::stereo_match, m)?)?;
    m.add("VME_DEFAULT_PARAMS", vision::vme_default_params(m.py())?)?;
    // traction (Sect. 4)
    m.add_class::<traction::PyTorqueOptimizer>()?;
    Ok(())
}
