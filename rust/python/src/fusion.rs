//! Bindings of `solero_core::fusion`: the Extended Information Filter with a generic update, so that
//! a user adds a sensor from Python by giving `h(x)`, its Jacobian and its noise.

use crate::arrays::{dmatrix, dmatrix_to_py, dvector, rows, vector, vector_to_py};
use crate::errors::{input_error, numerical_error, IntoPyResult};
use crate::locked::Locked;
use nalgebra::{DMatrix, DVector};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use solero_core::fusion::{InformationFilter, MeasurementModel};

/// A measurement whose model was evaluated by the caller at the current state.
struct Evaluated {
    hx: DVector<f64>,
    jac: DMatrix<f64>,
    r: DMatrix<f64>,
}

impl MeasurementModel for Evaluated {
    fn dim(&self) -> usize {
        self.hx.len()
    }
    fn h(&self, _: &DVector<f64>) -> DVector<f64> {
        self.hx.clone()
    }
    fn jacobian(&self, _: &DVector<f64>) -> DMatrix<f64> {
        self.jac.clone()
    }
    fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
        self.r.clone()
    }
}

/// The Extended Information Filter: information matrix `Y = P^-1`, information vector `y = Y x`.
/// Thread-safe: calls on one object from several threads serialise.
#[pyclass(module = "solero._core", name = "InformationFilter", frozen)]
pub struct PyInformationFilter {
    inner: Locked<InformationFilter>,
    /// The state's dimension (fixed).
    n: usize,
}

#[pymethods]
impl PyInformationFilter {
    #[new]
    fn new(py: Python<'_>, x0: &Bound<'_, PyAny>, p0: &Bound<'_, PyAny>) -> PyResult<Self> {
        let x = dvector(x0, "x0", None)?;
        let p = dmatrix(p0, "p0", Some(x.len()), Some(x.len()))?;
        let n = x.len();
        let inner = InformationFilter::new(x, &p).or_fusion_error(py)?;
        Ok(PyInformationFilter {
            inner: Locked::new("InformationFilter", inner),
            n,
        })
    }

    /// The mean `(n,)`.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = self.inner.with(py, |f| f.x().clone())?;
        Ok(vector_to_py(py, x.iter().copied().collect()))
    }

    /// The covariance `(n, n)`.
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.inner.with(py, |f| f.covariance())?;
        Ok(dmatrix_to_py(py, &p.or_fusion_error(py)?))
    }

    /// The information matrix `(n, n)`.
    #[getter]
    #[allow(non_snake_case)]
    fn Y<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let y = self.inner.with(py, |f| f.information().clone())?;
        Ok(dmatrix_to_py(py, &y))
    }

    /// The information vector `(n,)`.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = self.inner.with(py, |f| f.information_vector())?;
        Ok(vector_to_py(py, y.iter().copied().collect()))
    }

    /// Prediction to `x_pred` `(n,)` with Jacobian `F` `(n, n)` and process noise `Q` `(n, n)`.
    #[pyo3(signature = (x_pred, F, Q))]
    #[allow(non_snake_case)]
    fn predict(
        &self,
        py: Python<'_>,
        x_pred: &Bound<'_, PyAny>,
        F: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let n = self.n;
        let xp = dvector(x_pred, "x_pred", Some(n))?;
        let f = dmatrix(F, "F", Some(n), Some(n))?;
        let q = dmatrix(Q, "Q", Some(n), Some(n))?;
        self.inner
            .with(py, |filter| filter.predict(xp, &f, &q))?
            .or_fusion_error(py)
    }

    /// The generic update: measurement `z` `(m,)`, the model evaluated at the current mean (`hx`
    /// `(m,)`, Jacobian `H` `(m, n)`), noise `R` `(m, m)`; `gate` rejects a NIS above it. Returns
    /// `innovation`, `nis` and `accepted`.
    #[pyo3(signature = (z, hx, H, R, gate=None))]
    #[allow(non_snake_case)]
    fn update<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
        hx: &Bound<'py, PyAny>,
        H: &Bound<'py, PyAny>,
        R: &Bound<'py, PyAny>,
        gate: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (zz, model) = evaluated(z, hx, H, R, self.n)?;
        check_gate(py, gate)?;
        let rep = self
            .inner
            .with(py, |f| f.update(&model, &zz, gate))?
            .or_fusion_error(py)?;
        report_to_py(py, &rep)
    }
}

/// The generic update's arguments: `z`, and the model the caller evaluated at the mean.
#[allow(non_snake_case)]
fn evaluated(
    z: &Bound<'_, PyAny>,
    hx: &Bound<'_, PyAny>,
    H: &Bound<'_, PyAny>,
    R: &Bound<'_, PyAny>,
    n: usize,
) -> PyResult<(DVector<f64>, Evaluated)> {
    let zz = dvector(z, "z", None)?;
    let m = zz.len();
    let model = Evaluated {
        hx: dvector(hx, "hx", Some(m))?,
        jac: dmatrix(H, "H", Some(m), Some(n))?,
        r: dmatrix(R, "R", Some(m), Some(m))?,
    };
    Ok((zz, model))
}

