//! Bindings of `solero_core::fusion`: the Extended Information Filter with a generic update, so that
//! a user adds a sensor from Python by giving `h(x)`, its Jacobian and its noise.

use crate::arrays::{dmatrix, dmatrix_to_py, dvector, rows, vector, vector_to_py};
use crate::errors::{input_error, IntoPyResult};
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
#[pyclass(module = "solero._core", name = "InformationFilter")]
pub struct PyInformationFilter {
    inner: InformationFilter,
}

#[pymethods]
impl PyInformationFilter {
    #[new]
    fn new(py: Python<'_>, x0: &Bound<'_, PyAny>, p0: &Bound<'_, PyAny>) -> PyResult<Self> {
        let x = dvector(x0, "x0", None)?;
        let p = dmatrix(p0, "p0", Some(x.len()), Some(x.len()))?;
        Ok(PyInformationFilter {
            inner: InformationFilter::new(x, &p).or_input_error(py)?,
        })
    }

    /// The mean `(n,)`.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        mean_to_py(py, &self.inner)
    }

    /// The covariance `(n, n)`.
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        covariance_to_py(py, &self.inner)
    }

    /// The information matrix `(n, n)`.
    #[getter]
    #[allow(non_snake_case)]
    fn Y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        dmatrix_to_py(py, self.inner.information())
    }

    /// The information vector `(n,)`.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        information_vector_to_py(py, &self.inner)
    }

    /// Prediction to `x_pred` `(n,)` with Jacobian `F` `(n, n)` and process noise `Q` `(n, n)`.
    #[pyo3(signature = (x_pred, F, Q))]
    #[allow(non_snake_case)]
    fn predict(
        &mut self,
        py: Python<'_>,
        x_pred: &Bound<'_, PyAny>,
        F: &Bound<'_, PyAny>,
        Q: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let n = self.inner.x().len();
        let xp = dvector(x_pred, "x_pred", Some(n))?;
        let f = dmatrix(F, "F", Some(n), Some(n))?;
        let q = dmatrix(Q, "Q", Some(n), Some(n))?;
        self.inner.predict(xp, &f, &q).or_input_error(py)
    }

    /// The generic update: measurement `z` `(m,)`, the model evaluated at the current mean (`hx`
    /// `(m,)`, Jacobian `H` `(m, n)`), noise `R` `(m, m)`; `gate` rejects a NIS above it. Returns
    /// `innovation`, `nis` and `accepted`.
    #[pyo3(signature = (z, hx, H, R, gate=None))]
    #[allow(non_snake_case)]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
        hx: &Bound<'py, PyAny>,
        H: &Bound<'py, PyAny>,
        R: &Bound<'py, PyAny>,
        gate: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (zz, model) = evaluated(z, hx, H, R, self.inner.x().len())?;
        check_gate(py, gate)?;
        let rep = self.inner.update(&model, &zz, gate).or_input_error(py)?;
        report_to_py(py, &rep)
    }
}

fn mean_to_py<'py>(py: Python<'py>, f: &InformationFilter) -> Bound<'py, PyArray1<f64>> {
    vector_to_py(py, f.x().iter().copied().collect())
}

fn covariance_to_py<'py>(
    py: Python<'py>,
    f: &InformationFilter,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    Ok(dmatrix_to_py(py, &f.covariance().or_input_error(py)?))
}

fn information_vector_to_py<'py>(
    py: Python<'py>,
    f: &InformationFilter,
) -> Bound<'py, PyArray1<f64>> {
    vector_to_py(py, f.information_vector().iter().copied().collect())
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

use solero_core::fusion::filter::{self as rf, Event, Gates, RoverFilter, Sensor};
use solero_core::fusion::model::{idx, ModelParams};
use solero_core::fusion::UpdateReport;

/// Every parameter by its Python name: (name, getter, setter).
type Field = (
    &'static str,
    fn(&PyFilterParams) -> Option<f64>,
    fn(&mut PyFilterParams, Option<f64>),
);

macro_rules! gm_fields {
    ($($name:literal, $sig:literal, $f:ident);* $(;)?) => {
        [$(
            ($name, (|p: &PyFilterParams| Some(p.model.$f.tau_s)) as fn(&PyFilterParams) -> Option<f64>,
             (|p: &mut PyFilterParams, v: Option<f64>| p.model.$f.tau_s = v.unwrap_or(f64::NAN)) as fn(&mut PyFilterParams, Option<f64>)),
            ($sig, (|p: &PyFilterParams| Some(p.model.$f.sigma)) as fn(&PyFilterParams) -> Option<f64>,
             (|p: &mut PyFilterParams, v: Option<f64>| p.model.$f.sigma = v.unwrap_or(f64::NAN)) as fn(&mut PyFilterParams, Option<f64>)),
        )*]
    };
}

