//! Bindings of `solero_core::odometry`: 3D-Odometry and the standard method, batch and online.

use crate::arrays::{poses as read_poses, poses_to_py, rows, rows_to_py, vector, vector_to_py};
use crate::errors::{input_error, IntoPyResult};
use crate::locked::Locked;
use crate::rover::PyRoverGeometry;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use solero_core::odometry::{
    fork::front_wheel_centre, integrate::run, Method, Odometry, OdometrySettings, Reading, Step,
};
use solero_core::Pose;

#[allow(clippy::too_many_arguments)]
fn settings(
    py: Python<'_>,
    method: &str,
    min_link_rotation_rad: f64,
    min_contact_motion_m: f64,
    min_step_m: f64,
    ground_change_rad2_per_m: f64,
    rolling_noise: f64,
    max_contact_angle_rad: f64,
    ground_memory_m: f64,
    link_rotation_noise_rad: f64,
    heading_from_steering: bool,
    bogie_slip_ratio: f64,
    track_scale: f64,
) -> PyResult<OdometrySettings> {
    let s = OdometrySettings {
        method: Method::parse(method).or_input_error(py)?,
        min_link_rotation_rad,
        min_contact_motion_m,
        min_step_m,
        ground_change_rad2_per_m,
        rolling_noise,
        max_contact_angle_rad,
        ground_memory_m,
        link_rotation_noise_rad,
        heading_from_steering,
        bogie_slip_ratio,
        track_scale,
    };
    s.validate().or_input_error(py)?;
    Ok(s)
}

fn initial(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Pose> {
    match obj {
        None => Ok(Pose::identity()),
        Some(o) => {
            let p = read_poses(o, "initial_pose")?;
            if p.len() != 1 {
                return Err(input_error(
                    o.py(),
                    format!(
                        "initial_pose: expected one pose of shape (1, 7), got {} rows",
                        p.len()
                    ),
                ));
            }
            Ok(p[0])
        }
    }
}

fn steps_to_dict<'py>(py: Python<'py>, steps: &[Step]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let poses: Vec<Pose> = steps.iter().map(|s| s.pose).collect();
    d.set_item("poses", poses_to_py(py, &poses))?;
    let ca: Vec<[f64; 6]> = steps.iter().map(|s| s.contact_angle).collect();
    d.set_item("contact_angle", rows_to_py(py, &ca))?;
    let mut upd = Array2::<bool>::from_elem((steps.len(), 6), false);
    for (i, s) in steps.iter().enumerate() {
        for j in 0..6 {
            upd[[i, j]] = s.contact_updated[j];
        }
    }
    d.set_item("contact_updated", upd.into_pyarray(py))?;
    let disp: Vec<[f64; 3]> = steps
        .iter()
        .map(|s| [s.displacement.x, s.displacement.y, s.displacement.z])
        .collect();
    d.set_item("displacement", rows_to_py(py, &disp))?;
    d.set_item(
        "yaw_change",
        vector_to_py(py, steps.iter().map(|s| s.yaw_change).collect()),
    )?;
    Ok(d)
}

