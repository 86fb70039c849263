//! The numpy boundary: every array that enters solero's Rust core passes through here.
//!
//! Arrays are treated as untrusted: type, dtype, number of dimensions, shape and finiteness are
//! checked, and every failure names the argument and what was expected. Inputs are read through
//! read-only views (any strides are accepted, nothing is copied twice); outputs are new C-contiguous
//! arrays owned by Python.

use crate::errors::input_error;
use nalgebra::{Isometry3, Matrix3, Translation3, Vector3};
use numpy::ndarray::{Array1, Array2, Array3, ArrayView1, ArrayView2, ArrayView3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use solero_core::geometry::quat_from_wxyz;
use solero_core::Pose;

fn describe(obj: &Bound<'_, PyAny>) -> String {
    match obj.cast::<PyUntypedArray>() {
        Ok(a) => format!("a {} array of shape {:?}", a.dtype(), a.shape()),
        Err(_) => format!(
            "an object of type {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into())
        ),
    }
}

fn shape_text(shape: &[Option<usize>]) -> String {
    let parts: Vec<String> = shape
        .iter()
        .enumerate()
        .map(|(i, d)| match d {
            Some(n) => n.to_string(),
            None => ["N", "M", "K"][i.min(2)].to_string(),
        })
        .collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

fn expect_shape(
    actual: &[usize],
    expected: &[Option<usize>],
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let ok = actual.len() == expected.len()
        && actual
            .iter()
            .zip(expected)
            .all(|(a, e)| e.is_none_or(|e| *a == e));
    if ok {
        Ok(())
    } else {
        Err(input_error(
            obj.py(),
            format!(
                "{name}: expected a float64 array of shape {}, got {}",
                shape_text(expected),
                describe(obj)
            ),
        ))
    }
}

fn check_finite<'a>(
    values: impl IntoIterator<Item = &'a f64>,
    name: &str,
    py: Python<'_>,
) -> PyResult<()> {
    if values.into_iter().any(|v| !v.is_finite()) {
        return Err(input_error(
            py,
            format!("{name}: expected finite values, found NaN or infinity"),
        ));
    }
    Ok(())
}

/// A 1-D float64 array of any length, finite.
pub fn vector<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let arr = obj.cast::<PyArray1<f64>>().map_err(|_| {
        input_error(
            obj.py(),
            format!(
                "{name}: expected a float64 array of shape (N,), got {}",
                describe(obj)
            ),
        )
    })?;
    let ro = arr.readonly();
    let view: ArrayView1<f64> = ro.as_array();
    check_finite(view.iter(), name, obj.py())?;
    Ok(view.to_vec())
}

/// A 2-D float64 array `(N, cols)`, finite, checked and left in place: the caller reads it
/// through `.as_array()` (a long log's readings are not copied into a vector first).
pub fn rows_in_place<'py, const C: usize>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<numpy::PyReadonlyArray2<'py, f64>> {
    let arr = obj.cast::<PyArray2<f64>>().map_err(|_| {
        input_error(
            obj.py(),
            format!(
                "{name}: expected a float64 array of shape (N, {C}), got {}",
                describe(obj)
            ),
        )
    })?;
    let ro = arr.readonly();
    {
        let view: ArrayView2<f64> = ro.as_array();
        expect_shape(view.shape(), &[None, Some(C)], name, obj)?;
        check_finite(view.iter(), name, obj.py())?;
    }
    Ok(ro)
}

/// A 2-D float64 array `(N, cols)`, finite, as rows.
pub fn rows<'py, const C: usize>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<[f64; C]>> {
    let ro = rows_in_place::<C>(obj, name)?;
    Ok(ro
        .as_array()
        .rows()
        .into_iter()
        .map(|r| {
            let mut out = [0.0; C];
            for (o, v) in out.iter_mut().zip(r.iter()) {
                *o = *v;
            }
            out
        })
        .collect())
}

/// An `(N, 3)` array of points.
pub fn points<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Vector3<f64>>> {
    Ok(rows::<3>(obj, name)?
        .into_iter()
        .map(Vector3::from)
        .collect())
}

/// An `(N, 7)` array of poses `x y z qw qx qy qz`; quaternions are normalised, zero ones refused.
pub fn poses<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Pose>> {
    rows::<7>(obj, name)?
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            let q = quat_from_wxyz([r[3], r[4], r[5], r[6]], &format!("{name}[{i}] quaternion"))
                .map_err(|e| input_error(obj.py(), e.to_string()))?;
            Ok(Isometry3::from_parts(
                Translation3::new(r[0], r[1], r[2]),
                q,
            ))
        })
        .collect()
}

