//! Bindings of `solero_core::traction`: the quasi-static model and the torque optimiser.

use crate::arrays::{dmatrix_to_py, vector_to_py};
use crate::errors::{input_error, IntoPyResult};
use crate::locked::Locked;
use crate::rover::PyRoverGeometry;
use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use solero_core::rover::N_WHEELS;
use solero_core::traction::{
    OptimiserSettings, PartMasses, TorqueOptimiser, TractionState, Variant,
};

fn fixed<const N: usize>(v: Vec<f64>, name: &str, py: Python<'_>) -> PyResult<[f64; N]> {
    let n = v.len();
    let out: [f64; N] = v
        .try_into()
        .map_err(|_| input_error(py, format!("{name}: expected {N} values, got {n}")))?;
    if out.iter().any(|x| !x.is_finite()) {
        return Err(input_error(
            py,
            format!("{name}: expected finite values, got {out:?}"),
        ));
    }
    Ok(out)
}

#[allow(clippy::too_many_arguments)]
fn state(
    py: Python<'_>,
    bogie: Vec<f64>,
    fork: f64,
    steering: Vec<f64>,
    roll: f64,
    pitch: f64,
    contact_angle: Vec<f64>,
    in_contact: Option<Vec<bool>>,
    fork_spring_torque_nm: f64,
) -> PyResult<TractionState> {
    let in_contact = match in_contact {
        None => [true; N_WHEELS],
        Some(v) => {
            let n = v.len();
            v.try_into()
                .map_err(|_| input_error(py, format!("in_contact: expected 6 booleans, got {n}")))?
        }
    };
    for (name, v) in [
        ("fork", fork),
        ("roll", roll),
        ("pitch", pitch),
        ("fork_spring_torque_nm", fork_spring_torque_nm),
    ] {
        if !v.is_finite() {
            return Err(input_error(
                py,
                format!(
                    "{name}: expected a finite number, got {}",
                    solero_core::show_number(v)
                ),
            ));
        }
    }
    let s = TractionState {
        bogie: fixed::<2>(bogie, "bogie", py)?,
        fork,
        steering: fixed::<2>(steering, "steering", py)?,
        roll,
        pitch,
        contact_angle: fixed::<N_WHEELS>(contact_angle, "contact_angle", py)?,
        in_contact,
        fork_spring_torque_nm,
    };
    s.validate().or_input_error(py)?;
    Ok(s)
}

/// The slip-minimising torque optimiser of the paper's Sect. 4 (Eq. 1-2), warm-started between
/// calls. Thread-safe: calls on one object from several threads serialise (each solve warm-starts
/// from the solve before it, whichever thread made it).
#[pyclass(module = "solero._core", name = "TorqueOptimizer", frozen)]
pub struct PyTorqueOptimizer {
    inner: Locked<TorqueOptimiser>,
}