macro_rules! scalar_fields {
    ($($name:literal, $f:ident);* $(;)?) => {
        [$(
            ($name, (|p: &PyFilterParams| Some(p.model.$f)) as fn(&PyFilterParams) -> Option<f64>,
             (|p: &mut PyFilterParams, v: Option<f64>| p.model.$f = v.unwrap_or(f64::NAN)) as fn(&mut PyFilterParams, Option<f64>)),
        )*]
    };
}

macro_rules! gate_fields {
    ($($name:literal, $f:ident);* $(;)?) => {
        [$(
            ($name, (|p: &PyFilterParams| p.gates.$f) as fn(&PyFilterParams) -> Option<f64>,
             (|p: &mut PyFilterParams, v: Option<f64>| p.gates.$f = v) as fn(&mut PyFilterParams, Option<f64>)),
        )*]
    };
}

macro_rules! vector_fields {
    ($($name:literal, $f:ident, $c:ident);* $(;)?) => {
        [$(
            ($name, (|p: &PyFilterParams| Some(p.model.$f.$c)) as fn(&PyFilterParams) -> Option<f64>,
             (|p: &mut PyFilterParams, v: Option<f64>| p.model.$f.$c = v.unwrap_or(f64::NAN)) as fn(&mut PyFilterParams, Option<f64>)),
        )*]
    };
}

fn fields() -> Vec<Field> {
    let mut out: Vec<Field> = Vec::new();
    out.extend(gm_fields![
        "rate_tau_s", "rate_sigma", rate;
        "acceleration_tau_s", "acceleration_sigma", accel;
        "gyro_bias_tau_s", "gyro_bias_sigma", gyro_bias;
        "accel_bias_tau_s", "accel_bias_sigma", accel_bias;
        "gyro_scale_tau_s", "gyro_scale_sigma", gyro_scale;
        "odometry_scale_tau_s", "odometry_scale_sigma", odometry_scale;
    ]);
    out.extend(scalar_fields![
        "position_noise", position_noise;
        "velocity_noise", velocity_noise;
        "attitude_noise", attitude_noise;
        "gravity", gravity;
        "gyro_sigma", gyro_sigma;
        "accel_sigma", accel_sigma;
        "inclinometer_sigma", inclinometer_sigma;
        "odometry_sigma", odometry_sigma;
        "odometry_accel_gain", odometry_accel_gain;
        "odometry_rate_gain", odometry_rate_gain;
        "odometry_yaw_sigma", odometry_yaw_sigma;
        "odometry_yaw_gain", odometry_yaw_gain;
    ]);
    out.extend(vector_fields![
        "lever_arm_x", lever_arm, x;
        "lever_arm_y", lever_arm, y;
        "lever_arm_z", lever_arm, z;
        "gyro_bias_mean_x", gyro_bias_mean, x;
        "gyro_bias_mean_y", gyro_bias_mean, y;
        "gyro_bias_mean_z", gyro_bias_mean, z;
        "accel_bias_mean_x", accel_bias_mean, x;
        "accel_bias_mean_y", accel_bias_mean, y;
        "accel_bias_mean_z", accel_bias_mean, z;
    ]);
    out.extend(gate_fields![
        "gate_gyro", gyro;
        "gate_accel", accel;
        "gate_inclinometer", inclinometer;
        "gate_odometry", odometry;
        "gate_vme", vme;
        "gate_position", position;
    ]);
    out
}

/// The filter's process model, sensor noise and gates; every keyword optional (defaults documented
/// in `solero.fusion`).
#[pyclass(module = "solero._core", name = "FilterParams", from_py_object)]
#[derive(Clone)]
pub struct PyFilterParams {
    model: ModelParams,
    gates: Gates,
}

