//! Bindings of `solero_core::fusion::init`: static alignment, heading from a GNSS course, the
//! offset between two clocks. IMU readings come in the IMU's frame and are rotated into the body by
//! the parameters' mounting rotation, as the filter does.

use crate::arrays::{points, rows, rows_to_py, vector, vector_to_py};
use crate::errors::input_error;
use crate::fusion::PyFilterParams;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use solero_core::fusion::init;

/// IMU times, gyro and accelerometer readings.
type ImuSeries = (Vec<f64>, Vec<Vector3<f64>>, Vec<Vector3<f64>>);

/// IMU times and readings in the body frame, with matching lengths and increasing times.
fn imu_body(
    py: Python<'_>,
    t: &Bound<'_, PyAny>,
    gyro: &Bound<'_, PyAny>,
    accel: Option<&Bound<'_, PyAny>>,
    params: &PyFilterParams,
) -> PyResult<ImuSeries> {
    let t = vector(t, "t")?;
    let rot = params.model_params().imu_rotation;
    let g: Vec<Vector3<f64>> = points(gyro, "gyro")?.iter().map(|v| rot * v).collect();
    let a: Vec<Vector3<f64>> = match accel {
        Some(a) => points(a, "accel")?.iter().map(|v| rot * v).collect(),
        None => Vec::new(),
    };
    if g.len() != t.len() || (accel.is_some() && a.len() != t.len()) {
        return Err(input_error(
            py,
            format!(
                "gyro, accel: expected one row per time ({} times), got {} and {}",
                t.len(),
                g.len(),
                a.len()
            ),
        ));
    }
    if t.windows(2).any(|w| w[1] <= w[0]) {
        return Err(input_error(
            py,
            "t: expected strictly increasing times".into(),
        ));
    }
    Ok((t, g, a))
}

fn positive(py: Python<'_>, v: f64, name: &str) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(input_error(
            py,
            format!("{name}: expected a finite value > 0, got {v}"),
        ))
    }
}

/// The still prefix of an IMU stream and what it tells (`None` if the log does not start still for
/// `min_s`): `t_start`, `t_end`, `samples`, `gyro_bias` (3,) rad/s, `gyro_std`, `accel_std` (3,),
/// `roll`, `pitch` (rad), `gravity` (m/s²), all in the body frame.
#[pyfunction]
#[pyo3(signature = (t, gyro, accel, params, min_s=1.0, max_s=60.0, max_bias=0.1, probability=0.999))]
#[allow(clippy::too_many_arguments)]
pub fn static_alignment<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    gyro: &Bound<'py, PyAny>,
    accel: &Bound<'py, PyAny>,
    params: &PyFilterParams,
    min_s: f64,
    max_s: f64,
    max_bias: f64,
    probability: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let (t, g, a) = imu_body(py, t, gyro, Some(accel), params)?;
    let (min_s, max_s) = (positive(py, min_s, "min_s")?, positive(py, max_s, "max_s")?);
    let max_bias = positive(py, max_bias, "max_bias")?;
    if !(probability > 0.5 && probability < 1.0) {
        return Err(input_error(
            py,
            format!("probability: expected a value in (0.5, 1), got {probability}"),
        ));
    }
    let window = params.constraints().still_window_s;
    let found = py
        .detach(|| init::static_alignment(&t, &g, &a, window, min_s, max_s, max_bias, probability));
    let Some(al) = found else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("t_start", al.t_start)?;
    d.set_item("t_end", al.t_end)?;
    d.set_item("samples", al.samples)?;
    for (name, v) in [
        ("gyro_bias", al.gyro_bias),
        ("gyro_std", al.gyro_std),
        ("accel_std", al.accel_std),
    ] {
        d.set_item(name, vector_to_py(py, v.iter().copied().collect()))?;
    }
    d.set_item("roll", al.roll)?;
    d.set_item("pitch", al.pitch)?;
    d.set_item("gravity", al.gravity)?;
    Ok(Some(d))
}

/// The heading (rad) integrated from the gyros (IMU frame; `bias` (3,) in the body frame removed)
/// at constant `roll` and `pitch`, at every time, 0 at `t[0]`.
#[pyfunction]
pub fn integrated_heading<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    gyro: &Bound<'py, PyAny>,
    bias: &Bound<'py, PyAny>,
    roll: f64,
    pitch: f64,
    params: &PyFilterParams,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (t, g, _) = imu_body(py, t, gyro, None, params)?;
    let b = vector(bias, "bias")?;
    if b.len() != 3 {
        return Err(input_error(
            py,
            format!("bias: expected 3 values, got {}", b.len()),
        ));
    }
    if !(roll.is_finite() && pitch.is_finite()) {
        return Err(input_error(
            py,
            "roll, pitch: expected finite angles".into(),
        ));
    }
    let psi = init::integrated_heading(&t, &g, &Vector3::new(b[0], b[1], b[2]), roll, pitch);
    Ok(vector_to_py(py, psi))
}