fn check_gate(py: Python<'_>, gate: Option<f64>) -> PyResult<()> {
    match gate {
        Some(g) if !(g.is_finite() && g > 0.0) => Err(input_error(
            py,
            format!("gate: expected a NIS threshold > 0, got {g}"),
        )),
        _ => Ok(()),
    }
}

// ---------------------------------------------------------------------------------------------
// The rover's filter (the paper's state and sensors).

use solero_core::fusion::filter::{
    self as rf, Event, Gates, ImuReport, RoverFilter, RunOptions, Sensor,
};
use solero_core::fusion::state::idx;
use solero_core::fusion::{monitor, Constraints, FusionError, ModelParams, UpdateReport};

/// A parameter's value as Python sees it.
#[derive(Clone, Copy)]
enum Value {
    Num(f64),
    Gate(Option<f64>),
    Flag(bool),
}

/// Every parameter by its Python name: (name, getter, setter).
type Field = (
    &'static str,
    fn(&PyFilterParams) -> Value,
    fn(&mut PyFilterParams, Value),
);

fn num(v: Value) -> f64 {
    match v {
        Value::Num(x) => x,
        _ => f64::NAN,
    }
}

macro_rules! num_fields {
    ($($name:literal => $($path:ident).+);* $(;)?) => {
        [$(
            ($name,
             (|p: &PyFilterParams| Value::Num(p.$($path).+)) as fn(&PyFilterParams) -> Value,
             (|p: &mut PyFilterParams, v: Value| p.$($path).+ = num(v)) as fn(&mut PyFilterParams, Value)),
        )*]
    };
}

macro_rules! flag_fields {
    ($($name:literal => $($path:ident).+);* $(;)?) => {
        [$(
            ($name,
             (|p: &PyFilterParams| Value::Flag(p.$($path).+)) as fn(&PyFilterParams) -> Value,
             (|p: &mut PyFilterParams, v: Value| if let Value::Flag(b) = v { p.$($path).+ = b }) as fn(&mut PyFilterParams, Value)),
        )*]
    };
}

macro_rules! gate_fields {
    ($($name:literal => $f:ident);* $(;)?) => {
        [$(
            ($name,
             (|p: &PyFilterParams| Value::Gate(p.gates.$f)) as fn(&PyFilterParams) -> Value,
             (|p: &mut PyFilterParams, v: Value| if let Value::Gate(g) = v { p.gates.$f = g }) as fn(&mut PyFilterParams, Value)),
        )*]
    };
}