/// Runs an odometry over `N` cycles: `t (N,)`, `wheel_angle (N, 6)`, `bogie (N, 2)`, `fork (N,)`,
/// `roll (N,)`, `pitch (N,)`. Returns a dict of `poses (N, 7)`, `contact_angle (N, 6)`,
/// `contact_updated (N, 6)`, `displacement (N, 3)` and `yaw_change (N,)`.
#[pyfunction]
#[pyo3(signature = (geometry, method, t, wheel_angle, bogie, fork, steering, roll, pitch, initial_pose=None, min_link_rotation_rad=2e-4, min_contact_motion_m=2e-4, min_step_m=8e-3, ground_change_rad2_per_m=3.0, rolling_noise=0.03, max_contact_angle_rad=0.9, ground_memory_m=0.0, link_rotation_noise_rad=1.7e-3, heading_from_steering=false, bogie_slip_ratio=1.3, track_scale=1.0))]
#[allow(clippy::too_many_arguments)]
pub fn odometry_run<'py>(
    py: Python<'py>,
    geometry: &PyRoverGeometry,
    method: &str,
    t: &Bound<'py, PyAny>,
    wheel_angle: &Bound<'py, PyAny>,
    bogie: &Bound<'py, PyAny>,
    fork: &Bound<'py, PyAny>,
    steering: &Bound<'py, PyAny>,
    roll: &Bound<'py, PyAny>,
    pitch: &Bound<'py, PyAny>,
    initial_pose: Option<&Bound<'py, PyAny>>,
    min_link_rotation_rad: f64,
    min_contact_motion_m: f64,
    min_step_m: f64,
    ground_change_rad2_per_m: f64,
    rolling_noise: f64,
    max_contact_angle_rad: f64,
    ground_memory_m: f64,
    link_rotation_noise_rad: f64,
    heading_from_steering: bool,
    bogie_slip_ratio: f64,
    track_scale: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let s = settings(
        py,
        method,
        min_link_rotation_rad,
        min_contact_motion_m,
        min_step_m,
        ground_change_rad2_per_m,
        rolling_noise,
        max_contact_angle_rad,
        ground_memory_m,
        link_rotation_noise_rad,
        heading_from_steering,
        bogie_slip_ratio,
        track_scale,
    )?;
    let t = vector(t, "t")?;
    let w = rows::<6>(wheel_angle, "wheel_angle")?;
    let b = rows::<2>(bogie, "bogie")?;
    let f = vector(fork, "fork")?;
    let st = rows::<2>(steering, "steering")?;
    let r = vector(roll, "roll")?;
    let p = vector(pitch, "pitch")?;
    let n = t.len();
    for (name, len) in [
        ("wheel_angle", w.len()),
        ("bogie", b.len()),
        ("fork", f.len()),
        ("steering", st.len()),
        ("roll", r.len()),
        ("pitch", p.len()),
    ] {
        if len != n {
            return Err(input_error(
                py,
                format!("{name}: expected {n} rows (one per timestamp), got {len}"),
            ));
        }
    }
    if n == 0 {
        return Err(input_error(py, "t: expected at least one cycle".into()));
    }
    let readings: Vec<Reading> = (0..n)
        .map(|i| Reading {
            t: t[i],
            wheel_angle: w[i],
            bogie: b[i],
            fork: f[i],
            steering: st[i],
            roll: r[i],
            pitch: p[i],
        })
        .collect();
    let pose0 = initial(initial_pose)?;
    let g = geometry.inner.clone();
    let steps = py
        .detach(|| run(&g, s, pose0, &readings))
        .or_input_error(py)?;
    steps_to_dict(py, &steps)
}

/// The Rust defaults of every odometry setting (`OdometrySettings::default()`), by keyword: what
/// the keyword defaults of `odometry_run`, `Odometry`, the stubs and `solero.odometry` must repeat.
#[pyfunction]
pub fn odometry_default_settings(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    // Destructured whole: a setting added to the struct and not here does not compile.
    let OdometrySettings {
        method,
        min_link_rotation_rad,
        min_contact_motion_m,
        min_step_m,
        ground_change_rad2_per_m,
        rolling_noise,
        max_contact_angle_rad,
        ground_memory_m,
        link_rotation_noise_rad,
        heading_from_steering,
        bogie_slip_ratio,
        track_scale,
    } = OdometrySettings::default();
    let d = PyDict::new(py);
    d.set_item(
        "method",
        match method {
            Method::ThreeD => "3d",
            Method::Standard => "standard",
        },
    )?;
    for (name, v) in [
        ("min_link_rotation_rad", min_link_rotation_rad),
        ("min_contact_motion_m", min_contact_motion_m),
        ("min_step_m", min_step_m),
        ("ground_change_rad2_per_m", ground_change_rad2_per_m),
        ("rolling_noise", rolling_noise),
        ("max_contact_angle_rad", max_contact_angle_rad),
        ("ground_memory_m", ground_memory_m),
        ("link_rotation_noise_rad", link_rotation_noise_rad),
        ("bogie_slip_ratio", bogie_slip_ratio),
        ("track_scale", track_scale),
    ] {
        d.set_item(name, v)?;
    }
    d.set_item("heading_from_steering", heading_from_steering)?;
    Ok(d)
}

