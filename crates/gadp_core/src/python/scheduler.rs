//! `ActionScheduler`, the `SchedulerCommand` its ticks return, and the aggregation names.

use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArrayLikeDyn};
use pyo3::prelude::*;

use super::arrays::as_f64_matrix;
use super::errors::{scheduler_err, PySchedulerError};
use crate::limits::STARVED_TICKS_DEFAULT;
use crate::mapping::ACTION_DIM;
use crate::scheduler::aggregation::AggregationRegistry;
use crate::scheduler::{Chunk, Command, Scheduler, SchedulerConfig};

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

/// The scheduler's running totals, for monitoring.
#[pyclass(name = "SchedulerStats", module = "gadp_stack.core", frozen, get_all)]
pub struct PySchedulerStats {
    /// Chunks accepted.
    chunks_accepted: u64,
    /// Chunks refused (any reason).
    chunks_refused: u64,
    /// Actions dropped as stale.
    actions_stale: u64,
    /// Actions emitted.
    actions_executed: u64,
    /// Starved ticks in total.
    starved_ticks_total: u64,
    /// Times the scheduler stopped on starvation.
    stops: u64,
}

/// What became of a submitted chunk.
#[pyclass(name = "SubmitReport", module = "gadp_stack.core", frozen, get_all)]
pub struct PySubmitReport {
    /// Actions of the chunk now queued.
    queued: usize,
    /// Actions dropped as already due.
    stale: usize,
    /// Queued actions the aggregation merged with the chunk's.
    merged: usize,
    /// Queued actions from older chunks dropped (past this chunk's end).
    superseded: usize,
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
        profile_id, action_dim = ACTION_DIM, execution_offset_s = 0.0,
        max_starved_ticks = STARVED_TICKS_DEFAULT, aggregation = "latest_only"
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

    /// Queues a chunk `actions` (N x action_dim) that arrives at `now`; returns what became of it.
    #[allow(clippy::too_many_arguments)] // mirrors the Python signature
    #[pyo3(signature = (seq, t_obs, dt, profile_id, actions, now))]
    fn submit<'py>(
        &mut self,
        seq: u64,
        t_obs: f64,
        dt: f64,
        profile_id: String,
        actions: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        now: f64,
    ) -> PyResult<PySubmitReport> {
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
        Ok(PySubmitReport {
            queued: r.queued,
            stale: r.stale,
            merged: r.merged,
            superseded: r.superseded,
        })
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
    /// The latest clock reading accepted (-inf before the first); a smaller one is refused.
    #[getter]
    fn clock_s(&self) -> f64 {
        self.inner.clock_s()
    }
    /// Running totals.
    fn stats(&self) -> PySchedulerStats {
        let s = self.inner.stats();
        PySchedulerStats {
            chunks_accepted: s.chunks_accepted,
            chunks_refused: s.chunks_refused,
            actions_stale: s.actions_stale,
            actions_executed: s.actions_executed,
            starved_ticks_total: s.starved_ticks_total,
            stops: s.stops,
        }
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

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySchedulerCommand>()?;
    m.add_class::<PySchedulerStats>()?;
    m.add_class::<PySubmitReport>()?;
    m.add_class::<PyActionScheduler>()?;
    m.add_function(wrap_pyfunction!(aggregation_names, m)?)?;
    Ok(())
}
