//! Bindings of `solero_core::rover`: the chassis geometry as a Python object the core accepts.

use crate::errors::{input_error, IntoPyResult};
use nalgebra::Vector3;
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use solero_core::rover::{ForkGeometry, RoverGeometry as CoreGeometry, N_WHEELS};

/// The chassis geometry of a SOLERO-type rover, body frame (x forward, y left, z up, origin at the
/// rover centre O), nominal pose, SI units. Built by `solero.sim.load_geometry()` from the MuJoCo
/// model; validated on construction.
#[pyclass(module = "solero._core", name = "RoverGeometry", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyRoverGeometry {
    pub inner: CoreGeometry,
}

fn vec3(v: Vec<f64>, name: &str, py: Python<'_>) -> PyResult<Vector3<f64>> {
    if v.len() != 3 {
        return Err(input_error(
            py,
            format!("{name}: expected 3 coordinates (m), got {}", v.len()),
        ));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

fn points<const N: usize>(
    v: Vec<Vec<f64>>,
    name: &str,
    py: Python<'_>,
) -> PyResult<[Vector3<f64>; N]> {
    if v.len() != N {
        return Err(input_error(
            py,
            format!(
                "{name}: expected {N} points of 3 coordinates, got {}",
                v.len()
            ),
        ));
    }
    let mut out = [Vector3::zeros(); N];
    for (i, p) in v.into_iter().enumerate() {
        out[i] = vec3(p, &format!("{name}[{i}]"), py)?;
    }
    Ok(out)
}

fn list(v: &Vector3<f64>) -> Vec<f64> {
    vec![v.x, v.y, v.z]
}

#[pymethods]
impl PyRoverGeometry {
    #[new]
    #[pyo3(signature = (*, wheel_radius_m, wheel_positions, bogie_pivots, bogie_half_length_m, fork_upper_pivot,
        fork_lower_pivot, fork_upper_pin, fork_lower_pin, fork_steering_axis,
        rear_steering_axis, mass_kg, centre_of_mass, max_wheel_torque_nm))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        wheel_radius_m: f64,
        wheel_positions: Vec<Vec<f64>>,
        bogie_pivots: Vec<Vec<f64>>,
        bogie_half_length_m: f64,
        fork_upper_pivot: Vec<f64>,
        fork_lower_pivot: Vec<f64>,
        fork_upper_pin: Vec<f64>,
        fork_lower_pin: Vec<f64>,
        fork_steering_axis: Vec<f64>,
        rear_steering_axis: Vec<f64>,
        mass_kg: f64,
        centre_of_mass: Vec<f64>,
        max_wheel_torque_nm: f64,
    ) -> PyResult<Self> {
        let inner = CoreGeometry {
            wheel_radius_m,
            wheel_positions: points::<N_WHEELS>(wheel_positions, "wheel_positions", py)?,
            bogie_pivots: points::<2>(bogie_pivots, "bogie_pivots", py)?,
            bogie_half_length_m,
            fork: ForkGeometry {
                upper_pivot: vec3(fork_upper_pivot, "fork_upper_pivot", py)?,
                lower_pivot: vec3(fork_lower_pivot, "fork_lower_pivot", py)?,
                upper_pin: vec3(fork_upper_pin, "fork_upper_pin", py)?,
                lower_pin: vec3(fork_lower_pin, "fork_lower_pin", py)?,
                steering_axis: vec3(fork_steering_axis, "fork_steering_axis", py)?,
            },
            rear_steering_axis: vec3(rear_steering_axis, "rear_steering_axis", py)?,
            mass_kg,
            centre_of_mass: vec3(centre_of_mass, "centre_of_mass", py)?,
            max_wheel_torque_nm,
        };
        inner.validate().or_input_error(py)?;
        Ok(PyRoverGeometry { inner })
    }

    /// Wheel radius, m.
    #[getter]
    fn wheel_radius_m(&self) -> f64 {
        self.inner.wheel_radius_m
    }

    /// Wheel centres `(6, 3)`, m, in `WHEEL_NAMES` order.
    #[getter]
    fn wheel_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self
            .inner
            .wheel_positions
            .iter()
            .map(|p| [p.x, p.y, p.z])
            .collect();
        crate::arrays::rows_to_py(py, &rows)
    }

    /// Bogie pivots `(2, 3)` [left, right], m.
    #[getter]
    fn bogie_pivots<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self
            .inner
            .bogie_pivots
            .iter()
            .map(|p| [p.x, p.y, p.z])
            .collect();
        crate::arrays::rows_to_py(py, &rows)
    }

    /// Pivot to wheel carrier along x, m.
    #[getter]
    fn bogie_half_length_m(&self) -> f64 {
        self.inner.bogie_half_length_m
    }

    /// Total mass, kg.
    #[getter]
    fn mass_kg(&self) -> f64 {
        self.inner.mass_kg
    }

    /// Largest motor torque at a wheel, N·m.
    #[getter]
    fn max_wheel_torque_nm(&self) -> f64 {
        self.inner.max_wheel_torque_nm
    }

    /// Front to rear wheel along x, m.
    #[getter]
    fn wheelbase_m(&self) -> f64 {
        self.inner.wheelbase_m()
    }

    /// Left to right bogie wheels along y, m.
    #[getter]
    fn track_m(&self) -> f64 {
        self.inner.track_m()
    }

    /// Every field as plain floats and lists (JSON-serialisable); `RoverGeometry(**d)` rebuilds it.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = &self.inner;
        let d = PyDict::new(py);
        d.set_item("wheel_radius_m", g.wheel_radius_m)?;
        d.set_item(
            "wheel_positions",
            g.wheel_positions.iter().map(list).collect::<Vec<_>>(),
        )?;
        d.set_item(
            "bogie_pivots",
            g.bogie_pivots.iter().map(list).collect::<Vec<_>>(),
        )?;
        d.set_item("bogie_half_length_m", g.bogie_half_length_m)?;
        d.set_item("fork_upper_pivot", list(&g.fork.upper_pivot))?;
        d.set_item("fork_lower_pivot", list(&g.fork.lower_pivot))?;
        d.set_item("fork_upper_pin", list(&g.fork.upper_pin))?;
        d.set_item("fork_lower_pin", list(&g.fork.lower_pin))?;
        d.set_item("fork_steering_axis", list(&g.fork.steering_axis))?;
        d.set_item("rear_steering_axis", list(&g.rear_steering_axis))?;
        d.set_item("mass_kg", g.mass_kg)?;
        d.set_item("centre_of_mass", list(&g.centre_of_mass))?;
        d.set_item("max_wheel_torque_nm", g.max_wheel_torque_nm)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let g = &self.inner;
        format!(
            "RoverGeometry(wheel_radius_m={}, wheelbase_m={:.4}, track_m={:.4}, mass_kg={:.3})",
            g.wheel_radius_m,
            g.wheelbase_m(),
            g.track_m(),
            g.mass_kg
        )
    }
}