#[pymethods]
impl PyTorqueOptimizer {
    #[new]
    #[pyo3(signature = (geometry, *, total_kg=None, centre_of_mass=None, carrier_kg=0.0, fork_kg=0.0,
        variant="paper", max_lp_solves=30, tolerance=1e-8, normal_cap=5.0, warm_start=true, refine=true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        geometry: &PyRoverGeometry,
        total_kg: Option<f64>,
        centre_of_mass: Option<Vec<f64>>,
        carrier_kg: f64,
        fork_kg: f64,
        variant: &str,
        max_lp_solves: usize,
        tolerance: f64,
        normal_cap: f64,
        warm_start: bool,
        refine: bool,
    ) -> PyResult<Self> {
        let g = geometry.inner.clone();
        let com = match centre_of_mass {
            None => g.centre_of_mass,
            Some(v) => {
                let c = fixed::<3>(v, "centre_of_mass", py)?;
                Vector3::new(c[0], c[1], c[2])
            }
        };
        let masses = PartMasses {
            total_kg: total_kg.unwrap_or(g.mass_kg),
            centre_of_mass: com,
            carrier_kg,
            fork_kg,
        };
        let settings = OptimiserSettings {
            variant: Variant::parse(variant).or_input_error(py)?,
            max_lp_solves,
            tolerance,
            normal_cap,
            warm_start,
            refine,
        };
        Ok(PyTorqueOptimizer {
            inner: Locked::new(
                "TorqueOptimizer",
                TorqueOptimiser::new(g, masses, settings).or_input_error(py)?,
            ),
        })
    }

    /// The model matrix `M (15, n)` and right-hand side `R (15,)` at a state.
    #[pyo3(signature = (*, bogie, fork, steering, roll, pitch, contact_angle, in_contact=None, fork_spring_torque_nm=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn model<'py>(
        &self,
        py: Python<'py>,
        bogie: Vec<f64>,
        fork: f64,
        steering: Vec<f64>,
        roll: f64,
        pitch: f64,
        contact_angle: Vec<f64>,
        in_contact: Option<Vec<bool>>,
        fork_spring_torque_nm: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = state(
            py,
            bogie,
            fork,
            steering,
            roll,
            pitch,
            contact_angle,
            in_contact,
            fork_spring_torque_nm,
        )?;
        let m = self.inner.with(py, |o| o.model(&s))?.or_input_error(py)?;
        let d = PyDict::new(py);
        d.set_item("M", dmatrix_to_py(py, &m.m))?;
        d.set_item("R", vector_to_py(py, m.r.iter().copied().collect()))?;
        let rows = |f: &dyn Fn(&solero_core::traction::model::WheelFrame) -> Vector3<f64>| {
            let r: Vec<[f64; 3]> = m
                .frames
                .iter()
                .map(|w| {
                    let v = f(w);
                    [v.x, v.y, v.z]
                })
                .collect();
            crate::arrays::rows_to_py(py, &r)
        };
        d.set_item("wheel_centre", rows(&|w| w.centre))?;
        d.set_item("contact_point", rows(&|w| w.contact))?;
        d.set_item("tangent", rows(&|w| w.tangent))?;
        d.set_item("normal", rows(&|w| w.normal))?;
        d.set_item("axle", rows(&|w| w.axle))?;
        d.set_item("weight_n", m.weight_n)?;
        Ok(d)
    }

    /// Solves Eq. 2 at a state; returns a dict (see `solero.traction.optimise_torques`).
    #[pyo3(signature = (*, bogie, fork, steering, roll, pitch, contact_angle, in_contact=None, fork_spring_torque_nm=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn solve<'py>(
        &self,
        py: Python<'py>,
        bogie: Vec<f64>,
        fork: f64,
        steering: Vec<f64>,
        roll: f64,
        pitch: f64,
        contact_angle: Vec<f64>,
        in_contact: Option<Vec<bool>>,
        fork_spring_torque_nm: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = state(
            py,
            bogie,
            fork,
            steering,
            roll,
            pitch,
            contact_angle,
            in_contact,
            fork_spring_torque_nm,
        )?;
        let sol = self
            .inner
            .detached(py, |o| o.solve(&s))?
            .or_input_error(py)?;
        let d = PyDict::new(py);
        d.set_item("torques", vector_to_py(py, sol.torques.to_vec()))?;
        d.set_item("traction", vector_to_py(py, sol.traction.to_vec()))?;
        d.set_item("normal", vector_to_py(py, sol.normal.to_vec()))?;
        d.set_item("lateral", vector_to_py(py, sol.lateral.to_vec()))?;
        d.set_item("unknowns", vector_to_py(py, sol.unknowns.clone()))?;
        d.set_item("ratio", sol.ratio)?;
        d.set_item("ok", sol.ok())?;
        d.set_item("flag", sol.status.name())?;
        d.set_item("reason", sol.reason.clone())?;
        d.set_item("lp_solves", sol.lp_solves)?;
        d.set_item("solve_time_s", sol.solve_time_s)?;
        Ok(d)
    }

    /// Forgets the warm start.
    fn reset(&self, py: Python<'_>) -> PyResult<()> {
        self.inner.with(py, |o| o.reset())
    }

    /// `"paper"` or `"full3d"`.
    #[getter]
    fn variant(&self, py: Python<'_>) -> PyResult<&'static str> {
        self.inner.with(py, |o| o.settings().variant.name())
    }
}
