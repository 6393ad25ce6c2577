//! Safety constraint sets for the projection of action chunks.

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::cell::ArmLimits;
use crate::error::ProjectionError;
use crate::limits::{
    COORDINATE_LIMIT_M, EPS_SAFE_DEFAULT_M, EPS_SAFE_MAX_M, PROJECTION_INSIDE_CONTROLLER_M,
    TRACKING_MARGIN_MAX_M,
};

/// An axis-aligned box the fingertips must stay out of (world frame, metres); the projection
/// also keeps `eps_safe` of clearance from it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KeepOutBox {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

/// A half-space `normal . q >= offset + eps_safe` that the lowest fingertip point `q` must stay
/// in: a tilted table or a wall. Solved by the general (clarabel) path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HalfSpace {
    /// Outward normal of the allowed side; normalised by the projection.
    pub normal: [f64; 3],
    /// Plane offset along the normal, in metres.
    pub offset: f64,
}

fn default_eps_safe() -> f64 {
    EPS_SAFE_DEFAULT_M
}

/// The constraint set of the safety projection. Positions are world-frame TCP positions of the
/// mounted gripper, in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SafetyConstraints {
    /// Height of the table surface.
    #[serde(default)]
    pub table_z: f64,
    /// Clearance kept between the lowest fingertip point and the table (and keep-out boxes,
    /// and planes).
    #[serde(default = "default_eps_safe")]
    pub eps_safe: f64,
    /// How far the executed path may pass below the commanded one (the arm's tracking error):
    /// the projection keeps the commanded path this much further from every surface, so that the
    /// executed one keeps nearer `eps_safe` (all of it when the arm dips no more than this).
    #[serde(default)]
    pub tracking_margin_m: f64,
    /// Lower corner of the box the TCP must stay in.
    #[serde(default)]
    pub workspace_min: Option<[f64; 3]>,
    /// Upper corner of the box the TCP must stay in.
    #[serde(default)]
    pub workspace_max: Option<[f64; 3]>,
    /// Largest displacement per action along each axis (an infinity-norm bound per step).
    #[serde(default)]
    pub max_step_m: Option<[f64; 3]>,
    /// Boxes the fingertips must stay out of.
    #[serde(default)]
    pub keepout_boxes: Vec<KeepOutBox>,
    /// General half-spaces for the fingertip point (forces the clarabel path).
    #[serde(default)]
    pub planes: Vec<HalfSpace>,
}

impl Default for SafetyConstraints {
    fn default() -> Self {
        SafetyConstraints {
            table_z: 0.0,
            eps_safe: EPS_SAFE_DEFAULT_M,
            tracking_margin_m: 0.0,
            workspace_min: None,
            workspace_max: None,
            max_step_m: None,
            keepout_boxes: Vec::new(),
            planes: Vec::new(),
        }
    }
}

fn invalid(
    field: impl Into<String>,
    value: impl std::fmt::Debug,
    reason: impl Into<String>,
) -> ProjectionError {
    ProjectionError::InvalidConstraints {
        field: field.into(),
        value: format!("{value:?}"),
        reason: reason.into(),
    }
}

fn check_coordinates(field: &str, v: &[f64]) -> Result<(), ProjectionError> {
    if v.iter().any(|c| !c.is_finite()) {
        return Err(invalid(field, v, "must be finite"));
    }
    if v.iter().any(|c| c.abs() > COORDINATE_LIMIT_M) {
        return Err(invalid(
            field,
            v,
            format!("must lie within the cell (|coordinate| <= {COORDINATE_LIMIT_M} m)"),
        ));
    }
    Ok(())
}

