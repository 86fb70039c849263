//! Bindings of `solero_core::vision`: the online stereo VME, the motion stage alone, and stereo
//! matching of one pair. Images are read in place (read-only numpy views, no copy) with the GIL
//! released; settings come as a dict whose defaults live in the core (`VME_DEFAULT_PARAMS`).

use crate::arrays::{dmatrix_to_py, image_u8, matrices_to_py, rows, rows_to_py, vector_to_py};
use crate::errors::{input_error, IntoPyResult};
use crate::locked::Locked;
use nalgebra::{DMatrix, Matrix3};
use numpy::{IntoPyArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use solero_core::vision::{
    camera::StereoCamera, features::detect, motion::estimate_motion as core_estimate_motion,
    stereo::match_corners, stereo::triangulate_all, stereo::Prepared, GrayImage, MotionEstimate,
    StereoVme, VmeParams,
};

/// One stereo point: left pixel, observation, triangulated point, its covariance.
type Found = ([f64; 2], [f64; 3], [f64; 3], Matrix3<f64>);

fn float(v: &Bound<'_, PyAny>, key: &str) -> PyResult<f64> {
    v.extract::<f64>()
        .map_err(|_| input_error(v.py(), format!("params[{key:?}]: expected a number")))
}

fn count(v: &Bound<'_, PyAny>, key: &str) -> PyResult<usize> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(input_error(
            v.py(),
            format!("params[{key:?}]: expected an integer >= 0, got a bool"),
        ));
    }
    v.extract::<usize>()
        .map_err(|_| input_error(v.py(), format!("params[{key:?}]: expected an integer >= 0")))
}

fn params_from(py: Python<'_>, d: Option<&Bound<'_, PyDict>>) -> PyResult<VmeParams> {
    let mut p = VmeParams::default();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| input_error(py, "params: expected string keys".into()))?;
            match key.as_str() {
                "harris_k" => p.detector.harris_k = float(&v, &key)?,
                "harris_window_radius" => p.detector.window_radius = count(&v, &key)?,
                "harris_threshold" => p.detector.threshold = float(&v, &key)?,
                "cell_px" => p.detector.cell_px = count(&v, &key)?,
                "per_cell" => p.detector.per_cell = count(&v, &key)?,
                "border" => p.detector.border = count(&v, &key)?,
                "patch_radius" => {
                    p.stereo.patch_radius = count(&v, &key)?;
                    p.track.patch_radius = p.stereo.patch_radius;
                }
                "max_disparity" => p.stereo.max_disparity = count(&v, &key)?,
                "min_disparity" => {
                    p.stereo.min_disparity = float(&v, &key)?;
                    p.motion.min_disparity = p.stereo.min_disparity;
                }
                "stereo_min_zncc" => p.stereo.min_zncc = float(&v, &key)?,
                "min_patch_std" => p.stereo.min_patch_std = float(&v, &key)?,
                "search_radius_px" => p.track.search_radius_px = float(&v, &key)?,
                "track_min_zncc" => p.track.min_zncc = float(&v, &key)?,
                "initial_search_radius_px" => p.initial_search_radius_px = float(&v, &key)?,
                "pixel_sigma" => p.motion.pixel_sigma = float(&v, &key)?,
                "inlier_threshold_sigma" => p.motion.inlier_threshold_sigma = float(&v, &key)?,
                "ransac_iterations" => p.motion.ransac_iterations = count(&v, &key)?,
                "ransac_confidence" => p.motion.ransac_confidence = float(&v, &key)?,
                "min_points" => p.motion.min_points = count(&v, &key)?,
                "refine_iterations" => p.motion.refine_iterations = count(&v, &key)?,
                "seed" => p.motion.seed = count(&v, &key)? as u64,
                "min_tracked3" => p.min_tracked3 = count(&v, &key)?,
                "unreliable_inflation" => p.unreliable_inflation = float(&v, &key)?,
                other => {
                    let known: Vec<String> = vme_default_params(py)?
                        .keys()
                        .iter()
                        .map(|k| k.to_string())
                        .collect();
                    return Err(input_error(
                        py,
                        format!(
                            "params: unknown setting {other:?}; known: {}",
                            known.join(", ")
                        ),
                    ));
                }
            }
        }
    }
    p.validate().or_input_error(py)?;
    Ok(p)
}

