//! `GripperMapping`: the observation mapping from the base gripper to the mounted one.

use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLikeDyn, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::arrays::as_f64_matrix;
use super::profile::PyGripperProfile;
use crate::mapping::{
    GripperMapping, ACTION_DIM, PROPRIO_DIM, PROPRIO_WIDTH_COLUMN, PROPRIO_YAW_COLUMN,
};

/// The gripper mapping from `base` (G0) to `mounted`: paper eq. 5 (`z' = z + height_offset_m`,
/// `g' = width_scale * g`) and, for a hand whose profile states a bent mount, the mount's whole
/// transform in SE(3) (`mount_in_se3=False`: eq. 5 alone, the mount ablation's mapping).
#[pyclass(name = "GripperMapping", module = "gadp_stack.core", frozen)]
pub struct PyGripperMapping {
    inner: GripperMapping,
}

impl PyGripperMapping {
    fn rows<'py>(
        &self,
        py: Python<'py>,
        proprio: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        inverse: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut rows = as_f64_matrix("proprio", &proprio, PROPRIO_DIM)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let n = rows.len() / PROPRIO_DIM;
        let done = if inverse {
            self.inner.unmap_proprio_rows(&mut rows)
        } else {
            self.inner.map_proprio_rows(&mut rows)
        };
        done.expect("shape checked above");
        rows.into_pyarray(py).reshape([n, PROPRIO_DIM])
    }
}

#[pymethods]
impl PyGripperMapping {
    #[new]
    #[pyo3(signature = (base, mounted, mount_in_se3 = true))]
    fn new(base: &PyGripperProfile, mounted: &PyGripperProfile, mount_in_se3: bool) -> Self {
        let inner = if mount_in_se3 {
            GripperMapping::new(&base.inner, &mounted.inner)
        } else {
            GripperMapping::translational(&base.inner, &mounted.inner)
        };
        Self { inner }
    }
    /// Whether the mapping carries a mount's rotation and offset (a bent mount, in SE(3)).
    #[getter]
    fn maps_mount(&self) -> bool {
        self.inner.mount.is_some()
    }
    /// `dh = tcp_length(base) - tcp_length(mounted)`, metres.
    #[getter]
    fn height_offset_m(&self) -> f64 {
        self.inner.height_offset_m
    }
    /// `alpha = max_width(base) / max_width(mounted)`.
    #[getter]
    fn width_scale(&self) -> f64 {
        self.inner.width_scale
    }
    fn map_height(&self, z: f64) -> f64 {
        self.inner.map_height(z)
    }
    fn unmap_height(&self, z: f64) -> f64 {
        self.inner.unmap_height(z)
    }
    fn map_width(&self, g: f64) -> f64 {
        self.inner.map_width(g)
    }
    fn unmap_width(&self, g: f64) -> f64 {
        self.inner.unmap_width(g)
    }
    /// Maps proprio rows `(N, 7)` = `(x, y, z, roll, pitch, yaw, width)`; returns a new array.
    fn map_proprio<'py>(
        &self,
        py: Python<'py>,
        proprio: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.rows(py, proprio, false)
    }
    /// Inverse of `map_proprio`.
    fn unmap_proprio<'py>(
        &self,
        py: Python<'py>,
        proprio: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.rows(py, proprio, true)
    }
    fn __repr__(&self) -> String {
        format!(
            "GripperMapping(height_offset_m={}, width_scale={}, maps_mount={})",
            self.inner.height_offset_m,
            self.inner.width_scale,
            self.inner.mount.is_some()
        )
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGripperMapping>()?;
    m.add("PROPRIO_WIDTH_COLUMN", PROPRIO_WIDTH_COLUMN)?;
    m.add("PROPRIO_YAW_COLUMN", PROPRIO_YAW_COLUMN)?;
    m.add("ACTION_DIM", ACTION_DIM)?;
    Ok(())
}