impl SafetyConstraints {
    /// Checks every field; the first broken rule is returned.
    pub fn validate(&self) -> Result<(), ProjectionError> {
        check_coordinates("table_z", &[self.table_z])?;
        if !(self.eps_safe.is_finite() && (0.0..=EPS_SAFE_MAX_M).contains(&self.eps_safe)) {
            return Err(invalid(
                "eps_safe",
                self.eps_safe,
                format!("must lie in [0, {EPS_SAFE_MAX_M}] m"),
            ));
        }
        let margin = self.tracking_margin_m;
        if !(margin.is_finite() && (0.0..=TRACKING_MARGIN_MAX_M).contains(&margin)) {
            return Err(invalid(
                "tracking_margin_m",
                margin,
                format!("must lie in [0, {TRACKING_MARGIN_MAX_M}] m"),
            ));
        }
        if let Some(min) = &self.workspace_min {
            check_coordinates("workspace_min", min)?;
        }
        if let Some(max) = &self.workspace_max {
            check_coordinates("workspace_max", max)?;
        }
        if let (Some(min), Some(max)) = (&self.workspace_min, &self.workspace_max) {
            if (0..3).any(|a| min[a] >= max[a]) {
                return Err(invalid(
                    "workspace_max",
                    max,
                    "must exceed workspace_min on every axis",
                ));
            }
        }
        if let Some(step) = &self.max_step_m {
            if step
                .iter()
                .any(|s| !(s.is_finite() && *s > 0.0 && *s <= COORDINATE_LIMIT_M))
            {
                return Err(invalid(
                    "max_step_m",
                    step,
                    format!("must lie in (0, {COORDINATE_LIMIT_M}] m on every axis"),
                ));
            }
        }
        for (i, b) in self.keepout_boxes.iter().enumerate() {
            check_coordinates(&format!("keepout_boxes[{i}].min"), &b.min)?;
            check_coordinates(&format!("keepout_boxes[{i}].max"), &b.max)?;
            if (0..3).any(|a| b.min[a] >= b.max[a]) {
                return Err(invalid(
                    format!("keepout_boxes[{i}].max"),
                    b.max,
                    "must exceed the box's min on every axis",
                ));
            }
        }
        for (i, p) in self.planes.iter().enumerate() {
            check_coordinates(&format!("planes[{i}].offset"), &[p.offset])?;
            let n = Vector3::from(p.normal);
            if !n.iter().all(|c| c.is_finite()) || n.norm() < 1e-9 {
                return Err(invalid(
                    format!("planes[{i}].normal"),
                    p.normal,
                    "must be a finite non-zero vector",
                ));
            }
        }
        Ok(())
    }

    /// The set an arm with `limits` executes as certified: the table, `eps_safe` and
    /// `keepout_boxes` with the controller's target box and step bound for that arm, each
    /// [`PROJECTION_INSIDE_CONTROLLER_M`] inside, so that no clamp after the projection changes
    /// a certified chunk, and the arm's tracking margin, which keeps the path it executes nearer
    /// `eps_safe`. Validated.
    pub fn for_arm(
        limits: &ArmLimits,
        table_z: f64,
        eps_safe: f64,
        keepout_boxes: Vec<KeepOutBox>,
    ) -> Result<Self, ProjectionError> {
        let inside = PROJECTION_INSIDE_CONTROLLER_M;
        let (min, max) = limits.controller_workspace_m();
        let set = SafetyConstraints {
            table_z,
            eps_safe,
            tracking_margin_m: limits.tracking_margin_m,
            workspace_min: Some(min.map(|v| v + inside)),
            workspace_max: Some(max.map(|v| v - inside)),
            max_step_m: Some([limits.controller_step_m() - inside; 3]),
            keepout_boxes,
            planes: Vec::new(),
        };
        set.validate()?;
        Ok(set)
    }

    /// The clearance the projection keeps the commanded fingertip path at: `eps_safe` plus the
    /// tracking margin.
    pub fn clearance_m(&self) -> f64 {
        self.eps_safe + self.tracking_margin_m
    }

    /// True when every constraint is axis-aligned, so the exact per-axis chain solver applies.
    pub fn is_axis_aligned(&self) -> bool {
        self.planes.is_empty()
    }
}