/// The default settings of the stereo VME, as a dict (the single source of the defaults; exported as
/// the constant `VME_DEFAULT_PARAMS`).
pub fn vme_default_params<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let p = VmeParams::default();
    let d = PyDict::new(py);
    d.set_item("harris_k", p.detector.harris_k)?;
    d.set_item("harris_window_radius", p.detector.window_radius)?;
    d.set_item("harris_threshold", p.detector.threshold)?;
    d.set_item("cell_px", p.detector.cell_px)?;
    d.set_item("per_cell", p.detector.per_cell)?;
    d.set_item("border", p.detector.border)?;
    d.set_item("patch_radius", p.stereo.patch_radius)?;
    d.set_item("max_disparity", p.stereo.max_disparity)?;
    d.set_item("min_disparity", p.stereo.min_disparity)?;
    d.set_item("stereo_min_zncc", p.stereo.min_zncc)?;
    d.set_item("min_patch_std", p.stereo.min_patch_std)?;
    d.set_item("search_radius_px", p.track.search_radius_px)?;
    d.set_item("track_min_zncc", p.track.min_zncc)?;
    d.set_item("initial_search_radius_px", p.initial_search_radius_px)?;
    d.set_item("pixel_sigma", p.motion.pixel_sigma)?;
    d.set_item("inlier_threshold_sigma", p.motion.inlier_threshold_sigma)?;
    d.set_item("ransac_iterations", p.motion.ransac_iterations)?;
    d.set_item("ransac_confidence", p.motion.ransac_confidence)?;
    d.set_item("min_points", p.motion.min_points)?;
    d.set_item("refine_iterations", p.motion.refine_iterations)?;
    d.set_item("seed", p.motion.seed)?;
    d.set_item("min_tracked3", p.min_tracked3)?;
    d.set_item("unreliable_inflation", p.unreliable_inflation)?;
    Ok(d)
}

#[allow(clippy::too_many_arguments)]
fn camera(
    py: Python<'_>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    baseline_m: f64,
    width: usize,
    height: usize,
) -> PyResult<StereoCamera> {
    StereoCamera::new(fx, fy, cx, cy, baseline_m, width, height).or_input_error(py)
}

fn estimate_to_dict<'py>(py: Python<'py>, e: &MotionEstimate) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("ok", e.ok)?;
    d.set_item("reliable", e.reliable)?;
    d.set_item("reason", e.reason.clone())?;
    d.set_item(
        "rotation",
        dmatrix_to_py(py, &DMatrix::from_fn(3, 3, |i, j| e.rotation[(i, j)])),
    )?;
    d.set_item(
        "translation",
        vector_to_py(py, e.translation.iter().copied().collect()),
    )?;
    d.set_item(
        "covariance",
        dmatrix_to_py(py, &DMatrix::from_fn(6, 6, |i, j| e.covariance[(i, j)])),
    )?;
    d.set_item("t0", e.t0)?;
    d.set_item("t1", e.t1)?;
    d.set_item("n_features", e.n_features)?;
    d.set_item("n_stereo", e.n_stereo)?;
    d.set_item("n_tracked", e.n_tracked)?;
    d.set_item("n_tracked3", e.n_tracked3)?;
    d.set_item("n_inliers", e.n_inliers)?;
    d.set_item("rms_px", e.rms_px)?;
    d.set_item("variance_factor", e.variance_factor)?;
    Ok(d)
}

fn pair<'a>(
    py: Python<'_>,
    left: &'a numpy::PyReadonlyArray2<'_, u8>,
    right: &'a numpy::PyReadonlyArray2<'_, u8>,
) -> PyResult<(GrayImage<'a>, GrayImage<'a>)> {
    let (ls, rs) = (left.shape(), right.shape());
    if ls != rs {
        return Err(input_error(
            py,
            format!(
                "right: expected the left image's shape {:?} (a rectified pair), got {:?}",
                ls, rs
            ),
        ));
    }
    let view = |a: &'a numpy::PyReadonlyArray2<'_, u8>, name: &str| -> PyResult<GrayImage<'a>> {
        let s = a
            .as_slice()
            .map_err(|_| input_error(py, format!("{name}: expected a C-contiguous image")))?;
        GrayImage::contiguous(s, a.shape()[1], a.shape()[0]).or_input_error(py)
    };
    Ok((view(left, "left")?, view(right, "right")?))
}

/// The online stereo VME (see `solero.vision.StereoVME`). Thread-safe: calls on one object from
/// several threads serialise (each pair is processed whole, against the pair processed before it).
#[pyclass(module = "solero._core", name = "StereoVME", frozen)]
pub struct PyStereoVme {
    inner: Locked<StereoVme>,
}

