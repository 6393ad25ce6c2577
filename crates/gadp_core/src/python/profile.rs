//! `GripperProfile` and the profile format's JSON schema.

use pyo3::prelude::*;

use super::errors::profile_err;
use crate::profile::GripperProfile;

/// A validated two-finger gripper profile (see `configs/schema/gripper-profile.schema.json`).
#[pyclass(name = "GripperProfile", module = "gadp_stack.core", frozen)]
#[derive(Clone)]
pub struct PyGripperProfile {
    pub(super) inner: GripperProfile,
}

#[pymethods]
impl PyGripperProfile {
    /// Reads and validates a profile file; raises `ProfileError` naming file, field and value.
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        GripperProfile::load(&path)
            .map(|inner| Self { inner })
            .map_err(|e| profile_err(py, e))
    }

    /// Parses and validates profile YAML; `source` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_yaml(py: Python<'_>, text: &str, source: &str) -> PyResult<Self> {
        GripperProfile::from_yaml_str(text, source)
            .map(|inner| Self { inner })
            .map_err(|e| profile_err(py, e))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    #[getter]
    fn kind(&self) -> String {
        serde_json::to_value(self.inner.kind)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default()
    }
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }
    #[getter]
    fn tcp_length_m(&self) -> f64 {
        self.inner.tcp_length_m
    }
    #[getter]
    fn max_width_m(&self) -> f64 {
        self.inner.max_width_m
    }
    #[getter]
    fn min_width_m(&self) -> f64 {
        self.inner.min_width_m
    }
    #[getter]
    fn fingertip_below_tcp_m(&self) -> f64 {
        self.inner.fingertip_below_tcp_m
    }
    /// Radius of the open fingers' footprint around the tool axis (stated or derived), in metres:
    /// the projection grows keep-out boxes by it.
    #[getter]
    fn footprint_radius_m(&self) -> f64 {
        self.inner.footprint_radius_m()
    }
    /// `(reach from the tool axis, height above the TCP)` of the hand's body, in metres, when the
    /// profile states its `reach`.
    #[getter]
    fn body_footprint_m(&self) -> Option<(f64, f64)> {
        self.inner.body_footprint_m()
    }
    /// Whether the hand sits straight on the flange (no `mount`, or every mount field zero).
    #[getter]
    fn is_straight(&self) -> bool {
        self.inner.bent_mount().is_none()
    }
    /// The mount's clocking about the flange axis, degrees (0 when straight).
    #[getter]
    fn mount_clock_deg(&self) -> f64 {
        self.inner.mount.as_ref().map_or(0.0, |m| m.clock_deg)
    }
    /// The mount's tilt of the hand's axis, degrees (0 when straight).
    #[getter]
    fn mount_tilt_deg(&self) -> f64 {
        self.inner.mount.as_ref().map_or(0.0, |m| m.tilt_deg)
    }
    /// The mount's offset of the hand off the flange axis, `(x, y)` metres (zeros when straight).
    #[getter]
    fn mount_offset_m(&self) -> (f64, f64) {
        self.inner
            .mount
            .as_ref()
            .map_or((0.0, 0.0), |m| (m.offset_m[0], m.offset_m[1]))
    }
    /// The hand frame in the flange frame: `(position (3,), quaternion (w, x, y, z))`, the
    /// identity when straight.
    fn hand_in_flange(&self) -> ([f64; 3], [f64; 4]) {
        match self.inner.bent_mount() {
            None => ([0.0; 3], [1.0, 0.0, 0.0, 0.0]),
            Some(m) => {
                let q = nalgebra::UnitQuaternion::from_rotation_matrix(&m.rotation());
                let t = m.translation();
                ([t.x, t.y, t.z], [q.w, q.i, q.j, q.k])
            }
        }
    }
    /// The TCP in the flange frame, metres: `(0, 0, tcp_length_m)` when straight.
    fn tcp_in_flange(&self) -> [f64; 3] {
        let p = match self.inner.bent_mount() {
            None => nalgebra::Vector3::new(0.0, 0.0, self.inner.tcp_length_m),
            Some(m) => m.tcp_in_flange(self.inner.tcp_length_m),
        };
        [p.x, p.y, p.z]
    }
    /// The straight hand on the flange axis that bounds this one's fingers and body, as the
    /// paper's mapping alone (the mount ablation) controls it, or as it arrives on a flange held
    /// `flange_tilt_deg` from pointing down; a straight profile on an untilted flange is itself.
    #[pyo3(signature = (flange_tilt_deg = 0.0))]
    fn on_axis_bound(&self, flange_tilt_deg: f64) -> Self {
        Self {
            inner: self.inner.on_axis_bound(flange_tilt_deg),
        }
    }
    /// Content id `name@hash`: chunks carry it, and the scheduler refuses chunks for another.
    #[getter]
    fn id(&self) -> String {
        self.inner.id()
    }
    /// The whole profile as JSON (every field, defaults filled in).
    fn to_json(&self) -> String {
        serde_json::to_string(&self.inner).expect("a validated profile always serialises")
    }
    fn __repr__(&self) -> String {
        format!(
            "GripperProfile(name={:?}, tcp_length_m={}, max_width_m={}, fingertip_below_tcp_m={})",
            self.inner.name,
            self.inner.tcp_length_m,
            self.inner.max_width_m,
            self.inner.fingertip_below_tcp_m
        )
    }
    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

/// The JSON schema of the gripper profile format.
#[pyfunction]
fn profile_json_schema() -> String {
    crate::profile::profile_json_schema()
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyGripperProfile>()?;
    m.add_function(wrap_pyfunction!(profile_json_schema, m)?)?;
    Ok(())
}