fn fields() -> Vec<Field> {
    let mut out: Vec<Field> = Vec::new();
    out.extend(flag_fields![
        "gyro_input" => model.gyro_input;
        "accel_input" => model.accel_input;
        "velocity_turns_with_heading" => model.velocity_turns_with_heading;
        "accel_noise_from_window" => model.accel_noise_from_window;
        "zero_velocity" => constraints.zero_velocity;
        "stop_opens_velocity" => constraints.stop_opens_velocity;
        "nonholonomic" => constraints.nonholonomic;
        "nonholonomic_with_odometry" => constraints.nonholonomic_with_odometry;
    ]);
    out.extend(num_fields![
        "rate_tau_s" => model.rate.tau_s;
        "rate_sigma" => model.rate.sigma;
        "acceleration_tau_s" => model.accel.tau_s;
        "acceleration_sigma" => model.accel.sigma;
        "gyro_bias_tau_s" => model.gyro_bias.tau_s;
        "gyro_bias_sigma" => model.gyro_bias.sigma;
        "accel_bias_tau_s" => model.accel_bias.tau_s;
        "accel_bias_sigma" => model.accel_bias.sigma;
        "gyro_scale_tau_s" => model.gyro_scale.tau_s;
        "gyro_scale_sigma" => model.gyro_scale.sigma;
        "odometry_scale_tau_s" => model.odometry_scale.tau_s;
        "odometry_scale_sigma" => model.odometry_scale.sigma;
        "position_noise" => model.position_noise;
        "velocity_noise" => model.velocity_noise;
        "attitude_noise" => model.attitude_noise;
        "gravity" => model.gravity;
        "gyro_sigma" => model.gyro_sigma;
        "accel_sigma" => model.accel_sigma;
        "inclinometer_sigma" => model.inclinometer_sigma;
        "odometry_sigma" => model.odometry_sigma;
        "odometry_accel_gain" => model.odometry_accel_gain;
        "odometry_rate_gain" => model.odometry_rate_gain;
        "odometry_yaw_sigma" => model.odometry_yaw_sigma;
        "odometry_yaw_gain" => model.odometry_yaw_gain;
        "lever_arm_x" => model.lever_arm.x;
        "lever_arm_y" => model.lever_arm.y;
        "lever_arm_z" => model.lever_arm.z;
        "imu_qw" => imu_q.w;
        "imu_qx" => imu_q.x;
        "imu_qy" => imu_q.y;
        "imu_qz" => imu_q.z;
        "antenna_x" => model.antenna.x;
        "antenna_y" => model.antenna.y;
        "antenna_z" => model.antenna.z;
        "gyro_bias_mean_x" => model.gyro_bias_mean.x;
        "gyro_bias_mean_y" => model.gyro_bias_mean.y;
        "gyro_bias_mean_z" => model.gyro_bias_mean.z;
        "accel_bias_mean_x" => model.accel_bias_mean.x;
        "accel_bias_mean_y" => model.accel_bias_mean.y;
        "accel_bias_mean_z" => model.accel_bias_mean.z;
        "zero_velocity_sigma" => constraints.zero_velocity_sigma;
        "zero_rate_sigma" => constraints.zero_rate_sigma;
        "nonholonomic_sigma_y" => constraints.nonholonomic_sigma_y;
        "nonholonomic_sigma_z" => constraints.nonholonomic_sigma_z;
        "constraint_period_s" => constraints.constraint_period_s;
        "still_window_s" => constraints.still_window_s;
        "still_gyro_ratio" => constraints.still_gyro_ratio;
        "still_accel_ratio" => constraints.still_accel_ratio;
        "still_shift_ratio" => constraints.still_shift_ratio;
        "still_odometry_speed" => constraints.still_odometry_speed;
        "still_odometry_rate" => constraints.still_odometry_rate;
        "manoeuvre_s" => constraints.manoeuvre_s;
        "manoeuvre_acceleration_sigma" => constraints.manoeuvre_acceleration_sigma;
        "manoeuvre_velocity_noise" => constraints.manoeuvre_velocity_noise;
        "manoeuvre_window_s" => constraints.manoeuvre_window_s;
        "manoeuvre_probability" => constraints.manoeuvre_probability;
        "velocity_noise_adapt_s" => constraints.velocity_noise_adapt_s;
        "velocity_noise_min_scale" => constraints.velocity_noise_min_scale;
    ]);
    out.extend(gate_fields![
        "gate_gyro" => gyro;
        "gate_accel" => accel;
        "gate_inclinometer" => inclinometer;
        "gate_odometry" => odometry;
        "gate_vme" => vme;
        "gate_position" => position;
        "gate_zero_velocity" => zero_velocity;
        "gate_nonholonomic" => nonholonomic;
    ]);
    out
}

/// A quaternion `(w, x, y, z)` as given, so that the field table can name its parts.
#[derive(Clone, Copy)]
struct Quat4 {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

/// The filter's process model, sensor noise, motion constraints and gates; every keyword optional
/// (defaults documented in `solero.fusion`). Immutable, so shared freely between threads.
#[pyclass(module = "solero._core", name = "FilterParams", from_py_object, frozen)]
#[derive(Clone)]
pub struct PyFilterParams {
    model: ModelParams,
    constraints: Constraints,
    gates: Gates,
    /// `body_from_imu` as given, (w, x, y, z); `model.imu_rotation` is built from it.
    imu_q: Quat4,
}

impl Default for PyFilterParams {
    fn default() -> Self {
        PyFilterParams {
            model: ModelParams::default(),
            constraints: Constraints::default(),
            gates: Gates::default(),
            imu_q: Quat4 {
                w: 1.0,
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
        }
    }
}

impl PyFilterParams {
    pub(crate) fn model_params(&self) -> &ModelParams {
        &self.model
    }
    pub(crate) fn constraints(&self) -> &Constraints {
        &self.constraints
    }

