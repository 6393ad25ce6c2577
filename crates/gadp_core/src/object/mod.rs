//! Object profiles: one YAML file per object (`configs/objects/`): its primitives, mass,
//! friction, colour, how it is turned when placed, and its split (whether any model may train on
//! it). Parsed into a typed struct and validated as a whole, as gripper and cell profiles are;
//! whether an object fits a cell's bin and a gripper's jaw depends on those and is checked where
//! they meet (`gadp sim check`).

mod geom;

use std::f64::consts::PI;
use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use geom::Geom;

use crate::document;
use crate::error::ObjectError;
use crate::limits::*;
use crate::rules::{check_name, each_in_range, in_range, Checked, Violation};

/// Which models may see an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Demonstrations and grasp-map labels may use it.
    Training,
    /// Only evaluations use it: no model in the pipeline may train on it.
    Evaluation,
}

impl Split {
    /// The name used in the files.
    pub fn name(self) -> &'static str {
        match self {
            Split::Training => "training",
            Split::Evaluation => "evaluation",
        }
    }
}

/// A validated object profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectProfile {
    /// Format version; this core reads [`OBJECT_FORMAT_VERSION`].
    pub version: u32,
    /// Short identifier: letters, digits, `_`, `-`, `.`.
    #[schemars(length(min = 1, max = PROFILE_NAME_MAX_LEN))]
    pub name: String,
    /// Free text for people.
    #[serde(default)]
    pub description: String,
    /// Which models may see it.
    pub split: Split,
    /// Mass in kilograms, shared equally among the geoms.
    #[schemars(range(min = OBJECT_MASS_MIN_KG, max = OBJECT_MASS_MAX_KG))]
    pub mass_kg: f64,
    /// MuJoCo's friction: sliding (a coefficient), torsional and rolling (metres).
    pub friction: [f64; 3],
    /// Colour, red, green, blue, alpha in 0..1.
    pub rgba: [f64; 4],
    /// Turn about the vertical added where the object is placed, in radians, so that the side a
    /// jaw closes across lies along the jaw (the cells' jaws close along world y at home).
    #[serde(default)]
    pub placement_yaw_rad: f64,
    /// The primitives, in the body frame (metres).
    #[schemars(length(min = 1, max = OBJECT_GEOMS_MAX))]
    pub geoms: Vec<Geom>,
}

impl ObjectProfile {
    /// Reads, parses and validates an object file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ObjectError> {
        document::load(path.as_ref(), Self::broken_rule).map_err(ObjectError::from)
    }

    /// Parses and validates object YAML; `source` names it in errors.
    pub fn from_yaml_str(text: &str, source: &str) -> Result<Self, ObjectError> {
        document::parse(text, source, Self::broken_rule).map_err(ObjectError::from)
    }

    fn broken_rule(&self) -> Result<(), document::Broken> {
        self.validate().map_err(|v| (v.field, v.value, v.reason))
    }

    /// Checks every rule; the first broken rule is returned.
    pub fn validate(&self) -> Checked {
        if self.version != OBJECT_FORMAT_VERSION {
            return Err(Violation::new(
                "version",
                self.version,
                format!("this core reads object format version {OBJECT_FORMAT_VERSION}"),
            ));
        }
        check_name(&self.name)?;
        in_range(
            "mass_kg",
            self.mass_kg,
            OBJECT_MASS_MIN_KG,
            OBJECT_MASS_MAX_KG,
            "kg",
        )?;
        let [sliding, spin @ ..] = self.friction;
        in_range(
            "friction[0]",
            sliding,
            OBJECT_SLIDING_FRICTION_MIN,
            OBJECT_SLIDING_FRICTION_MAX,
            "(sliding: a jaw holds by it)",
        )?;
        for (i, value) in spin.iter().enumerate() {
            let field = format!("friction[{}]", i + 1);
            in_range(&field, *value, 0.0, OBJECT_SPIN_FRICTION_MAX, "m")?;
        }
        each_in_range("rgba", &self.rgba, 0.0, 1.0, "")?;
        in_range("placement_yaw_rad", self.placement_yaw_rad, -PI, PI, "rad")?;
        if self.geoms.is_empty() || self.geoms.len() > OBJECT_GEOMS_MAX {
            return Err(Violation::new(
                "geoms",
                self.geoms.len(),
                format!("must hold 1 to {OBJECT_GEOMS_MAX} geoms"),
            ));
        }
        for (i, geom) in self.geoms.iter().enumerate() {
            geom.validate(&format!("geoms[{i}]"))?;
        }
        Ok(())
    }

    /// The axis-aligned box around every geom in the body frame, `(min, max)`, before the
    /// placement yaw.
    pub fn extent_m(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for geom in &self.geoms {
            let (a, b) = geom.extent_m();
            for axis in 0..3 {
                lo[axis] = lo[axis].min(a[axis]);
                hi[axis] = hi[axis].max(b[axis]);
            }
        }
        (lo, hi)
    }

    /// A stable id of this exact object content: `name@` + 16 hex digits (as profile ids).
    pub fn id(&self) -> String {
        let canonical = serde_json::to_string(self).expect("a validated object always serialises");
        format!("{}@{}", self.name, crate::profile::content_hash(&canonical))
    }
}

/// The JSON schema of the object format, as committed under `configs/schema/`.
pub fn object_json_schema() -> String {
    let schema = schemars::schema_for!(ObjectProfile);
    serde_json::to_string_pretty(&schema).expect("a schema always serialises") + "\n"
}
