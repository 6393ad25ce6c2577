//! The exception classes under `GadpError` and the mapping of the core's error enums onto them.

use pyo3::prelude::*;

use crate::error::{CellError, ObjectError, ProfileError, ProjectionError, SchedulerError};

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
        ObjectError,
        GadpError,
        "An object profile was refused."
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
pub(super) use exceptions::{
    CellError as PyCellError, ObjectError as PyObjectError, ProfileError as PyProfileError,
    ProjectionError as PyProjectionError, SchedulerError as PySchedulerError,
};

/// `err` with the refused `file`, `field` and `value` as attributes of its exception.
fn located(
    py: Python<'_>,
    err: PyErr,
    (file, field, value): (&str, Option<&str>, Option<&str>),
) -> PyErr {
    let exception = err.value(py);
    // Attribute setting on a fresh exception instance cannot fail in practice; ignore if it does.
    let _ = exception.setattr("file", file);
    let _ = exception.setattr("field", field);
    let _ = exception.setattr("value", value);
    err
}

/// A `ProfileError` carrying the refused `file`, `field` and `value` as attributes.
pub(super) fn profile_err(py: Python<'_>, e: ProfileError) -> PyErr {
    located(py, PyProfileError::new_err(e.to_string()), e.location())
}

/// A `CellError` carrying the refused `file`, `field` and `value` as attributes.
pub(super) fn cell_err(py: Python<'_>, e: CellError) -> PyErr {
    located(py, PyCellError::new_err(e.to_string()), e.location())
}

/// An `ObjectError` carrying the refused `file`, `field` and `value` as attributes.
pub(super) fn object_err(py: Python<'_>, e: ObjectError) -> PyErr {
    located(py, PyObjectError::new_err(e.to_string()), e.location())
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
    m.add("ObjectError", py.get_type::<PyObjectError>())?;
    m.add("ProjectionError", py.get_type::<PyProjectionError>())?;
    m.add("SchedulerError", py.get_type::<PySchedulerError>())?;
    Ok(())
}