    /// Builds the mounting rotation from the quaternion and validates everything.
    fn finish(&mut self, py: Python<'_>) -> PyResult<()> {
        let Quat4 { w, x, y, z } = self.imu_q;
        let norm = (w * w + x * x + y * y + z * z).sqrt();
        if !(norm.is_finite() && (norm - 1.0).abs() < 1e-6) {
            return Err(input_error(
                py,
                format!("imu_qw, imu_qx, imu_qy, imu_qz: expected a unit quaternion (body_from_imu, w x y z), got norm {norm}"),
            ));
        }
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        self.model.imu_rotation = *q.to_rotation_matrix().matrix();
        self.model.validate().or_input_error(py)?;
        self.constraints.validate().or_input_error(py)
    }
}

#[pymethods]
impl PyFilterParams {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut p = PyFilterParams::default();
        let fields = fields();
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let key: String = k.extract()?;
                let Some((_, get, set)) = fields.iter().find(|(n, _, _)| *n == key) else {
                    let names: Vec<&str> = fields.iter().map(|f| f.0).collect();
                    return Err(input_error(
                        py,
                        format!(
                            "FilterParams: unknown parameter {key:?}; expected one of {names:?}"
                        ),
                    ));
                };
                let value = match get(&p) {
                    Value::Flag(_) => {
                        let b = v.cast::<pyo3::types::PyBool>().map_err(|_| {
                            input_error(py, format!("{key}: expected True or False, got {v}"))
                        })?;
                        Value::Flag(b.is_true())
                    }
                    Value::Gate(_) if v.is_none() => Value::Gate(None),
                    kind => {
                        if v.is_instance_of::<pyo3::types::PyBool>() || v.is_none() {
                            return Err(input_error(
                                py,
                                format!("{key}: expected a number, got {v}"),
                            ));
                        }
                        let x: f64 = v.extract().map_err(|_| {
                            input_error(py, format!("{key}: expected a number, got {v}"))
                        })?;
                        if let Value::Gate(_) = kind {
                            if !(x.is_finite() && x > 0.0) {
                                return Err(input_error(
                                    py,
                                    format!("{key}: expected a NIS threshold > 0 or None, got {x}"),
                                ));
                            }
                            Value::Gate(Some(x))
                        } else {
                            Value::Num(x)
                        }
                    }
                };
                set(&mut p, value);
            }
        }
        p.finish(py)?;
        Ok(p)
    }

    /// All parameters by name.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, get, _) in fields() {
            match get(self) {
                Value::Num(x) => d.set_item(name, x)?,
                Value::Gate(g) => d.set_item(name, g)?,
                Value::Flag(b) => d.set_item(name, b)?,
            }
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let parts: Vec<String> = fields()
            .iter()
            .map(|(n, get, _)| match get(self) {
                Value::Num(x) => format!("{n}={x}"),
                Value::Gate(Some(g)) => format!("{n}={g}"),
                Value::Gate(None) => format!("{n}=None"),
                Value::Flag(b) => format!("{n}={}", if b { "True" } else { "False" }),
            })
            .collect();
        format!("FilterParams({})", parts.join(", "))
    }
}

/// Maps a fusion error: the filter's own numerical breakdown is `solero.errors.NumericalError`
/// (a `RuntimeError`), everything else is about the input.
trait IntoFusionResult<T> {
    fn or_fusion_error(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoFusionResult<T> for Result<T, FusionError> {
    fn or_fusion_error(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| match e {
            FusionError::Numerical { .. } => numerical_error(py, e.to_string()),
            other => input_error(py, other.to_string()),
        })
    }
}

fn report_to_py<'py>(py: Python<'py>, rep: &UpdateReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "innovation",
        vector_to_py(py, rep.innovation.iter().copied().collect()),
    )?;
    d.set_item("nis", rep.nis)?;
    d.set_item("accepted", rep.accepted)?;
    Ok(d)
}

fn imu_report_to_py<'py>(py: Python<'py>, rep: &ImuReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, r) in [("gyro", &rep.gyro), ("accel", &rep.accel)] {
        match r {
            Some(r) => d.set_item(name, report_to_py(py, r)?)?,
            None => d.set_item(name, py.None())?,
        }
    }
    d.set_item("still", rep.still)?;
    let c = PyDict::new(py);
    for (sensor, r) in &rep.constraints {
        c.set_item(sensor.name(), report_to_py(py, r)?)?;
    }
    d.set_item("constraints", c)?;
    Ok(d)
}

fn intervals_to_py<'py>(py: Python<'py>, iv: &[(f64, f64)]) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<[f64; 2]> = iv.iter().map(|&(a, b)| [a, b]).collect();
    crate::arrays::rows_to_py(py, &rows)
}

fn arr3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    let v = dvector(obj, name, Some(3))?;
    Ok([v[0], v[1], v[2]])
}

fn finite(py: Python<'_>, v: f64, name: &str) -> PyResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(input_error(
            py,
            format!(
                "{name}: expected a finite number, got {}",
                solero_core::show_number(v)
            ),
        ))
    }
}

/// The rover's EIF online: predict to a time, one update per sensor, and the generic update.
/// Thread-safe: calls on one object from several threads serialise (each update applies whole, in
/// the order the threads take the filter; `fusion_run` starts from a copy taken at its start).
#[pyclass(module = "solero._core", name = "RoverFilter", frozen)]
pub struct PyRoverFilter {
    inner: Locked<RoverFilter>,
}

#[pymethods]
impl PyRoverFilter {
    #[new]
    #[pyo3(signature = (t0, x0, P0, params=None))]
    #[allow(non_snake_case)]
    fn new(
        py: Python<'_>,
        t0: f64,
        x0: &Bound<'_, PyAny>,
        P0: &Bound<'_, PyAny>,
        params: Option<PyFilterParams>,
    ) -> PyResult<Self> {
        let x = dvector(x0, "x0", Some(idx::N))?;
        let p = dmatrix(P0, "P0", Some(idx::N), Some(idx::N))?;
        let params = params.unwrap_or_default();
        let inner = RoverFilter::with_constraints(
            finite(py, t0, "t0")?,
            x,
            &p,
            params.model,
            params.gates,
            params.constraints,
        )
        // the core names the covariance p0; the Python argument is P0
        .map_err(|e| input_error(py, e.to_string().replacen("p0:", "P0:", 1)))?;
        Ok(PyRoverFilter {
            inner: Locked::new("RoverFilter", inner),
        })
    }

