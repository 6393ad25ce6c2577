//! Conversions between numpy arrays and the core's row-major slices and vectors.

use nalgebra::Vector3;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray2, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use super::errors::PyProjectionError;

/// The rows of an `(N, cols)` array, flattened; a wrong shape raises `ProjectionError`.
pub(super) fn as_f64_matrix(
    what: &str,
    a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    cols: usize,
) -> PyResult<Vec<f64>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != cols {
        return Err(PyProjectionError::new_err(format!(
            "`{what}` must have shape (N, {cols}), got {shape:?}"
        )));
    }
    Ok(a.as_array().iter().copied().collect())
}

pub(super) fn as_vec3(
    what: &str,
    a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
) -> PyResult<Vector3<f64>> {
    let shape = a.shape();
    if shape != [3] {
        return Err(PyProjectionError::new_err(format!(
            "`{what}` must have shape (3,), got {shape:?}"
        )));
    }
    let v = a.as_array();
    Ok(Vector3::new(v[[0]], v[[1]], v[[2]]))
}

pub(super) fn rows_to_array<'py>(
    py: Python<'py>,
    rows: &[Vector3<f64>],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flat_map(|r| [r.x, r.y, r.z]).collect();
    flat.into_pyarray(py).reshape([rows.len(), 3])
}
