//! `ObjectProfile` and the object format's schema.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::errors::object_err;
use crate::object::ObjectProfile;

/// Three coordinates as a Python tuple.
type Triple = (f64, f64, f64);

/// A validated object profile (see `configs/schema/object-profile.schema.json`). `to_json` gives
/// every field; the emulator builds the object from there.
#[pyclass(name = "ObjectProfile", module = "gadp_stack.core", frozen)]
#[derive(Clone)]
pub struct PyObjectProfile {
    inner: ObjectProfile,
    /// The content id, computed once (equality and hashing read it).
    id: String,
}

impl PyObjectProfile {
    fn new(inner: ObjectProfile) -> Self {
        let id = inner.id();
        Self { inner, id }
    }
}

#[pymethods]
impl PyObjectProfile {
    /// Reads and validates an object file; raises `ObjectError` naming file, field and value.
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        ObjectProfile::load(&path)
            .map(Self::new)
            .map_err(|e| object_err(py, e))
    }

    /// Parses and validates object YAML (JSON is YAML too); `source` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_yaml(py: Python<'_>, text: &str, source: &str) -> PyResult<Self> {
        ObjectProfile::from_yaml_str(text, source)
            .map(Self::new)
            .map_err(|e| object_err(py, e))
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    /// `training` or `evaluation`.
    #[getter]
    fn split(&self) -> &'static str {
        self.inner.split.name()
    }
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }
    /// Content id `name@hash`.
    #[getter]
    fn id(&self) -> String {
        self.id.clone()
    }
    /// The box around every geom in the body frame, `(min, max)`, before the placement yaw.
    fn extent_m(&self) -> (Triple, Triple) {
        let (lo, hi) = self.inner.extent_m();
        ((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))
    }
    /// The whole object as JSON (every field, defaults filled in).
    fn to_json(&self) -> String {
        serde_json::to_string(&self.inner).expect("a validated object always serialises")
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let rebuild = py.get_type::<Self>().getattr("from_yaml")?;
        let args = PyTuple::new(py, [slf.get().to_json(), "<pickled object>".to_string()])?;
        Ok((rebuild, args))
    }
    /// Equal by content id, as the hash.
    fn __eq__(&self, other: &Self) -> bool {
        self.id == other.id
    }
    fn __hash__(&self) -> u64 {
        crate::profile::content_hash_u64(&self.id)
    }
    fn __repr__(&self) -> String {
        format!(
            "ObjectProfile(name={:?}, id={:?})",
            self.inner.name, self.id
        )
    }
}

/// The JSON schema of the object profile format.
#[pyfunction]
fn object_json_schema() -> String {
    crate::object::object_json_schema()
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyObjectProfile>()?;
    m.add_function(wrap_pyfunction!(object_json_schema, m)?)?;
    Ok(())
}