/// Chords between consecutive fixes driven at `min_speed` (m/s) or faster and at least
/// `min_length` m long: rows `(t_a, t_b, course)` `(K, 3)`, the course from east, counter-clockwise.
#[pyfunction]
#[pyo3(signature = (fix_t, fix_p, min_speed=0.05, min_length=0.2))]
pub fn course_chords<'py>(
    py: Python<'py>,
    fix_t: &Bound<'py, PyAny>,
    fix_p: &Bound<'py, PyAny>,
    min_speed: f64,
    min_length: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (ft, fp) = fixes(py, fix_t, fix_p)?;
    let c = init::course_chords(
        &ft,
        &fp,
        positive(py, min_speed, "min_speed")?,
        positive(py, min_length, "min_length")?,
    );
    let rows: Vec<[f64; 3]> = c.iter().map(|&(a, b, k)| [a, b, k]).collect();
    Ok(rows_to_py(py, &rows))
}

fn fixes(
    py: Python<'_>,
    fix_t: &Bound<'_, PyAny>,
    fix_p: &Bound<'_, PyAny>,
) -> PyResult<(Vec<f64>, Vec<[f64; 3]>)> {
    let ft = vector(fix_t, "fix_t")?;
    let fp = rows::<3>(fix_p, "fix_p")?;
    if fp.len() != ft.len() {
        return Err(input_error(
            py,
            format!(
                "fix_p: expected {} rows (one per fix time), got {}",
                ft.len(),
                fp.len()
            ),
        ));
    }
    if ft.windows(2).any(|w| w[1] <= w[0]) {
        return Err(input_error(
            py,
            "fix_t: expected strictly increasing times".into(),
        ));
    }
    Ok((ft, fp))
}

fn chords_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64, f64)>> {
    Ok(rows::<3>(obj, "chords")?
        .into_iter()
        .map(|r| (r[0], r[1], r[2]))
        .collect())
}

/// The start heading from the first course over ground after `t[0]`: `(yaw, sigma)` in rad, or
/// None without a chord. `psi` is `integrated_heading` at the IMU times `t`; the fixes on the IMU's
/// clock; `fix_sigma` the fixes' horizontal standard deviation (m).
#[pyfunction]
pub fn heading_from_course(
    py: Python<'_>,
    t: &Bound<'_, PyAny>,
    psi: &Bound<'_, PyAny>,
    chords: &Bound<'_, PyAny>,
    fix_sigma: f64,
    fix_t: &Bound<'_, PyAny>,
    fix_p: &Bound<'_, PyAny>,
) -> PyResult<Option<(f64, f64)>> {
    let tt = vector(t, "t")?;
    let ps = vector(psi, "psi")?;
    if ps.len() != tt.len() || tt.is_empty() {
        return Err(input_error(
            py,
            format!(
                "psi: expected {} values (one per time), got {}",
                tt.len(),
                ps.len()
            ),
        ));
    }
    let (ft, fp) = fixes(py, fix_t, fix_p)?;
    let ch = chords_arg(chords)?;
    Ok(init::heading_from_course(
        &tt,
        &ps,
        &ch,
        positive(py, fix_sigma, "fix_sigma")?,
        &ft,
        &fp,
    ))
}

/// The offset `d` (s, fixes' time = IMU time + d) that best aligns the integrated heading `psi`
/// (at IMU times `t`) with the chords' courses, searched over `[lo, hi]` by `step`: `(d, rms)`,
/// the RMS (rad) of course minus heading there; None with fewer than 3 usable chords.
#[pyfunction]
#[pyo3(signature = (t, psi, chords, lo=-10.0, hi=10.0, step=0.05))]
#[allow(clippy::too_many_arguments)]
pub fn clock_offset(
    py: Python<'_>,
    t: &Bound<'_, PyAny>,
    psi: &Bound<'_, PyAny>,
    chords: &Bound<'_, PyAny>,
    lo: f64,
    hi: f64,
    step: f64,
) -> PyResult<Option<(f64, f64)>> {
    let tt = vector(t, "t")?;
    let ps = vector(psi, "psi")?;
    if ps.len() != tt.len() {
        return Err(input_error(
            py,
            format!(
                "psi: expected {} values (one per time), got {}",
                tt.len(),
                ps.len()
            ),
        ));
    }
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Err(input_error(
            py,
            format!("lo, hi: expected finite bounds with lo < hi, got {lo}, {hi}"),
        ));
    }
    let step = positive(py, step, "step")?;
    let ch = chords_arg(chords)?;
    Ok(py.detach(|| init::clock_offset(&tt, &ps, &ch, lo, hi, step)))
}
