//! Python bindings: the `gadp_stack.core` extension module (feature `python`).
//!
//! Errors map to exception classes under `GadpError` (a `ValueError`): `ProfileError` (with
//! `file`, `field` and `value` attributes), `ProjectionError` and `SchedulerError`.

use nalgebra::Vector3;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyArrayMethods,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::constraints::{HalfSpace, KeepOutBox, SafetyConstraints};
use crate::error::{ProfileError, ProjectionError, SchedulerError};
use crate::mapping::{GripperMapping, PROPRIO_DIM};
use crate::profile::GripperProfile;
use crate::projection::{Mode, ProjectionOutcome, Projector, SolverChoice};
use crate::scheduler::aggregation::AggregationRegistry;
use crate::scheduler::{Chunk, Command, Scheduler, SchedulerConfig};

/// Python exception classes (their own module so that their names match the Rust enums').
mod exceptions {
    use pyo3::create_exception;
    use pyo3::exceptions::PyValueError;

    create_exception!(
        core,
        GadpError,
        PyValueError,
        "Base class of every gadp_stack.core error."
    );
    create_exception!(
        core,
        ProfileError,
        GadpError,
        "A gripper profile was refused."
    );
    create_exception!(
        core,
        ProjectionError,
        GadpError,
        "A projection request was refused."
    );
    create_exception!(
        core,
        SchedulerError,
        GadpError,
        "The scheduler refused a config, chunk or clock reading."
    );
}
use exceptions::{
    GadpError, ProfileError as PyProfileError, ProjectionError as PyProjectionError,
    SchedulerError as PySchedulerError,
};

fn profile_err(py: Python<'_>, e: ProfileError) -> PyErr {
    let err = PyProfileError::new_err(e.to_string());
    let value = err.value(py);
    let (file, field, bad) = match &e {
        ProfileError::Io { file, .. } => (file.clone(), None, None),
        ProfileError::Format { file, field, .. } => (file.clone(), Some(field.clone()), None),
        ProfileError::Invalid {
            file, field, value, ..
        } => (file.clone(), Some(field.clone()), Some(value.clone())),
    };
    // Attribute setting on a fresh exception instance cannot fail in practice; ignore if it does.
    let _ = value.setattr("file", file);
    let _ = value.setattr("field", field);
    let _ = value.setattr("value", bad);
    err
}

fn projection_err(e: ProjectionError) -> PyErr {
    PyProjectionError::new_err(e.to_string())
}

fn scheduler_err(e: SchedulerError) -> PyErr {
    PySchedulerError::new_err(e.to_string())
}