/// The front wheel centre `(3,)` in the body frame (m) at fork angle `q` (rad), from the four-bar.
#[pyfunction]
pub fn fork_front_wheel<'py>(
    py: Python<'py>,
    geometry: &PyRoverGeometry,
    q: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !q.is_finite() {
        return Err(input_error(
            py,
            format!("q: expected a finite fork angle (rad), got {q}"),
        ));
    }
    let g = &geometry.inner;
    let w = front_wheel_centre(&g.fork, &g.wheel_positions[0], q).ok_or_else(|| {
        input_error(
            py,
            format!("q: the fork's four-bar cannot close at {q} rad"),
        )
    })?;
    Ok(vector_to_py(py, vec![w.x, w.y, w.z]))
}

/// 3D-Odometry (or the standard method) fed one cycle at a time. Thread-safe: calls on one object
/// from several threads serialise (each cycle integrates on the state the one before left).
#[pyclass(module = "solero._core", name = "Odometry", frozen)]
pub struct PyOdometry {
    inner: Locked<Odometry>,
}

#[pymethods]
impl PyOdometry {
    #[new]
    #[pyo3(signature = (geometry, method="3d", initial_pose=None, min_link_rotation_rad=2e-4, min_contact_motion_m=2e-4, min_step_m=8e-3, ground_change_rad2_per_m=3.0, rolling_noise=0.03, max_contact_angle_rad=0.9, ground_memory_m=0.0, link_rotation_noise_rad=1.7e-3, heading_from_steering=false, bogie_slip_ratio=1.3, track_scale=1.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        geometry: &PyRoverGeometry,
        method: &str,
        initial_pose: Option<&Bound<'_, PyAny>>,
        min_link_rotation_rad: f64,
        min_contact_motion_m: f64,
        min_step_m: f64,
        ground_change_rad2_per_m: f64,
        rolling_noise: f64,
        max_contact_angle_rad: f64,
        ground_memory_m: f64,
        link_rotation_noise_rad: f64,
        heading_from_steering: bool,
        bogie_slip_ratio: f64,
        track_scale: f64,
    ) -> PyResult<Self> {
        let s = settings(
            py,
            method,
            min_link_rotation_rad,
            min_contact_motion_m,
            min_step_m,
            ground_change_rad2_per_m,
            rolling_noise,
            max_contact_angle_rad,
            ground_memory_m,
            link_rotation_noise_rad,
            heading_from_steering,
            bogie_slip_ratio,
            track_scale,
        )?;
        let inner =
            Odometry::new(geometry.inner.clone(), s, initial(initial_pose)?).or_input_error(py)?;
        Ok(PyOdometry {
            inner: Locked::new("Odometry", inner),
        })
    }

    /// Takes one cycle; returns a dict with `pose (7,)`, `displacement (3,)`, `yaw_change`,
    /// `contact_angle (6,)`, `contact_updated (6,)`.
    #[allow(clippy::too_many_arguments)]
    fn update<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        wheel_angle: [f64; 6],
        bogie: [f64; 2],
        fork: f64,
        steering: [f64; 2],
        roll: f64,
        pitch: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let reading = Reading {
            t,
            wheel_angle,
            bogie,
            fork,
            steering,
            roll,
            pitch,
        };
        let step = self
            .inner
            .with(py, |o| o.update(&reading))?
            .or_input_error(py)?;
        let d = PyDict::new(py);
        let row = solero_core::geometry::pose_to_row(&step.pose);
        d.set_item("pose", vector_to_py(py, row.to_vec()))?;
        d.set_item(
            "displacement",
            vector_to_py(py, step.displacement.iter().copied().collect()),
        )?;
        d.set_item("yaw_change", step.yaw_change)?;
        d.set_item(
            "contact_angle",
            vector_to_py(py, step.contact_angle.to_vec()),
        )?;
        d.set_item("contact_updated", step.contact_updated.to_vec())?;
        Ok(d)
    }

    /// The current pose `(7,)`: `x y z qw qx qy qz`.
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pose = self.inner.with(py, |o| o.pose())?;
        Ok(vector_to_py(
            py,
            solero_core::geometry::pose_to_row(&pose).to_vec(),
        ))
    }

    /// The current contact angles `(6,)`, rad.
    #[getter]
    fn contact_angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let angles = self.inner.with(py, |o| o.contact_angles())?;
        Ok(vector_to_py(py, angles.to_vec()))
    }
}