    /// The filter's time, s.
    #[getter]
    fn t(&self, py: Python<'_>) -> PyResult<f64> {
        self.inner.with(py, |f| f.time())
    }

    /// The mean `(30,)`.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = self.inner.with(py, |f| f.x().clone())?;
        Ok(vector_to_py(py, x.iter().copied().collect()))
    }

    /// The covariance `(30, 30)`.
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.inner.with(py, |f| f.filter().covariance())?;
        Ok(dmatrix_to_py(py, &p))
    }

    /// The information matrix `(30, 30)`.
    #[getter]
    #[allow(non_snake_case)]
    fn Y<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let y = self
            .inner
            .with(py, |f| f.filter().information())?
            .or_fusion_error(py)?;
        Ok(dmatrix_to_py(py, &y))
    }

    /// The information vector `(30,)`.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = self
            .inner
            .with(py, |f| f.filter().information_vector())?
            .or_fusion_error(py)?;
        Ok(vector_to_py(py, y.iter().copied().collect()))
    }

    /// The scale on `velocity_noise` learnt from the position fixes' NIS, in
    /// `[velocity_noise_min_scale, 1]` (1 before any fix, or with `velocity_noise_adapt_s = 0`).
    #[getter]
    fn velocity_scale(&self, py: Python<'_>) -> PyResult<f64> {
        self.inner.with(py, |f| f.velocity_scale())
    }

    /// The time of the image whose pose the clone holds (None before the first image).
    #[getter]
    fn clone_time(&self, py: Python<'_>) -> PyResult<Option<f64>> {
        self.inner.with(py, |f| f.clone_time())
    }

    /// Predicts to time `t` (no-op at the filter's time; an error before it).
    fn predict_to(&self, py: Python<'_>, t: f64) -> PyResult<()> {
        self.inner
            .with(py, |f| f.predict_to(t))?
            .or_fusion_error(py)
    }

    /// IMU sample: `gyro` `(3,)` rad/s and `accel` `(3,)` m/s² in the IMU's frame. Returns a dict:
    /// `gyro`, `accel` (their update reports, or None where that half is the prediction's input),
    /// `still` (the detector's decision) and `constraints` ({name: report} of the motion
    /// constraints applied).
    fn update_imu<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        gyro: &Bound<'py, PyAny>,
        accel: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (g, a) = (arr3(gyro, "gyro")?, arr3(accel, "accel")?);
        let t = finite(py, t, "t")?;
        let rep = self
            .inner
            .with(py, |f| f.update_imu(t, g, a))?
            .or_fusion_error(py)?;
        imu_report_to_py(py, &rep)
    }

    /// The still intervals `(K, 2)` (start, end; s) the detector has found so far.
    fn still_intervals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let intervals = self.inner.with(py, |f| f.still_intervals())?;
        Ok(intervals_to_py(py, &intervals))
    }

    /// Inclinometer: roll and pitch, rad.
    fn update_inclinometer<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        roll: f64,
        pitch: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (roll, pitch) = (finite(py, roll, "roll")?, finite(py, pitch, "pitch")?);
        let rep = self
            .inner
            .with(py, |f| f.update_inclinometer(t, roll, pitch))?
            .or_fusion_error(py)?;
        report_to_py(py, &rep)
    }

    /// 3D-Odometry over one cycle: `velocity` `(3,)` of O in the body frame (m/s), `yaw_rate` (rad/s).
    fn update_odometry<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        velocity: &Bound<'py, PyAny>,
        yaw_rate: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let v = arr3(velocity, "velocity")?;
        let yaw_rate = finite(py, yaw_rate, "yaw_rate")?;
        let rep = self
            .inner
            .with(py, |f| f.update_odometry(t, v, yaw_rate))?
            .or_fusion_error(py)?;
        report_to_py(py, &rep)
    }

    /// Marks a camera image at `t`: the next VME motion starts from the pose at `t`.
    fn mark_image(&self, py: Python<'_>, t: f64) -> PyResult<()> {
        self.inner
            .with(py, |f| f.mark_image(t))?
            .or_fusion_error(py)
    }

    /// VME motion `body_prev_from_body_curr` from image `t0` to `t1`: `translation` `(3,)` m,
    /// `rotation` `(3,)` rotation vector, `cov` `(6, 6)`; gated by `gate_vme`.
    fn update_vme<'py>(
        &self,
        py: Python<'py>,
        t0: f64,
        t1: f64,
        translation: &Bound<'py, PyAny>,
        rotation: &Bound<'py, PyAny>,
        cov: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (tr, rot) = (
            arr3(translation, "translation")?,
            arr3(rotation, "rotation")?,
        );
        let c = dmatrix(cov, "cov", Some(6), Some(6))?;
        let rep = self
            .inner
            .with(py, |f| f.update_vme(t0, t1, tr, rot, &c))?
            .or_fusion_error(py)?;
        report_to_py(py, &rep)
    }

    /// A position fix `(3,)` (world, m) with covariance `(3, 3)`.
    fn update_position<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        position: &Bound<'py, PyAny>,
        cov: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = arr3(position, "position")?;
        let c = dmatrix(cov, "cov", Some(3), Some(3))?;
        let rep = self
            .inner
            .with(py, |f| f.update_position(t, p, &c))?
            .or_fusion_error(py)?;
        report_to_py(py, &rep)
    }

    /// The generic update at time `t` (predict there first with `predict_to` to evaluate `hx` and `H`
    /// at the predicted mean): `z` `(m,)`, `hx` `(m,)`, `H` `(m, 30)`, `R` `(m, m)`, optional gate.
    #[pyo3(signature = (t, z, hx, H, R, gate=None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn update<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        z: &Bound<'py, PyAny>,
        hx: &Bound<'py, PyAny>,
        H: &Bound<'py, PyAny>,
        R: &Bound<'py, PyAny>,
        gate: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (zz, model) = evaluated(z, hx, H, R, idx::N)?;
        check_gate(py, gate)?;
        // the time check and the update under one lock: no other update comes between them
        let rep = self.inner.with(py, |f| {
            if t == f.time() {
                Ok(f.update_generic(t, &model, &zz, gate))
            } else {
                Err(f.time())
            }
        })?;
        let rep = rep.map_err(|current| {
            input_error(
                py,
                format!(
                    "t: the generic update is evaluated at the filter's time {current}; call predict_to({t}) first and evaluate hx and H there"
                ),
            )
        })?;
        let rep = rep.or_fusion_error(py)?;
        report_to_py(py, &rep)
    }
}

