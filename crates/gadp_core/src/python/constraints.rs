//! `SafetyConstraints`: the constraint set a projection keeps the fingertips inside.

use pyo3::prelude::*;

use super::cell::PyCellProfile;
use super::errors::{projection_err, PyProjectionError};
use crate::constraints::{HalfSpace, KeepOutBox, SafetyConstraints};
use crate::limits::{controller_gripper_channel_range, EPS_SAFE_DEFAULT_M};

/// A safety constraint set; validated at construction (raises `ProjectionError`).
#[pyclass(name = "SafetyConstraints", module = "gadp_stack.core", frozen)]
#[derive(Clone)]
pub struct PySafetyConstraints {
    pub(super) inner: SafetyConstraints,
}

/// Three coordinates as a Python tuple.
type Triple = (f64, f64, f64);

fn triple(v: [f64; 3]) -> Triple {
    (v[0], v[1], v[2])
}

fn step_bound(obj: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    if let Ok(v) = obj.extract::<f64>() {
        return Ok([v; 3]);
    }
    obj.extract::<[f64; 3]>()
        .map_err(|_| PyProjectionError::new_err("`max_step_m` must be a number or three numbers"))
}

#[pymethods]
impl PySafetyConstraints {
    #[new]
    #[pyo3(signature = (
        table_z = 0.0, eps_safe = EPS_SAFE_DEFAULT_M, workspace_min = None,
        workspace_max = None, max_step_m = None, keepout_boxes = Vec::new(), planes = Vec::new(),
        tracking_margin_m = 0.0
    ))]
    #[allow(clippy::too_many_arguments)] // the constraint set's fields, as Python keywords
    fn new(
        table_z: f64,
        eps_safe: f64,
        workspace_min: Option<[f64; 3]>,
        workspace_max: Option<[f64; 3]>,
        max_step_m: Option<Bound<'_, PyAny>>,
        keepout_boxes: Vec<([f64; 3], [f64; 3])>,
        planes: Vec<([f64; 3], f64)>,
        tracking_margin_m: f64,
    ) -> PyResult<Self> {
        let inner = SafetyConstraints {
            table_z,
            eps_safe,
            tracking_margin_m,
            workspace_min,
            workspace_max,
            max_step_m: max_step_m.map(|o| step_bound(&o)).transpose()?,
            keepout_boxes: keepout_boxes
                .into_iter()
                .map(|(min, max)| KeepOutBox { min, max })
                .collect(),
            planes: planes
                .into_iter()
                .map(|(normal, offset)| HalfSpace { normal, offset })
                .collect(),
        };
        inner.validate().map_err(projection_err)?;
        Ok(Self { inner })
    }

    /// The set `cell`'s arm executes as certified: the table, `eps_safe` and `keepout_boxes`
    /// (`(min, max)` corners) with the controller's target box and step bound for that arm.
    #[staticmethod]
    #[pyo3(signature = (cell, table_z, eps_safe, keepout_boxes = Vec::new()))]
    fn for_arm(
        cell: &PyCellProfile,
        table_z: f64,
        eps_safe: f64,
        keepout_boxes: Vec<([f64; 3], [f64; 3])>,
    ) -> PyResult<Self> {
        let boxes = keepout_boxes
            .into_iter()
            .map(|(min, max)| KeepOutBox { min, max })
            .collect();
        let limits = &cell.inner.arm.limits;
        let inner =
            SafetyConstraints::for_arm(limits, table_z, eps_safe, boxes).map_err(projection_err)?;
        Ok(Self { inner })
    }

    /// Parses a constraint set from JSON (the launch profiles' `constraints` block).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let inner: SafetyConstraints = serde_json::from_str(text)
            .map_err(|e| PyProjectionError::new_err(format!("constraints: {e}")))?;
        inner.validate().map_err(projection_err)?;
        Ok(Self { inner })
    }

    #[getter]
    fn table_z(&self) -> f64 {
        self.inner.table_z
    }
    #[getter]
    fn eps_safe(&self) -> f64 {
        self.inner.eps_safe
    }
    #[getter]
    fn tracking_margin_m(&self) -> f64 {
        self.inner.tracking_margin_m
    }
    /// The clearance the projection keeps the commanded fingertip path at: eps_safe plus the
    /// tracking margin (m).
    #[getter]
    fn clearance_m(&self) -> f64 {
        self.inner.clearance_m()
    }
    #[getter]
    fn workspace_min(&self) -> Option<Triple> {
        self.inner.workspace_min.map(triple)
    }
    #[getter]
    fn workspace_max(&self) -> Option<Triple> {
        self.inner.workspace_max.map(triple)
    }
    #[getter]
    fn max_step_m(&self) -> Option<Triple> {
        self.inner.max_step_m.map(triple)
    }
    #[getter]
    fn keepout_boxes(&self) -> Vec<(Triple, Triple)> {
        self.inner
            .keepout_boxes
            .iter()
            .map(|b| (triple(b.min), triple(b.max)))
            .collect()
    }
    #[getter]
    fn planes(&self) -> Vec<(Triple, f64)> {
        self.inner
            .planes
            .iter()
            .map(|p| (triple(p.normal), p.offset))
            .collect()
    }
    fn to_json(&self) -> String {
        serde_json::to_string(&self.inner).expect("constraints always serialise")
    }
    fn __repr__(&self) -> String {
        format!("SafetyConstraints({})", self.to_json())
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySafetyConstraints>()?;
    m.add("EPS_SAFE_DEFAULT_M", EPS_SAFE_DEFAULT_M)?;
    // The gripper channels' bounds hold for every cell (the policy's trained range, with margin).
    let (low, high) = controller_gripper_channel_range();
    m.add("CONTROLLER_GRIPPER_CHANNEL_MIN", low)?;
    m.add("CONTROLLER_GRIPPER_CHANNEL_MAX", high)?;
    Ok(())
}
