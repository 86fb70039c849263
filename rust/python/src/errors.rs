//! The one place where core errors become Python exceptions.
//!
//! The hierarchy lives in `solero.errors` (so that it can be imported, documented and caught without
//! the extension): `SoleroError` is the base; `InputError` subclasses `ValueError`. Rust code only
//! ever raises these through the functions below, so no panic and no bare `Exception` reaches Python.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

static INPUT_ERROR: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
static NUMERICAL_ERROR: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// An instance of `solero.errors.<name>`, or `fallback(message)` should the Python package be
/// unavailable (the extension imported on its own).
fn solero_error(
    py: Python<'_>,
    cell: &PyOnceLock<Py<PyAny>>,
    name: &str,
    message: String,
    fallback: fn(String) -> PyErr,
) -> PyErr {
    let class = cell.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
        Ok(py.import("solero.errors")?.getattr(name)?.unbind())
    });
    match class {
        Ok(class) => match class.bind(py).call1((message.clone(),)) {
            Ok(instance) => PyErr::from_value(instance),
            Err(_) => fallback(message),
        },
        Err(_) => fallback(message),
    }
}

/// `solero.errors.InputError(message)` (a `ValueError`).
pub fn input_error(py: Python<'_>, message: String) -> PyErr {
    solero_error(
        py,
        &INPUT_ERROR,
        "InputError",
        message,
        PyValueError::new_err,
    )
}

/// `solero.errors.NumericalError(message)` (a `RuntimeError`): an estimator's own arithmetic broke
/// down (a diverged filter), which no change of the arguments' types would fix.
pub fn numerical_error(py: Python<'_>, message: String) -> PyErr {
    solero_error(
        py,
        &NUMERICAL_ERROR,
        "NumericalError",
        message,
        PyRuntimeError::new_err,
    )
}

/// `RuntimeError`: an object whose lock a panic in an earlier call poisoned (a bug; its state is
/// unknown, so it is refused rather than used).
pub fn poisoned_error(_py: Python<'_>, class: &str) -> PyErr {
    PyRuntimeError::new_err(format!(
        "{class}: an earlier call on this object failed inside solero (a panic) and left its state \
         unknown; create a new {class}"
    ))
}

/// Maps any core error onto `InputError`: every failure of the evaluation and geometry code is about
/// the data it was given.
pub trait IntoPyResult<T> {
    fn or_input_error(self, py: Python<'_>) -> PyResult<T>;
}

impl<T, E: std::fmt::Display> IntoPyResult<T> for Result<T, E> {
    fn or_input_error(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| input_error(py, e.to_string()))
    }
}