#[pymethods]
impl PyFilterParams {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut p = PyFilterParams {
            model: ModelParams::default(),
            gates: Gates::default(),
        };
        let fields = fields();
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let key: String = k.extract()?;
                let Some((_, _, set)) = fields.iter().find(|(n, _, _)| *n == key) else {
                    let names: Vec<&str> = fields.iter().map(|f| f.0).collect();
                    return Err(input_error(
                        py,
                        format!(
                            "FilterParams: unknown parameter {key:?}; expected one of {names:?}"
                        ),
                    ));
                };
                let value: Option<f64> = if v.is_none() {
                    if !key.starts_with("gate_") {
                        return Err(input_error(
                            py,
                            format!("{key}: expected a number, got None"),
                        ));
                    }
                    None
                } else {
                    Some(v.extract().map_err(|_| {
                        input_error(py, format!("{key}: expected a number, got {}", v))
                    })?)
                };
                if let Some(g) = value.filter(|_| key.starts_with("gate_")) {
                    if !(g.is_finite() && g > 0.0) {
                        return Err(input_error(
                            py,
                            format!("{key}: expected a NIS threshold > 0 or None, got {g}"),
                        ));
                    }
                }
                set(&mut p, value);
            }
        }
        p.model.validate().or_input_error(py)?;
        Ok(p)
    }

    /// All parameters by name.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, get, _) in fields() {
            d.set_item(name, get(self))?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let parts: Vec<String> = fields()
            .iter()
            .map(|(n, get, _)| match get(self) {
                Some(v) => format!("{n}={v}"),
                None => format!("{n}=None"),
            })
            .collect();
        format!("FilterParams({})", parts.join(", "))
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
            format!("{name}: expected a finite number, got {v}"),
        ))
    }
}

/// The rover's EIF online: predict to a time, one update per sensor, and the generic update.
#[pyclass(module = "solero._core", name = "RoverFilter")]
pub struct PyRoverFilter {
    inner: RoverFilter,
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
        let params = match params {
            Some(p) => p,
            None => PyFilterParams {
                model: ModelParams::default(),
                gates: Gates::default(),
            },
        };
        let inner = RoverFilter::new(finite(py, t0, "t0")?, x, &p, params.model, params.gates)
            // the core names the covariance p0; the Python argument is P0
            .map_err(|e| input_error(py, e.to_string().replacen("p0:", "P0:", 1)))?;
        Ok(PyRoverFilter { inner })
    }

    /// The filter's time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.inner.time()
    }

    /// The mean `(30,)`.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        mean_to_py(py, self.inner.filter())
    }

    /// The covariance `(30, 30)`.
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        covariance_to_py(py, self.inner.filter())
    }

    /// The information matrix `(30, 30)`.
    #[getter]
    #[allow(non_snake_case)]
    fn Y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        dmatrix_to_py(py, self.inner.filter().information())
    }

    /// The information vector `(30,)`.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        information_vector_to_py(py, self.inner.filter())
    }

    /// The time of the image whose pose the clone holds (None before the first image).
    #[getter]
    fn clone_time(&self) -> Option<f64> {
        self.inner.clone_time()
    }

    /// Predicts to time `t` (no-op at the filter's time; an error before it).
    fn predict_to(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        self.inner.predict_to(t).or_input_error(py)
    }

    /// IMU sample: `gyro` `(3,)` rad/s and `accel` `(3,)` m/s², body frame, as two updates; returns
    /// the gyro's and the accelerometer's reports.
    fn update_imu<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        gyro: &Bound<'py, PyAny>,
        accel: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let (g, a) = (arr3(gyro, "gyro")?, arr3(accel, "accel")?);
        let (rg, ra) = self.inner.update_imu(t, g, a).or_input_error(py)?;
        Ok((report_to_py(py, &rg)?, report_to_py(py, &ra)?))
    }

    /// Inclinometer: roll and pitch, rad.
    fn update_inclinometer<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        roll: f64,
        pitch: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let rep = self
            .inner
            .update_inclinometer(t, finite(py, roll, "roll")?, finite(py, pitch, "pitch")?)
            .or_input_error(py)?;
        report_to_py(py, &rep)
    }

    /// 3D-Odometry over one cycle: `velocity` `(3,)` of O in the body frame (m/s), `yaw_rate` (rad/s).
    fn update_odometry<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        velocity: &Bound<'py, PyAny>,
        yaw_rate: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let v = arr3(velocity, "velocity")?;
        let rep = self
            .inner
            .update_odometry(t, v, finite(py, yaw_rate, "yaw_rate")?)
            .or_input_error(py)?;
        report_to_py(py, &rep)
    }

    /// Marks a camera image at `t`: the next VME motion starts from the pose at `t`.
    fn mark_image(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        self.inner.mark_image(t).or_input_error(py)
    }

    /// VME motion `body_prev_from_body_curr` from image `t0` to `t1`: `translation` `(3,)` m,
    /// `rotation` `(3,)` rotation vector, `cov` `(6, 6)`; gated by `gate_vme`.
    fn update_vme<'py>(
        &mut self,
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
            .update_vme(t0, t1, tr, rot, &c)
            .or_input_error(py)?;
        report_to_py(py, &rep)
    }

    /// A position fix `(3,)` (world, m) with covariance `(3, 3)`.
    fn update_position<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        position: &Bound<'py, PyAny>,
        cov: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = arr3(position, "position")?;
        let c = dmatrix(cov, "cov", Some(3), Some(3))?;
        let rep = self.inner.update_position(t, p, &c).or_input_error(py)?;
        report_to_py(py, &rep)
    }

    /// The generic update at time `t` (predict there first with `predict_to` to evaluate `hx` and `H`
    /// at the predicted mean): `z` `(m,)`, `hx` `(m,)`, `H` `(m, 30)`, `R` `(m, m)`, optional gate.
    #[pyo3(signature = (t, z, hx, H, R, gate=None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn update<'py>(
        &mut self,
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
        if t != self.inner.time() {
            return Err(input_error(
                py,
                format!(
                    "t: the generic update is evaluated at the filter's time {}; call predict_to({t}) first and evaluate hx and H there",
                    self.inner.time()
                ),
            ));
        }
        let rep = self
            .inner
            .update_generic(t, &model, &zz, gate)
            .or_input_error(py)?;
        report_to_py(py, &rep)
    }
}