/// A validated two-finger gripper profile (see `configs/schema/gripper-profile.schema.json`).
#[pyclass(name = "GripperProfile", module = "gadp_stack.core", frozen)]
#[derive(Clone)]
pub struct PyGripperProfile {
    inner: GripperProfile,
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

fn as_f64_matrix(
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

fn as_vec3(what: &str, a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> PyResult<Vector3<f64>> {
    let shape = a.shape();
    if shape != [3] {
        return Err(PyProjectionError::new_err(format!(
            "`{what}` must have shape (3,), got {shape:?}"
        )));
    }
    let v = a.as_array();
    Ok(Vector3::new(v[[0]], v[[1]], v[[2]]))
}

/// The gripper mapping of paper eq. 5 from `base` (G0) to `mounted`:
/// `z' = z + height_offset_m`, `g' = width_scale * g`.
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
    fn new(base: &PyGripperProfile, mounted: &PyGripperProfile) -> Self {
        Self {
            inner: GripperMapping::new(&base.inner, &mounted.inner),
        }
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
            "GripperMapping(height_offset_m={}, width_scale={})",
            self.inner.height_offset_m, self.inner.width_scale
        )
    }
}

/// A safety constraint set; validated at construction (raises `ProjectionError`).
#[pyclass(name = "SafetyConstraints", module = "gadp_stack.core", frozen)]
#[derive(Clone)]
pub struct PySafetyConstraints {
    inner: SafetyConstraints,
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
        table_z = 0.0, eps_safe = crate::limits::EPS_SAFE_DEFAULT_M, workspace_min = None,
        workspace_max = None, max_step_m = None, keepout_boxes = Vec::new(), planes = Vec::new()
    ))]
    fn new(
        table_z: f64,
        eps_safe: f64,
        workspace_min: Option<[f64; 3]>,
        workspace_max: Option<[f64; 3]>,
        max_step_m: Option<Bound<'_, PyAny>>,
        keepout_boxes: Vec<([f64; 3], [f64; 3])>,
        planes: Vec<([f64; 3], f64)>,
    ) -> PyResult<Self> {
        let inner = SafetyConstraints {
            table_z,
            eps_safe,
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

/// What a projection did: `status`, `correction` (T x 3), `iterations`, `cost`, `max_violation_m`.
#[pyclass(name = "ProjectionResult", module = "gadp_stack.core", frozen)]
pub struct PyProjectionResult {
    #[pyo3(get)]
    status: &'static str,
    #[pyo3(get)]
    correction: Py<PyArray2<f64>>,
    #[pyo3(get)]
    iterations: u32,
    #[pyo3(get)]
    cost: f64,
    #[pyo3(get)]
    max_violation_m: f64,
    #[pyo3(get)]
    is_hold: bool,
}

#[pymethods]
impl PyProjectionResult {
    fn __repr__(&self) -> String {
        format!(
            "ProjectionResult(status={:?}, iterations={}, cost={:e}, max_violation_m={:e})",
            self.status, self.iterations, self.cost, self.max_violation_m
        )
    }
}

fn rows_to_array<'py>(
    py: Python<'py>,
    rows: &[Vector3<f64>],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flat_map(|r| [r.x, r.y, r.z]).collect();
    flat.into_pyarray(py).reshape([rows.len(), 3])
}

fn outcome_to_py<'py>(
    py: Python<'py>,
    o: ProjectionOutcome,
) -> PyResult<(Bound<'py, PyArray2<f64>>, PyProjectionResult)> {
    let corrected = rows_to_array(py, &o.corrected)?;
    let result = PyProjectionResult {
        status: o.status.name(),
        correction: rows_to_array(py, &o.correction)?.unbind(),
        iterations: o.iterations,
        cost: o.cost,
        max_violation_m: o.max_violation_m,
        is_hold: o.status.is_hold(),
    };
    Ok((corrected, result))
}

fn parse_chunk_input(
    start_tcp: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    deltas: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
) -> PyResult<(Vector3<f64>, Vec<Vector3<f64>>)> {
    let start = as_vec3("start_tcp", start_tcp)?;
    let flat = as_f64_matrix("deltas", deltas, 3)?;
    Ok((
        start,
        flat.chunks_exact(3)
            .map(|r| Vector3::new(r[0], r[1], r[2]))
            .collect(),
    ))
}

/// A reusable projector for one mounted gripper and constraint set (the denoising hot path).
#[pyclass(name = "Projector", module = "gadp_stack.core")]
pub struct PyProjector {
    inner: Projector,
}

#[pymethods]
impl PyProjector {
    #[new]
    #[pyo3(signature = (profile, constraints, mode = "joint", solver = "auto"))]
    fn new(
        profile: &PyGripperProfile,
        constraints: &PySafetyConstraints,
        mode: &str,
        solver: &str,
    ) -> PyResult<Self> {
        let mode: Mode = mode.parse().map_err(projection_err)?;
        let solver: SolverChoice = solver.parse().map_err(projection_err)?;
        let inner = Projector::new(&profile.inner, constraints.inner.clone(), mode, solver)
            .map_err(projection_err)?;
        Ok(Self { inner })
    }