fn times(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let t = vector(obj, name)?;
    if t.len() != n {
        return Err(input_error(
            obj.py(),
            format!(
                "{name}: expected {n} timestamps (one per row), got {}",
                t.len()
            ),
        ));
    }
    Ok(t)
}

/// The batch run: every sensor's arrays (empty for an absent sensor), the events merged by time in
/// Rust. Returns the mean, variances and pose covariance after each distinct time, the
/// diagnostics (time, sensor code: the index in `SENSOR_NAMES`, NIS, accepted, dimension), the
/// detector's still intervals, the count of measurements before `t0` left out, and the NIS
/// monitor's windows (`monitor_window_s`, two-sided `monitor_probability`).
#[pyfunction]
#[pyo3(signature = (filter, imu_t, gyro, accel, incl_t, incl, odo_t, odo, image_t, vme_t0, vme_t1, vme, vme_cov, pos_t, pos, pos_cov, output_every=1, skip_before_t0=true, monitor_window_s=10.0, monitor_probability=0.99, cmd_t=None, cmd=None))]
#[allow(clippy::too_many_arguments)]
pub fn fusion_run<'py>(
    py: Python<'py>,
    filter: &PyRoverFilter,
    imu_t: &Bound<'py, PyAny>,
    gyro: &Bound<'py, PyAny>,
    accel: &Bound<'py, PyAny>,
    incl_t: &Bound<'py, PyAny>,
    incl: &Bound<'py, PyAny>,
    odo_t: &Bound<'py, PyAny>,
    odo: &Bound<'py, PyAny>,
    image_t: &Bound<'py, PyAny>,
    vme_t0: &Bound<'py, PyAny>,
    vme_t1: &Bound<'py, PyAny>,
    vme: &Bound<'py, PyAny>,
    vme_cov: &Bound<'py, PyAny>,
    pos_t: &Bound<'py, PyAny>,
    pos: &Bound<'py, PyAny>,
    pos_cov: &Bound<'py, PyAny>,
    output_every: usize,
    skip_before_t0: bool,
    monitor_window_s: f64,
    monitor_probability: f64,
    cmd_t: Option<&Bound<'py, PyAny>>,
    cmd: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    check_monitor(py, monitor_window_s, monitor_probability)?;
    let commands = match (cmd_t, cmd) {
        (Some(ct), Some(c)) => {
            let rows = rows::<2>(c, "cmd")?;
            let t = times(ct, "cmd_t", rows.len())?;
            t.into_iter().zip(rows).collect::<Vec<_>>()
        }
        (None, None) => Vec::new(),
        _ => {
            return Err(input_error(
                py,
                "cmd_t, cmd: expected both (the commands' times and their (speed, yaw rate) rows) or neither".into(),
            ))
        }
    };
    if output_every == 0 {
        return Err(input_error(
            py,
            "output_every: expected an integer >= 1, got 0".into(),
        ));
    }
    let gyro = crate::arrays::rows_in_place::<3>(gyro, "gyro")?;
    let accel = crate::arrays::rows_in_place::<3>(accel, "accel")?;
    let (gyro, accel) = (gyro.as_array(), accel.as_array());
    let n_imu = gyro.nrows();
    if accel.nrows() != n_imu {
        return Err(input_error(
            py,
            format!(
                "accel: expected {n_imu} rows (one per gyro row), got {}",
                accel.nrows()
            ),
        ));
    }
    let imu_t = times(imu_t, "imu_t", n_imu)?;
    let incl = rows::<2>(incl, "incl")?;
    let incl_t = times(incl_t, "incl_t", incl.len())?;
    let odo = rows::<4>(odo, "odo")?;
    let odo_t = times(odo_t, "odo_t", odo.len())?;
    let image_t = vector(image_t, "image_t")?;
    let vme = rows::<6>(vme, "vme")?;
    let vme_cov = rows::<36>(vme_cov, "vme_cov")?;
    if vme_cov.len() != vme.len() {
        return Err(input_error(
            py,
            format!(
                "vme_cov: expected {} rows, got {}",
                vme.len(),
                vme_cov.len()
            ),
        ));
    }
    let vme_t0 = times(vme_t0, "vme_t0", vme.len())?;
    let vme_t1 = times(vme_t1, "vme_t1", vme.len())?;
    let pos = rows::<3>(pos, "pos")?;
    let pos_cov = rows::<9>(pos_cov, "pos_cov")?;
    if pos_cov.len() != pos.len() {
        return Err(input_error(
            py,
            format!(
                "pos_cov: expected {} rows, got {}",
                pos.len(),
                pos_cov.len()
            ),
        ));
    }
    let pos_t = times(pos_t, "pos_t", pos.len())?;
    let mut events =
        Vec::with_capacity(n_imu + incl.len() + odo.len() + image_t.len() + vme.len() + pos.len());
    for ((t, g), a) in imu_t.iter().zip(gyro.rows()).zip(accel.rows()) {
        events.push(Event::Imu {
            t: *t,
            gyro: [g[0], g[1], g[2]],
            accel: [a[0], a[1], a[2]],
        });
    }
    for (t, r) in incl_t.iter().zip(&incl) {
        events.push(Event::Inclinometer {
            t: *t,
            roll: r[0],
            pitch: r[1],
        });
    }
    for (t, r) in odo_t.iter().zip(&odo) {
        events.push(Event::Odometry {
            t: *t,
            velocity: [r[0], r[1], r[2]],
            yaw_rate: r[3],
        });
    }
    for t in &image_t {
        events.push(Event::Image { t: *t });
    }
    for (t, r) in &commands {
        events.push(Event::Command {
            t: *t,
            speed: r[0],
            yaw_rate: r[1],
        });
    }
    for k in 0..vme.len() {
        if vme_t1[k] <= vme_t0[k] {
            return Err(input_error(
                py,
                format!(
                    "vme_t1: row {k}: t1 {} must be after t0 {}",
                    vme_t1[k], vme_t0[k]
                ),
            ));
        }
        let r = &vme[k];
        events.push(Event::Vme {
            t0: vme_t0[k],
            t1: vme_t1[k],
            translation: [r[0], r[1], r[2]],
            rotation: [r[3], r[4], r[5]],
            cov: Box::new(DMatrix::from_row_slice(6, 6, &vme_cov[k])),
        });
    }
    for (k, (t, r)) in pos_t.iter().zip(&pos).enumerate() {
        events.push(Event::Position {
            t: *t,
            position: *r,
            cov: Box::new(DMatrix::from_row_slice(3, 3, &pos_cov[k])),
        });
    }
    // a copy of the filter as it is now: the run does not hold the filter's lock
    let start = filter.inner.with(py, |f| f.clone())?;
    let options = RunOptions {
        output_every,
        skip_before_t0,
    };
    let (out, windows) = py
        .detach(|| {
            rf::run(start, events, &options).map(|out| {
                let w = monitor::nis_windows(
                    &out.diagnostics,
                    monitor_window_s,
                    monitor_probability,
                    MONITOR_MAX_RATE_HZ,
                );
                (out, w)
            })
        })
        .or_fusion_error(py)?;
    let n = out.t.len();
    let flat = |vs: &Vec<DVector<f64>>| -> Vec<f64> {
        vs.iter().flat_map(|v| v.iter().copied()).collect()
    };
    let d = PyDict::new(py);
    d.set_item("t", vector_to_py(py, out.t.clone()))?;
    d.set_item("x", vector_to_py(py, flat(&out.x)).reshape([n, idx::N])?)?;
    d.set_item(
        "var",
        vector_to_py(py, flat(&out.var)).reshape([n, idx::N])?,
    )?;
    let pc: Vec<f64> = out
        .pose_cov
        .iter()
        .flat_map(|m| m.transpose().iter().copied().collect::<Vec<_>>())
        .collect();
    d.set_item("pose_cov", vector_to_py(py, pc).reshape([n, 6, 6])?)?;
    d.set_item(
        "diag_t",
        vector_to_py(py, out.diagnostics.iter().map(|g| g.t).collect()),
    )?;
    d.set_item(
        "diag_sensor",
        numpy::PyArray1::from_vec(
            py,
            out.diagnostics
                .iter()
                .map(|g| g.sensor.code() as i64)
                .collect(),
        ),
    )?;
    d.set_item(
        "diag_nis",
        vector_to_py(py, out.diagnostics.iter().map(|g| g.nis).collect()),
    )?;
    d.set_item(
        "diag_accepted",
        numpy::PyArray1::from_vec(py, out.diagnostics.iter().map(|g| g.accepted).collect()),
    )?;
    let dims: Vec<i64> = out.diagnostics.iter().map(|g| i64::from(g.dim)).collect();
    d.set_item("diag_dim", numpy::PyArray1::from_vec(py, dims))?;
    d.set_item("vme_unmatched", out.vme_unmatched)?;
    d.set_item("skipped_before_t0", out.skipped_before_t0)?;
    d.set_item("still", intervals_to_py(py, &out.still))?;
    windows_to_py(py, &d, &windows)?;
    Ok(d)
}