/// Wheel speeds `(6,)` (rad/s) and steering angles `(front, rear)` (rad) that roll every wheel about
/// one centre of rotation, for the rover centre moving at `speed` (m/s) on a path of `curvature`
/// (1/m, positive left).
#[pyfunction]
pub fn wheel_setpoints<'py>(
    py: Python<'py>,
    geometry: &PyRoverGeometry,
    speed: f64,
    curvature: f64,
) -> PyResult<(Bound<'py, numpy::PyArray1<f64>>, f64, f64)> {
    let s = solero_core::rover::wheel_setpoints(&geometry.inner, speed, curvature)
        .or_input_error(py)?;
    Ok((
        crate::arrays::vector_to_py(py, s.wheel_speed.to_vec()),
        s.steer_front,
        s.steer_rear,
    ))
}

/// The wheels' contacts summed per wheel (the simulator's truth, `solero_core::rover::contacts`):
/// `wheel` `(K,)` int64 wheel indices, `point` and `normal` `(K, 3)` (world frame, the normal from
/// the ground to the wheel), `normal_force` `(K,)` N. Returns `(force (6,), point (6, 3), normal
/// (6, 3), count (6,), spread (6,))`.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn wheel_contact_summary<'py>(
    py: Python<'py>,
    wheel: &Bound<'py, PyAny>,
    point: &Bound<'py, PyAny>,
    normal: &Bound<'py, PyAny>,
    normal_force: &Bound<'py, PyAny>,
) -> PyResult<(
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray1<i64>>,
    Bound<'py, numpy::PyArray1<f64>>,
)> {
    use numpy::{PyArray1, PyArrayMethods};
    let w = wheel.cast::<PyArray1<i64>>().map_err(|_| {
        input_error(
            py,
            "wheel: expected an int64 array of shape (K,)".to_string(),
        )
    })?;
    let w = w.readonly();
    let idx = w
        .as_array()
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            usize::try_from(v).map_err(|_| {
                input_error(
                    py,
                    format!("wheel[{i}]: expected a wheel index >= 0, got {v}"),
                )
            })
        })
        .collect::<PyResult<Vec<usize>>>()?;
    let p = crate::arrays::rows::<3>(point, "point")?;
    let n = crate::arrays::rows::<3>(normal, "normal")?;
    let f = crate::arrays::vector(normal_force, "normal_force")?;
    let s = solero_core::rover::contacts::contact_summary(&idx, &p, &n, &f).or_input_error(py)?;
    Ok((
        crate::arrays::vector_to_py(py, s.force.to_vec()),
        crate::arrays::rows_to_py(py, &s.point),
        crate::arrays::rows_to_py(py, &s.normal),
        PyArray1::from_vec(py, s.count.iter().map(|&c| c as i64).collect()),
        crate::arrays::vector_to_py(py, s.spread.to_vec()),
    ))
}