#[pymethods]
impl PyStereoVme {
    #[new]
    #[pyo3(signature = (fx, fy, cx, cy, baseline_m, width, height, params=None, threads=1))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        baseline_m: f64,
        width: usize,
        height: usize,
        params: Option<&Bound<'_, PyDict>>,
        threads: i64,
    ) -> PyResult<Self> {
        let cam = camera(py, fx, fy, cx, cy, baseline_m, width, height)?;
        let p = params_from(py, params)?;
        if !(1..=2).contains(&threads) {
            return Err(input_error(
                py,
                format!("threads: expected 1 or 2, got {threads}"),
            ));
        }
        let mut vme = StereoVme::new(cam, p).or_input_error(py)?;
        vme.set_threads(threads as usize);
        Ok(PyStereoVme {
            inner: Locked::new("StereoVME", vme),
        })
    }

    /// The threads each pair's stages use (1 or 2; the estimates do not depend on it).
    #[getter]
    fn threads(&self, py: Python<'_>) -> PyResult<usize> {
        self.inner.with(py, |vme| vme.threads())
    }

    /// One rectified pair at time `t` (s); returns the estimate as a dict.
    fn process<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        left: &Bound<'py, PyAny>,
        right: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let l = image_u8(left, "left")?;
        let r = image_u8(right, "right")?;
        let (li, ri) = pair(py, &l, &r)?;
        let e = self
            .inner
            .detached(py, |vme| vme.process(t, &li, &ri))?
            .or_input_error(py)?;
        estimate_to_dict(py, &e)
    }

    /// Forgets the previous frame.
    fn reset(&self, py: Python<'_>) -> PyResult<()> {
        self.inner.with(py, |vme| vme.reset())
    }
}

/// The motion stage alone: `a_from_b` from `(N, 3)` observations of the same points at a and b.
#[pyfunction]
#[pyo3(signature = (obs_a, obs_b, fx, fy, cx, cy, baseline_m, width, height, params=None))]
#[allow(clippy::too_many_arguments)]
pub fn estimate_motion<'py>(
    py: Python<'py>,
    obs_a: &Bound<'py, PyAny>,
    obs_b: &Bound<'py, PyAny>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    baseline_m: f64,
    width: usize,
    height: usize,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cam = camera(py, fx, fy, cx, cy, baseline_m, width, height)?;
    let p = params_from(py, params)?;
    let a = rows::<3>(obs_a, "obs_a")?;
    let b = rows::<3>(obs_b, "obs_b")?;
    let m = py
        .detach(|| core_estimate_motion(&a, &b, &cam, &p.motion))
        .or_input_error(py)?;
    let e = MotionEstimate::judge(
        &m,
        0.0,
        0.0,
        m.n_inliers,
        "inliers",
        p.min_tracked3,
        p.unreliable_inflation,
    );
    let d = estimate_to_dict(py, &e)?;
    d.set_item(
        "inliers",
        numpy::ndarray::Array1::from_vec(m.inliers.clone()).into_pyarray(py),
    )?;
    d.set_item("n_valid", m.n_valid)?;
    Ok(d)
}

/// Interest points of the left image and their stereo matches: `pixels (N, 2)` (u, v of the left
/// corners), `obs (N, 3)`, `points (N, 3)` (left camera frame, m), `covariances (N, 3, 3)` (m²)
/// from `pixel_sigma`, and `n_features` (corners detected, matched or not).
#[pyfunction]
#[pyo3(signature = (left, right, fx, fy, cx, cy, baseline_m, params=None))]
#[allow(clippy::too_many_arguments)]
pub fn stereo_match<'py>(
    py: Python<'py>,
    left: &Bound<'py, PyAny>,
    right: &Bound<'py, PyAny>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    baseline_m: f64,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_from(py, params)?;
    let l = image_u8(left, "left")?;
    let r = image_u8(right, "right")?;
    let (li, ri) = pair(py, &l, &r)?;
    let cam = camera(py, fx, fy, cx, cy, baseline_m, li.width(), li.height())?;
    let (n_features, found) = py.detach(|| {
        let corners = detect(&li, &p.detector);
        let m = match_corners(&Prepared::new(li), &Prepared::new(ri), &corners, &p.stereo);
        let obs: Vec<[f64; 3]> = m.iter().flatten().copied().collect();
        let points = triangulate_all(&cam, &obs, p.motion.pixel_sigma, p.stereo.min_disparity);
        let found: Vec<Found> = obs
            .iter()
            .zip(points)
            .filter_map(|(o, pc)| {
                let (x, c) = pc?;
                Some(([o[0], o[2]], *o, [x.x, x.y, x.z], c))
            })
            .collect();
        (corners.len(), found)
    });
    let d = PyDict::new(py);
    let px: Vec<[f64; 2]> = found.iter().map(|f| f.0).collect();
    let ob: Vec<[f64; 3]> = found.iter().map(|f| f.1).collect();
    let pt: Vec<[f64; 3]> = found.iter().map(|f| f.2).collect();
    let cov: Vec<Matrix3<f64>> = found.iter().map(|f| f.3).collect();
    d.set_item("pixels", rows_to_py(py, &px))?;
    d.set_item("obs", rows_to_py(py, &ob))?;
    d.set_item("points", rows_to_py(py, &pt))?;
    d.set_item("covariances", matrices_to_py(py, &cov))?;
    d.set_item("n_features", n_features)?;
    Ok(d)
}