/// The monitor's thinning of each sensor's innovations (see `solero_core::fusion::monitor`).
const MONITOR_MAX_RATE_HZ: f64 = 10.0;

fn check_monitor(py: Python<'_>, window_s: f64, probability: f64) -> PyResult<()> {
    if !(window_s.is_finite() && window_s > 0.0) {
        return Err(input_error(
            py,
            format!("monitor_window_s: expected a window > 0 s, got {window_s}"),
        ));
    }
    if !(probability > 0.0 && probability < 1.0) {
        return Err(input_error(
            py,
            format!("monitor_probability: expected a probability in (0, 1), got {probability}"),
        ));
    }
    Ok(())
}

/// The monitor's windows as columns `monitor_*` of `d` (sensor code, -1 for none).
fn windows_to_py(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    windows: &[monitor::Window],
) -> PyResult<()> {
    let col = |f: fn(&monitor::Window) -> f64| vector_to_py(py, windows.iter().map(f).collect());
    d.set_item(
        "monitor_sensor",
        numpy::PyArray1::from_vec(
            py,
            windows
                .iter()
                .map(|w| w.sensor.map_or(-1, |s| s.code() as i64))
                .collect(),
        ),
    )?;
    d.set_item("monitor_t0", col(|w| w.t_start))?;
    d.set_item("monitor_t1", col(|w| w.t_end))?;
    d.set_item("monitor_statistic", col(|w| w.statistic))?;
    d.set_item("monitor_dof", col(|w| w.dof as f64))?;
    d.set_item("monitor_lower", col(|w| w.lower))?;
    d.set_item("monitor_upper", col(|w| w.upper))?;
    Ok(())
}