/// An `(N, 3, 3)` array of matrices.
pub fn matrices<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Matrix3<f64>>> {
    let arr = obj.cast::<PyArray3<f64>>().map_err(|_| {
        input_error(
            obj.py(),
            format!(
                "{name}: expected a float64 array of shape (N, 3, 3), got {}",
                describe(obj)
            ),
        )
    })?;
    let ro = arr.readonly();
    let view: ArrayView3<f64> = ro.as_array();
    expect_shape(view.shape(), &[None, Some(3), Some(3)], name, obj)?;
    check_finite(view.iter(), name, obj.py())?;
    Ok(view
        .outer_iter()
        .map(|m| Matrix3::from_fn(|r, c| m[[r, c]]))
        .collect())
}

/// Poses as a new `(N, 7)` array.
pub fn poses_to_py<'py>(py: Python<'py>, poses: &[Pose]) -> Bound<'py, PyArray2<f64>> {
    let mut a = Array2::<f64>::zeros((poses.len(), 7));
    for (mut row, p) in a.rows_mut().into_iter().zip(poses) {
        for (o, v) in row.iter_mut().zip(solero_core::geometry::pose_to_row(p)) {
            *o = v;
        }
    }
    a.into_pyarray(py)
}

/// Rows as a new `(N, C)` array.
pub fn rows_to_py<'py, const C: usize>(
    py: Python<'py>,
    rows: &[[f64; C]],
) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    // The shape always matches the data: N rows of C values.
    Array2::from_shape_vec((rows.len(), C), flat)
        .unwrap_or_else(|_| Array2::zeros((0, C)))
        .into_pyarray(py)
}

/// Matrices as a new `(N, 3, 3)` array.
pub fn matrices_to_py<'py>(py: Python<'py>, ms: &[Matrix3<f64>]) -> Bound<'py, PyArray3<f64>> {
    let mut a = Array3::<f64>::zeros((ms.len(), 3, 3));
    for (k, m) in ms.iter().enumerate() {
        for r in 0..3 {
            for c in 0..3 {
                a[[k, r, c]] = m[(r, c)];
            }
        }
    }
    a.into_pyarray(py)
}

/// A vector as a new `(N,)` array.
pub fn vector_to_py<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

/// A 2-D float64 array of the given shape (None: any), finite, as a dynamic matrix.
pub fn dmatrix(
    obj: &Bound<'_, PyAny>,
    name: &str,
    rows_: Option<usize>,
    cols: Option<usize>,
) -> PyResult<nalgebra::DMatrix<f64>> {
    let arr = obj.cast::<PyArray2<f64>>().map_err(|_| {
        input_error(
            obj.py(),
            format!(
                "{name}: expected a float64 array of shape {}, got {}",
                shape_text(&[rows_, cols]),
                describe(obj)
            ),
        )
    })?;
    let ro = arr.readonly();
    let view: ArrayView2<f64> = ro.as_array();
    expect_shape(view.shape(), &[rows_, cols], name, obj)?;
    check_finite(view.iter(), name, obj.py())?;
    let (r, c) = (view.shape()[0], view.shape()[1]);
    Ok(nalgebra::DMatrix::from_fn(r, c, |i, j| view[[i, j]]))
}

/// A 1-D float64 array of the given length (None: any), finite, as a dynamic vector.
pub fn dvector(
    obj: &Bound<'_, PyAny>,
    name: &str,
    len: Option<usize>,
) -> PyResult<nalgebra::DVector<f64>> {
    let v = vector(obj, name)?;
    if let Some(n) = len {
        if v.len() != n {
            return Err(input_error(
                obj.py(),
                format!(
                    "{name}: expected a float64 array of shape ({n},), got length {}",
                    v.len()
                ),
            ));
        }
    }
    Ok(nalgebra::DVector::from_vec(v))
}

/// A dynamic matrix as a new 2-D array.
pub fn dmatrix_to_py<'py>(
    py: Python<'py>,
    m: &nalgebra::DMatrix<f64>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A 2-D uint8 image `(H, W)`, C-contiguous, borrowed read-only (not copied).
pub fn image_u8<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<numpy::PyReadonlyArray2<'py, u8>> {
    let arr = obj.cast::<numpy::PyArray2<u8>>().map_err(|_| {
        input_error(
            obj.py(),
            format!(
                "{name}: expected a uint8 grey image of shape (H, W), got {}",
                describe(obj)
            ),
        )
    })?;
    let ro = arr.readonly();
    if ro.as_slice().is_err() {
        return Err(input_error(
            obj.py(),
            format!("{name}: expected a C-contiguous image (use numpy.ascontiguousarray)"),
        ));
    }
    Ok(ro)
}
