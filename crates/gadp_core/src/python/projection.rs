//! `Projector`, `project_chunk` and the `ProjectionResult` they return.

use nalgebra::Vector3;
use numpy::{AllowTypeChange, PyArray2, PyArrayLikeDyn};
use pyo3::prelude::*;

use super::arrays::{as_f64_matrix, as_vec3, rows_to_array};
use super::constraints::PySafetyConstraints;
use super::errors::projection_err;
use super::profile::PyGripperProfile;
use crate::limits::MAX_HORIZON;
use crate::projection::{Mode, ProjectionOutcome, Projector, SolverChoice};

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

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProjectionResult>()?;
    m.add_class::<PyProjector>()?;
    m.add_function(wrap_pyfunction!(project_chunk, m)?)?;
    m.add("MAX_HORIZON", MAX_HORIZON)?;
    m.add("PROJECTION_MODES", Mode::NAMES.to_vec())?;
    Ok(())
}