fn sensor_code(s: Sensor) -> i64 {
    match s {
        Sensor::Gyro => 0,
        Sensor::Accel => 1,
        Sensor::Inclinometer => 2,
        Sensor::Odometry => 3,
        Sensor::Vme => 4,
        Sensor::Position => 5,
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
/// Rust. Returns the mean, variances and pose covariance after each distinct time, and the
/// diagnostics (time, sensor code 0 gyro / 1 accel / 2 inclinometer / 3 odometry / 4 vme / 5 position, NIS,
/// accepted).
#[pyfunction]
#[pyo3(signature = (filter, imu_t, imu, incl_t, incl, odo_t, odo, image_t, vme_t0, vme_t1, vme, vme_cov, pos_t, pos, pos_cov, output_every=1))]
#[allow(clippy::too_many_arguments)]
pub fn fusion_run<'py>(
    py: Python<'py>,
    filter: &PyRoverFilter,
    imu_t: &Bound<'py, PyAny>,
    imu: &Bound<'py, PyAny>,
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
) -> PyResult<Bound<'py, PyDict>> {
    if output_every == 0 {
        return Err(input_error(
            py,
            "output_every: expected an integer >= 1, got 0".into(),
        ));
    }
    let imu = rows::<6>(imu, "imu")?;
    let imu_t = times(imu_t, "imu_t", imu.len())?;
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
    let mut events = Vec::with_capacity(
        imu.len() + incl.len() + odo.len() + image_t.len() + vme.len() + pos.len(),
    );
    for (t, r) in imu_t.iter().zip(&imu) {
        events.push(Event::Imu {
            t: *t,
            gyro: [r[0], r[1], r[2]],
            accel: [r[3], r[4], r[5]],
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
    if let Some(e) = events.iter().find(|e| e.time() < filter.inner.time()) {
        return Err(input_error(
            py,
            format!(
                "events: a measurement at t = {} is before the filter's time {}",
                e.time(),
                filter.inner.time()
            ),
        ));
    }
    let start = filter.inner.clone();
    let out = py
        .detach(|| rf::run(start, events, output_every))
        .or_input_error(py)?;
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
                .map(|g| sensor_code(g.sensor))
                .collect(),
        ),
    )?;
    d.set_item(
        "diag_nis",
        vector_to_py(py, out.diagnostics.iter().map(|g| g.report.nis).collect()),
    )?;
    d.set_item(
        "diag_accepted",
        numpy::PyArray1::from_vec(
            py,
            out.diagnostics.iter().map(|g| g.report.accepted).collect(),
        ),
    )?;
    let dims: Vec<i64> = out
        .diagnostics
        .iter()
        .map(|g| g.report.innovation.len() as i64)
        .collect();
    d.set_item("diag_dim", numpy::PyArray1::from_vec(py, dims))?;
    d.set_item("vme_unmatched", out.vme_unmatched)?;
    Ok(d)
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
