//! Python bindings: the `gadp_stack.core` extension module (feature `python`), one file per
//! concept, each registering its classes, functions and constants.
//!
//! Errors map to exception classes under `GadpError` (a `ValueError`): `ProfileError` (with
//! `file`, `field` and `value` attributes), `CellError` and `ObjectError` (the same),
//! `ProjectionError` and `SchedulerError`.

use pyo3::prelude::*;

mod arrays;
mod cell;
mod constraints;
mod errors;
mod mapping;
mod object;
mod profile;
mod projection;
mod scheduler;

/// The `gadp_stack.core` extension module.
#[pymodule]
#[pyo3(name = "core")]
fn python_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    profile::register(m)?;
    cell::register(m)?;
    object::register(m)?;
    mapping::register(m)?;
    constraints::register(m)?;
    projection::register(m)?;
    scheduler::register(m)?;
    Ok(())
}
