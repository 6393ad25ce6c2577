//! Cell profiles: one YAML file per robot cell (the arm, the table, the bin, the object region,
//! both cameras and the safety set), parsed into a typed struct and validated as a whole, as
//! gripper profiles are. Everything that differs between cells is here; `limits` keeps only
//! what holds for every cell (plausibility ranges, tolerances, the controller's margins).

mod arm;
mod cameras;
mod layout;

use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use crate::rules::Violation;
pub use arm::{ArmLimits, ArmModel, ArmSpec, Servo};
pub use cameras::{Cameras, FrontCamera, WristCamera};
pub use layout::{Bin, ObjectRegion, Table};

use crate::constraints::{KeepOutBox, SafetyConstraints};
use crate::document;
use crate::error::{CellError, ProjectionError};
use crate::limits::*;
use crate::rules::{check_name, in_range, inside, Checked};

/// What the projection keeps the fingertips away from, beyond the table and the bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CellSafety {
    /// Clearance kept between the lowest fingertip point and every surface, in metres (the
    /// paper's epsilon_safe).
    #[schemars(range(min = 0.0, max = EPS_SAFE_MAX_M))]
    pub eps_safe_m: f64,
    /// Boxes the fingertips stay out of besides the bin's (fixtures, a wall), cell frame.
    #[serde(default)]
    pub keepout_boxes: Vec<KeepOutBox>,
}

/// A validated cell profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CellProfile {
    /// Format version; this core reads [`CELL_FORMAT_VERSION`].
    pub version: u32,
    /// Short identifier: letters, digits, `_`, `-`, `.`.
    #[schemars(length(min = 1, max = PROFILE_NAME_MAX_LEN))]
    pub name: String,
    /// Free text for people.
    #[serde(default)]
    pub description: String,
    /// The arm.
    pub arm: ArmSpec,
    /// The table (its top is z = 0).
    pub table: Table,
    /// The bin objects are placed in.
    pub bin: Bin,
    /// Where objects are put.
    pub objects: ObjectRegion,
    /// Cameras and the point cloud's crop.
    pub cameras: Cameras,
    /// The safety set.
    pub safety: CellSafety,
}

impl CellProfile {
    /// Reads, parses and validates a cell file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CellError> {
        document::load(path.as_ref(), Self::broken_rule).map_err(CellError::from)
    }

    /// Parses and validates cell YAML; `source` names it in errors.
    pub fn from_yaml_str(text: &str, source: &str) -> Result<Self, CellError> {
        document::parse(text, source, Self::broken_rule).map_err(CellError::from)
    }

    fn broken_rule(&self) -> Result<(), document::Broken> {
        self.validate().map_err(|v| (v.field, v.value, v.reason))
    }

    /// Checks every rule; the first broken rule is returned.
    pub fn validate(&self) -> Result<(), Violation> {
        if self.version != CELL_FORMAT_VERSION {
            return Err(Violation::new(
                "version",
                self.version,
                format!("this core reads cell format version {CELL_FORMAT_VERSION}"),
            ));
        }
        check_name(&self.name)?;
        self.arm.validate()?;
        layout::validate_layout(&self.table, &self.bin, &self.objects)?;
        self.cameras.validate()?;
        in_range(
            "safety.eps_safe_m",
            self.safety.eps_safe_m,
            0.0,
            EPS_SAFE_MAX_M,
            "m",
        )?;
        self.check_reach()?;
        // The cell's own boxes alone first, so that an error names the file's index.
        let own = SafetyConstraints {
            eps_safe: self.safety.eps_safe_m,
            keepout_boxes: self.safety.keepout_boxes.clone(),
            ..SafetyConstraints::default()
        };
        own.validate().map_err(|e| safety_violation(e, "safety."))?;
        self.safety_constraints(0.0)
            .map(|_| ())
            .map_err(|e| safety_violation(e, "arm.limits / safety: "))
    }

    /// The object region and the bin inside the arm's target box and the cloud's crop: the arm
    /// can be commanded over all of them, and the policy sees them.
    fn check_reach(&self) -> Checked {
        let limits = &self.arm.limits;
        let (lo, hi) = limits.controller_workspace_m();
        let box_xy = (&lo[..2], &hi[..2]);
        let crop = (&self.cameras.crop_min_m[..2], &self.cameras.crop_max_m[..2]);
        let o = &self.objects;
        let region = (&o.region_min_xy_m[..], &o.region_max_xy_m[..]);
        let target = "the controller's target box";
        inside("objects.region_min_xy_m", region, box_xy, target)?;
        inside("objects.region_min_xy_m", region, crop, "the cloud's crop")?;
        let foot = self.bin.footprint_xy_m();
        inside("bin.center_xy_m", (&foot.0, &foot.1), box_xy, target)?;
        inside(
            "bin.center_xy_m",
            (&foot.0, &foot.1),
            crop,
            "the cloud's crop",
        )
    }

    /// Every box the fingertips stay out of: the bin's walls and floor, then the safety set's.
    pub fn keepout_boxes(&self) -> Vec<KeepOutBox> {
        let mut boxes = self.bin.keepout_boxes();
        boxes.extend(self.safety.keepout_boxes.iter().copied());
        boxes
    }

    /// The constraint set the arm executes as certified, with the table's top at `table_z`.
    pub fn safety_constraints(&self, table_z: f64) -> Result<SafetyConstraints, ProjectionError> {
        SafetyConstraints::for_arm(
            &self.arm.limits,
            table_z,
            self.safety.eps_safe_m,
            self.keepout_boxes(),
        )
    }

    /// A stable id of this exact cell content: `name@` + 16 hex digits (as profile ids).
    pub fn id(&self) -> String {
        let canonical = serde_json::to_string(self).expect("a validated cell always serialises");
        format!("{}@{}", self.name, crate::profile::content_hash(&canonical))
    }
}

/// A constraint-set refusal as the cell field it is about (`prefix` + the set's field).
fn safety_violation(e: ProjectionError, prefix: &str) -> Violation {
    match e {
        ProjectionError::InvalidConstraints {
            field,
            value,
            reason,
        } => Violation {
            field: format!("{prefix}{field}"),
            value,
            reason,
        },
        other => Violation::new("safety", "", other.to_string()),
    }
}

/// The JSON schema of the cell format, as committed under `configs/schema/`.
pub fn cell_json_schema() -> String {
    let schema = schemars::schema_for!(CellProfile);
    serde_json::to_string_pretty(&schema).expect("a schema always serialises") + "\n"
}
