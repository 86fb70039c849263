//! The state of a stateful class, shared between Python threads.
//!
//! Every class with state (`StereoVME`, `TorqueOptimizer`, `RoverFilter`, `InformationFilter`,
//! `Odometry`) is a `#[pyclass(frozen)]` whose state lives in a [`Locked`]: a `std::sync::Mutex`.
//! Calls on one object from several threads therefore serialise: each runs whole on the state the
//! previous one left, in the order the threads take the lock. (A `#[pyclass]` method taking
//! `&mut self` that releases the GIL made pyo3 refuse the second caller with "Already borrowed".)
//!
//! No deadlock with the GIL: the lock is taken through pyo3's `lock_py_attached`, which waits for
//! it with the GIL released, so the holder can always re-attach; and no Python code runs while the
//! lock is held (arguments are converted before, results after), so a call cannot re-enter its
//! own object.

use crate::errors::poisoned_error;
use pyo3::prelude::*;
use pyo3::sync::MutexExt;
use std::sync::{Mutex, MutexGuard};

/// A class's state behind a mutex; `class` names it in errors.
pub struct Locked<T> {
    class: &'static str,
    state: Mutex<T>,
}

impl<T: Send> Locked<T> {
    pub fn new(class: &'static str, state: T) -> Self {
        Locked {
            class,
            state: Mutex::new(state),
        }
    }

    /// The state, locked (waiting with the GIL released); a lock poisoned by a panic in an earlier
    /// call is an error, since the state it left is unknown.
    fn lock(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, T>> {
        self.state
            .lock_py_attached(py)
            .map_err(|_| poisoned_error(py, self.class))
    }

    /// `f` on the state, locked, with the GIL held: for short calls. `f` must not call Python.
    pub fn with<R>(&self, py: Python<'_>, f: impl FnOnce(&mut T) -> R) -> PyResult<R> {
        let mut state = self.lock(py)?;
        Ok(f(&mut state))
    }

    /// `f` on the state, locked, with the GIL released: for long computations, during which other
    /// threads run Python (and wait for this object's lock without the GIL).
    pub fn detached<R: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut T) -> R + Send,
    ) -> PyResult<R> {
        let mut guard = self.lock(py)?;
        let state = &mut *guard;
        Ok(py.detach(move || f(state)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lock_poisoned_by_a_panic_is_an_error_naming_the_class() {
        let locked = std::sync::Arc::new(Locked::new("Thing", 1));
        let other = locked.clone();
        let joined = std::thread::spawn(move || {
            let _guard = other.state.lock().unwrap();
            panic!("a bug while the state is held");
        })
        .join();
        assert!(joined.is_err());
        Python::initialize();
        Python::attach(|py| {
            let err = locked.with(py, |v| *v).unwrap_err();
            assert!(err.is_instance_of::<pyo3::exceptions::PyRuntimeError>(py));
            let message = err.value(py).to_string();
            assert!(message.contains("Thing"), "{message}");
            assert!(message.contains("create a new"), "{message}");
        });
    }

    #[test]
    fn calls_from_several_threads_serialise() {
        Python::initialize();
        let locked = Locked::new("Counter", 0u64);
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    for _ in 0..200 {
                        Python::attach(|py| {
                            locked
                                .detached(py, |n| {
                                    let seen = *n;
                                    std::thread::yield_now();
                                    *n = seen + 1;
                                })
                                .unwrap();
                        });
                    }
                });
            }
        });
        Python::attach(|py| assert_eq!(locked.with(py, |n| *n).unwrap(), 800));
    }
}