/// Chi-square windows over any statistic: `t` `(N,)` in time order, `statistic` `(N,)` (e.g. a
/// NEES), `dof` `(N,)`; returns the monitor's columns for windows of `window_s`.
#[pyfunction]
#[pyo3(signature = (t, statistic, dof, window_s, probability=0.99))]
pub fn consistency_windows<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    statistic: &Bound<'py, PyAny>,
    dof: &Bound<'py, PyAny>,
    window_s: f64,
    probability: f64,
) -> PyResult<Bound<'py, PyDict>> {
    check_monitor(py, window_s, probability)?;
    let tt = vector(t, "t")?;
    let s = times(statistic, "statistic", tt.len())?;
    let k = times(dof, "dof", tt.len())?;
    if tt.windows(2).any(|w| w[1] < w[0]) {
        return Err(input_error(
            py,
            "t: expected times in increasing order".into(),
        ));
    }
    if s.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(input_error(
            py,
            "statistic: expected finite values >= 0".into(),
        ));
    }
    if k.iter()
        .any(|v| !(v.is_finite() && *v >= 1.0 && v.fract() == 0.0))
    {
        return Err(input_error(py, "dof: expected integers >= 1".into()));
    }
    let samples: Vec<(f64, f64, usize)> = tt
        .iter()
        .zip(&s)
        .zip(&k)
        .map(|((t, s), k)| (*t, *s, *k as usize))
        .collect();
    let w = monitor::windows(&samples, None, window_s, probability);
    let d = PyDict::new(py);
    windows_to_py(py, &d, &w)?;
    Ok(d)
}

/// The sensors' names in the order of their codes.
pub fn sensor_names() -> Vec<&'static str> {
    Sensor::ALL.iter().map(|s| s.name()).collect()
}

/// State dimension and block offsets, for Python.
pub fn state_layout() -> Vec<(&'static str, usize, usize)> {
    vec![
        ("p", idx::P, 3),
        ("v", idx::V, 3),
        ("att", idx::ATT, 3),
        ("w", idx::W, 3),
        ("a", idx::A, 3),
        ("bg", idx::BG, 3),
        ("ba", idx::BA, 3),
        ("sgz", idx::SGZ, 1),
        ("sox", idx::SOX, 1),
        ("soz", idx::SOZ, 1),
        ("cp", idx::CP, 3),
        ("catt", idx::CATT, 3),
    ]
}
