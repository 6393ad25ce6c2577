//! `CellProfile`, the limits the controller derives from its arm, and the cell format's schema.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::constraints::PySafetyConstraints;
use super::errors::{cell_err, projection_err};
use crate::cell::CellProfile;
use crate::limits::{
    controller_gripper_channel_range, CELL_CHECK_ANGLE_TOLERANCE_RAD, CELL_CHECK_TOLERANCE_M,
};

/// Three coordinates as a Python tuple.
type Triple = (f64, f64, f64);

fn triple(v: [f64; 3]) -> Triple {
    (v[0], v[1], v[2])
}

/// A validated cell profile (see `configs/schema/cell-profile.schema.json`). `to_json` gives
/// every field; the emulator reads its geometry from there.
#[pyclass(name = "CellProfile", module = "gadp_stack.core", frozen)]
#[derive(Clone)]
pub struct PyCellProfile {
    pub(super) inner: CellProfile,
    /// The content id, computed once: equality and hashing read it on the emulator's hot paths.
    id: String,
}

impl PyCellProfile {
    fn new(inner: CellProfile) -> Self {
        let id = inner.id();
        Self { inner, id }
    }
}

#[pymethods]
impl PyCellProfile {
    /// Reads and validates a cell file; raises `CellError` naming file, field and value.
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        CellProfile::load(&path)
            .map(Self::new)
            .map_err(|e| cell_err(py, e))
    }

    /// Parses and validates cell YAML (JSON is YAML too); `source` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_yaml(py: Python<'_>, text: &str, source: &str) -> PyResult<Self> {
        CellProfile::from_yaml_str(text, source)
            .map(Self::new)
            .map_err(|e| cell_err(py, e))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    /// Content id `name@hash`.
    #[getter]
    fn id(&self) -> String {
        self.id.clone()
    }
    /// The whole cell as JSON (every field, defaults filled in).
    fn to_json(&self) -> String {
        serde_json::to_string(&self.inner).expect("a validated cell always serialises")
    }
    /// The boxes the fingertips stay out of, `(min, max)` corners: the bin's walls and floor,
    /// then the safety set's own.
    fn keepout_boxes(&self) -> Vec<(Triple, Triple)> {
        let boxes = self.inner.keepout_boxes();
        boxes
            .iter()
            .map(|b| (triple(b.min), triple(b.max)))
            .collect()
    }
    /// The bin's walls and floor, `(min, max)` corners.
    fn bin_keepout_boxes(&self) -> Vec<(Triple, Triple)> {
        let boxes = self.inner.bin.keepout_boxes();
        boxes
            .iter()
            .map(|b| (triple(b.min), triple(b.max)))
            .collect()
    }
    /// The constraint set this cell's arm executes as certified, the table's top at `table_z`.
    #[pyo3(signature = (table_z = 0.0))]
    fn safety_constraints(&self, table_z: f64) -> PyResult<PySafetyConstraints> {
        let inner = self
            .inner
            .safety_constraints(table_z)
            .map_err(projection_err)?;
        Ok(PySafetyConstraints { inner })
    }
    /// The controller's final bounds for this cell's arm, inside the arm's own clamps.
    fn controller_limits(&self) -> PyControllerLimits {
        let l = &self.inner.arm.limits;
        let (min, max) = l.controller_workspace_m();
        let (low, high) = controller_gripper_channel_range();
        PyControllerLimits {
            step_m: l.controller_step_m(),
            rotation_step_rad: l.controller_rotation_step_rad(),
            workspace_min_m: triple(min),
            workspace_max_m: triple(max),
            gripper_channel_min: low,
            gripper_channel_max: high,
        }
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let rebuild = py.get_type::<Self>().getattr("from_yaml")?;
        let args = PyTuple::new(py, [slf.get().to_json(), "<pickled cell>".to_string()])?;
        Ok((rebuild, args))
    }
    /// Equal by content id, as the hash: the canonical JSON (so 0.0 and -0.0 differ in both).
    fn __eq__(&self, other: &Self) -> bool {
        self.id == other.id
    }
    /// Equal cells have equal content ids.
    fn __hash__(&self) -> u64 {
        crate::profile::content_hash_u64(&self.id)
    }
    fn __repr__(&self) -> String {
        format!("CellProfile(name={:?}, id={:?})", self.inner.name, self.id)
    }
}

/// The controller's final bounds on every command, for one cell's arm.
#[pyclass(name = "ControllerLimits", module = "gadp_stack.core", frozen, get_all)]
#[derive(Clone)]
pub struct PyControllerLimits {
    /// Largest translation one action may command per axis, in metres.
    step_m: f64,
    /// Largest turn one action may command per rotation channel, in radians.
    rotation_step_rad: f64,
    /// Lower corner of the box the commanded TCP target stays in, in metres.
    workspace_min_m: Triple,
    /// Upper corner of that box, in metres.
    workspace_max_m: Triple,
    /// Lowest value of a gripper channel (the trained range, with margin).
    gripper_channel_min: f64,
    /// Highest value of a gripper channel.
    gripper_channel_max: f64,
}

/// The JSON schema of the cell profile format.
#[pyfunction]
fn cell_json_schema() -> String {
    crate::cell::cell_json_schema()
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCellProfile>()?;
    m.add_class::<PyControllerLimits>()?;
    m.add_function(wrap_pyfunction!(cell_json_schema, m)?)?;
    m.add("CELL_CHECK_TOLERANCE_M", CELL_CHECK_TOLERANCE_M)?;
    m.add(
        "CELL_CHECK_ANGLE_TOLERANCE_RAD",
        CELL_CHECK_ANGLE_TOLERANCE_RAD,
    )?;
    Ok(())
}