    /// Projects `deltas` (T x 3) from TCP position `start_tcp` (3,);
    /// returns `(corrected_deltas, ProjectionResult)`.
    fn project<'py>(
        &mut self,
        py: Python<'py>,
        start_tcp: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        deltas: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, PyProjectionResult)> {
        let (start, rows) = parse_chunk_input(&start_tcp, &deltas)?;
        let outcome = self.inner.project(&start, &rows).map_err(projection_err)?;
        outcome_to_py(py, outcome)
    }

    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode().name()
    }
}

/// One-shot projection; see `Projector` for the hot path.
#[pyfunction]
#[pyo3(signature = (start_tcp, deltas, profile, constraints, mode = "joint", solver = "auto"))]
fn project_chunk<'py>(
    py: Python<'py>,
    start_tcp: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    deltas: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    profile: &PyGripperProfile,
    constraints: &PySafetyConstraints,
    mode: &str,
    solver: &str,
) -> PyResult<(Bound<'py, PyArray2<f64>>, PyProjectionResult)> {
    PyProjector::new(profile, constraints, mode, solver)?.project(py, start_tcp, deltas)
}

/// One scheduler tick's command: `kind` is `execute`, `wait`, `hold` or `stopped`.
#[pyclass(name = "SchedulerCommand", module = "gadp_stack.core", frozen)]
pub struct PySchedulerCommand {
    #[pyo3(get)]
    kind: &'static str,
    #[pyo3(get)]
    action: Option<Py<PyArray1<f64>>>,
    #[pyo3(get)]
    due: Option<f64>,
    #[pyo3(get)]
    late_s: Option<f64>,
    #[pyo3(get)]
    seq: Option<u64>,
    #[pyo3(get)]
    starved_ticks: u32,
}

#[pymethods]
impl PySchedulerCommand {
    fn __repr__(&self) -> String {
        format!(
            "SchedulerCommand(kind={:?}, due={:?}, seq={:?}, starved_ticks={})",
            self.kind, self.due, self.seq, self.starved_ticks
        )
    }
}

/// The action-chunk scheduler with an injected clock: pass `now` (seconds) to every call.
#[pyclass(name = "ActionScheduler", module = "gadp_stack.core")]
pub struct PyActionScheduler {
    inner: Scheduler,
}

