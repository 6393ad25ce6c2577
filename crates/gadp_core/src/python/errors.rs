//! The exception classes under `GadpError` and the mapping of the core's error enums onto them.

use pyo3::prelude::*;

use crate::error::{CellError, ProfileError, ProjectionError, SchedulerError};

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
    create_exception!(core, CellError, GadpError, "A cell profile was refused.");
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
pub(super) use exceptions::{
    CellError as PyCellError, ProfileError as PyProfileError, ProjectionError as PyProjectionError,
    SchedulerError as PySchedulerError,
};

/// A `ProfileError` carrying the refused `file`, `field` and `value` as attributes.
pub(super) fn profile_err(py: Python<'_>, e: ProfileError) -> PyErr {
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

/// A `CellError` carrying the refused `file`, `field` and `value` as attributes.
pub(super) fn cell_err(py: Python<'_>, e: CellError) -> PyErr {
    let err = PyCellError::new_err(e.to_string());
    let value = err.value(py);
    let (file, field, bad) = match &e {
        CellError::Io { file, .. } => (file.clone(), None, None),
        CellError::Format { file, field, .. } => (file.clone(), Some(field.clone()), None),
        CellError::Invalid {
            file, field, value, ..
        } => (file.clone(), Some(field.clone()), Some(value.clone())),
    };
    let _ = value.setattr("file", file);
    let _ = value.setattr("field", field);
    let _ = value.setattr("value", bad);
    err
}

pub(super) fn projection_err(e: ProjectionError) -> PyErr {
    PyProjectionError::new_err(e.to_string())
}

pub(super) fn scheduler_err(e: SchedulerError) -> PyErr {
    PySchedulerError::new_err(e.to_string())
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GadpError", py.get_type::<exceptions::GadpError>())?;
    m.add("ProfileError", py.get_type::<PyProfileError>())?;
    m.add("CellError", py.get_type::<PyCellError>())?;
    m.add("ProjectionError", py.get_type::<PyProjectionError>())?;
    m.add("SchedulerError", py.get_type::<PySchedulerError>())?;
    Ok(())
}