#[pymethods]
impl PyActionScheduler {
    #[new]
    #[pyo3(signature = (
        profile_id, action_dim = 7, execution_offset_s = 0.0,
        max_starved_ticks = crate::limits::STARVED_TICKS_DEFAULT, aggregation = "latest_only"
    ))]
    fn new(
        profile_id: &str,
        action_dim: usize,
        execution_offset_s: f64,
        max_starved_ticks: u32,
        aggregation: &str,
    ) -> PyResult<Self> {
        let config = SchedulerConfig {
            action_dim,
            execution_offset_s,
            max_starved_ticks,
            aggregation: aggregation.into(),
        };
        Scheduler::new(config, profile_id)
            .map(|inner| Self { inner })
            .map_err(scheduler_err)
    }

    /// Queues a chunk `actions` (N x action_dim) that arrives at `now`; returns a report dict.
    #[allow(clippy::too_many_arguments)] // mirrors the Python signature
    #[pyo3(signature = (seq, t_obs, dt, profile_id, actions, now))]
    fn submit<'py>(
        &mut self,
        py: Python<'py>,
        seq: u64,
        t_obs: f64,
        dt: f64,
        profile_id: String,
        actions: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        now: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let dim = self.inner.config().action_dim;
        let flat = as_f64_matrix("actions", &actions, dim)
            .map_err(|e| PySchedulerError::new_err(e.to_string()))?;
        let chunk = Chunk {
            seq,
            t_obs,
            dt,
            profile_id,
            actions: flat,
        };
        let r = self.inner.submit(&chunk, now).map_err(scheduler_err)?;
        let d = PyDict::new(py);
        d.set_item("queued", r.queued)?;
        d.set_item("stale", r.stale)?;
        d.set_item("merged", r.merged)?;
        d.set_item("superseded", r.superseded)?;
        Ok(d)
    }

    /// The command for the tick at `now`.
    fn tick(&mut self, py: Python<'_>, now: f64) -> PyResult<PySchedulerCommand> {
        let none = |kind, starved_ticks| PySchedulerCommand {
            kind,
            action: None,
            due: None,
            late_s: None,
            seq: None,
            starved_ticks,
        };
        Ok(match self.inner.tick(now).map_err(scheduler_err)? {
            Command::Execute {
                action,
                due,
                late_s,
                seq,
            } => PySchedulerCommand {
                kind: "execute",
                action: Some(action.into_pyarray(py).unbind()),
                due: Some(due),
                late_s: Some(late_s),
                seq: Some(seq),
                starved_ticks: 0,
            },
            Command::Wait => none("wait", 0),
            Command::Hold { starved_ticks } => none("hold", starved_ticks),
            Command::Stopped => none("stopped", 0),
        })
    }

    /// Mounts another profile id; returns how many queued actions were dropped.
    fn mount_profile(&mut self, profile_id: &str) -> usize {
        self.inner.mount_profile(profile_id)
    }

    /// Leaves the stopped state; returns how many queued actions went stale meanwhile.
    fn resume(&mut self, now: f64) -> PyResult<usize> {
        self.inner.resume(now).map_err(scheduler_err)
    }

    #[getter]
    fn mounted_profile(&self) -> &str {
        self.inner.mounted_profile()
    }
    #[getter]
    fn queued(&self) -> usize {
        self.inner.queued()
    }
    #[getter]
    fn is_stopped(&self) -> bool {
        self.inner.is_stopped()
    }
    /// Running totals as a dict.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.stats();
        let d = PyDict::new(py);
        d.set_item("chunks_accepted", s.chunks_accepted)?;
        d.set_item("chunks_refused", s.chunks_refused)?;
        d.set_item("actions_stale", s.actions_stale)?;
        d.set_item("actions_executed", s.actions_executed)?;
        d.set_item("starved_ticks_total", s.starved_ticks_total)?;
        d.set_item("stops", s.stops)?;
        Ok(d)
    }
}

/// Names of the built-in chunk aggregation functions.
#[pyfunction]
fn aggregation_names() -> Vec<String> {
    AggregationRegistry::default()
        .names()
        .into_iter()
        .map(String::from)
        .collect()
}

/// The JSON schema of the gripper profile format.
#[pyfunction]
fn profile_json_schema() -> String {
    crate::profile::profile_json_schema()
}

/// The `gadp_stack.core` extension module.
#[pymodule]
#[pyo3(name = "core")]
fn python_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GadpError", py.get_type::<GadpError>())?;
    m.add("ProfileError", py.get_type::<PyProfileError>())?;
    m.add("ProjectionError", py.get_type::<PyProjectionError>())?;
    m.add("SchedulerError", py.get_type::<PySchedulerError>())?;
    m.add_class::<PyGripperProfile>()?;
    m.add_class::<PyGripperMapping>()?;
    m.add_class::<PySafetyConstraints>()?;
    m.add_class::<PyProjectionResult>()?;
    m.add_class::<PyProjector>()?;
    m.add_class::<PySchedulerCommand>()?;
    m.add_class::<PyActionScheduler>()?;
    m.add_function(wrap_pyfunction!(project_chunk, m)?)?;
    m.add_function(wrap_pyfunction!(aggregation_names, m)?)?;
    m.add_function(wrap_pyfunction!(profile_json_schema, m)?)?;
    m.add("EPS_SAFE_DEFAULT_M", crate::limits::EPS_SAFE_DEFAULT_M)?;
    m.add("MAX_HORIZON", crate::limits::MAX_HORIZON)?;
    m.add("PROPRIO_WIDTH_COLUMN", crate::mapping::PROPRIO_WIDTH_COLUMN)?;
    Ok(())
}
