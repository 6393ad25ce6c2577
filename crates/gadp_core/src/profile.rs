//! Gripper profiles: one YAML file per two-finger gripper, parsed into a typed struct,
//! validated as a whole before anyone may use it.

use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::document;
use crate::error::ProfileError;
use crate::limits::*;
use crate::mount::Mount;

/// The mechanical family of a gripper; the simulator builds each family differently.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum GripperKind {
    /// Franka hand with flexible fin-ray fingertips (soft contact); the base gripper G0.
    FinRay,
    /// Franka hand with rigid 3D-printed fingertips.
    PrintedFingertips,
    /// Robotiq 2F-85 adaptive gripper on an adapter flange.
    #[serde(rename = "robotiq_2f85")]
    Robotiq2f85,
}

/// Finger geometry the simulator needs to build the fingers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FingerGeometry {
    /// Length of one finger from the hand's finger joint to the fingertip end, in metres.
    #[schemars(range(min = FINGER_DIMENSION_MIN_M, max = TCP_LENGTH_MAX_M))]
    pub length_m: f64,
    /// Finger thickness along the closing direction, in metres.
    #[schemars(range(min = FINGER_DIMENSION_MIN_M, max = FINGER_DIMENSION_MAX_M))]
    pub thickness_m: f64,
    /// Contact pad extent along the finger (vertical when pointing down), in metres.
    #[schemars(range(min = FINGER_DIMENSION_MIN_M, max = FINGER_DIMENSION_MAX_M))]
    pub pad_length_m: f64,
    /// Contact pad extent across the finger, in metres.
    #[schemars(range(min = FINGER_DIMENSION_MIN_M, max = FINGER_DIMENSION_MAX_M))]
    pub pad_width_m: f64,
}

/// How far the hand reaches out from its tool axis, seen from above with the tool pointing down:
/// the keep-out boxes of the projection grow by these reaches, so that keeping one point out of
/// a grown box keeps the whole hand out of the box at any yaw. `gadp sim check` measures them on
/// the built hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HandReach {
    /// The farthest point of the fingers (and the links that carry them) from the tool axis at
    /// any opening, in metres; absent: as `finger` and the jaw give it (fingers built as boxes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = FINGER_DIMENSION_MIN_M, max = HAND_REACH_MAX_M))]
    pub finger_m: Option<f64>,
    /// The farthest point of the rest of the hand (its body, the adapter) from the tool axis, in
    /// metres.
    #[schemars(range(min = 0.0, max = HAND_REACH_MAX_M))]
    pub body_m: f64,
    /// How far that rest lies above the TCP (its lowest point), in metres.
    #[schemars(range(min = 0.0, max = TCP_LENGTH_MAX_M))]
    pub body_above_tcp_m: f64,
}

/// Where the mapping's numbers come from and how closely a simulator check must match them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// `nominal` (from drawings) or `measured` (mechanical measurement on the mounted gripper).
    #[serde(default = "Calibration::default_source")]
    pub source: CalibrationSource,
    /// Largest accepted difference between profile and measured geometry, in metres.
    #[serde(default = "Calibration::default_tolerance")]
    #[schemars(range(min = CALIBRATION_TOLERANCE_MIN_M, max = CALIBRATION_TOLERANCE_MAX_M))]
    pub tolerance_m: f64,
}

/// Origin of a profile's dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationSource {
    /// Taken from drawings or the paper's table.
    Nominal,
    /// Measured on the mounted gripper.
    Measured,
}

impl Calibration {
    fn default_source() -> CalibrationSource {
        CalibrationSource::Nominal
    }
    fn default_tolerance() -> f64 {
        0.001
    }
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration {
            source: Self::default_source(),
            tolerance_m: Self::default_tolerance(),
        }
    }
}

/// A validated two-finger gripper profile.
///
/// Lengths are in metres. The TCP (tool centre point) lies on the gripper's axis between the
/// pad centres; `tcp_length_m` is its distance from the arm's flange.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GripperProfile {
    /// Short identifier (`G0`, `robotiq-2f85`, ...): letters, digits, `_`, `-`, `.`.
    #[schemars(length(min = 1, max = PROFILE_NAME_MAX_LEN))]
    pub name: String,
    /// Mechanical family.
    pub kind: GripperKind,
    /// Free text for people.
    #[serde(default)]
    pub description: String,
    /// Flange-to-TCP length, in metres.
    #[schemars(range(min = TCP_LENGTH_MIN_M, max = TCP_LENGTH_MAX_M))]
    pub tcp_length_m: f64,
    /// Largest jaw opening, in metres.
    #[schemars(range(min = JAW_WIDTH_MAX_MIN_M, max = JAW_WIDTH_MAX_MAX_M))]
    pub max_width_m: f64,
    /// Smallest jaw opening (fully closed), in metres.
    #[schemars(range(min = 0.0, max = JAW_WIDTH_MAX_MAX_M))]
    pub min_width_m: f64,
    /// How far the lowest fingertip point reaches below the TCP when the gripper points down,
    /// in metres: the table constraint keeps *this* point above the table.
    #[schemars(range(min = 0.0, max = FINGERTIP_BELOW_TCP_MAX_M))]
    pub fingertip_below_tcp_m: f64,
    /// Finger geometry for the simulator.
    pub finger: FingerGeometry,
    /// The hand's reach from its tool axis (absent: the fingers' as `finger` and the jaw give
    /// it, `footprint_radius_m`, and the hand's body is not kept out of keep-out boxes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach: Option<HandReach>,
    /// How the hand sits on the flange (absent: straight, its TCP `tcp_length_m` along the
    /// flange axis and its jaw closing along G0's). The profile's other lengths are the hand's
    /// own, along its own axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount: Option<Mount>,
    /// Calibration provenance and tolerance.
    #[serde(default)]
    pub calibration: Calibration,
}

/// Placeholder file name used in errors for YAML parsed from a string.
pub const IN_MEMORY_SOURCE: &str = "<string>";

impl GripperProfile {
    /// Radius of the open fingers' footprint around the TCP seen from above, in metres: the
    /// stated `reach.finger_m`, else half the widest jaw plus a finger's thickness across the
    /// jaw, half a pad's width along it.
    pub fn footprint_radius_m(&self) -> f64 {
        match self.reach.as_ref().and_then(|r| r.finger_m) {
            Some(reach) => reach,
            None => (self.max_width_m / 2.0 + self.finger.thickness_m)
                .hypot(self.finger.pad_width_m / 2.0),
        }
    }

    /// The hand's body above the fingers as `(reach from the tool axis, height of its lowest
    /// point above the TCP)`, in metres, when the profile states it.
    pub fn body_footprint_m(&self) -> Option<(f64, f64)> {
        self.reach.as_ref().map(|r| (r.body_m, r.body_above_tcp_m))
    }

    /// The mount, when the hand does not sit straight.
    pub fn bent_mount(&self) -> Option<&Mount> {
        self.mount.as_ref().filter(|m| !m.is_straight())
    }

    /// The hand as the paper's mapping alone sees it (the mount ablation), or as it arrives on a
    /// flange held `flange_tilt_deg` from pointing down (a swap out of a tilted mount): a straight
    /// hand on the flange axis whose fingertip depth and reaches bound the hand's, measured from
    /// the point `tcp_length_m` along the flange axis. The open fingers are bounded by a cylinder
    /// of `footprint_radius_m` about the hand's axis down to the fingertips, the body by one of
    /// its reach from `body_above_tcp_m` up; a tilt `t` (the mount's and the flange's, added)
    /// lowers the cylinder's deepest point to `r sin t + (L + b) cos t` below the flange, and tilt
    /// and offset move it sideways by at most `(L + b) sin t + |offset|`. A straight hand on an
    /// untilted flange is itself.
    pub fn on_axis_bound(&self, flange_tilt_deg: f64) -> GripperProfile {
        let mount = self.bent_mount();
        if mount.is_none() && flange_tilt_deg == 0.0 {
            return self.clone();
        }
        let tilt = mount.map_or(0.0, |m| m.tilt_deg.abs()) + flange_tilt_deg.abs();
        let (sin, cos) = tilt.to_radians().sin_cos();
        let length = self.tcp_length_m;
        let radius = self.footprint_radius_m();
        let tips = length + self.fingertip_below_tcp_m;
        let off_axis = mount.map_or(0.0, |m| m.offset_m[0].hypot(m.offset_m[1]));
        let (body_m, body_above) = self
            .body_footprint_m()
            .unwrap_or((radius, self.tcp_length_m - self.finger.length_m));
        let body_low = length - body_above;
        GripperProfile {
            fingertip_below_tcp_m: radius * sin + tips * cos - length,
            reach: Some(HandReach {
                finger_m: Some(radius + tips * sin + off_axis),
                body_m: body_m + body_low * sin + off_axis,
                // Tilted far enough, the body's deepest edge could hang below the TCP: the bound
                // then keeps all of it out as fingers (its reach is the body's, the larger).
                body_above_tcp_m: (length - (body_m * sin + body_low * cos)).max(0.0),
            }),
            mount: None,
            ..self.clone()
        }
    }

    /// Reads, parses and validates a profile file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ProfileError> {
        document::load(path.as_ref(), Self::broken_rule).map_err(ProfileError::from)
    }

    /// Parses and validates profile YAML; `source` names it in errors.
    pub fn from_yaml_str(text: &str, source: &str) -> Result<Self, ProfileError> {
        document::parse(text, source, Self::broken_rule).map_err(ProfileError::from)
    }

    fn broken_rule(&self) -> Result<(), document::Broken> {
        self.validate()
            .map_err(|v| (v.field.to_string(), v.value, v.reason))
    }

    /// Checks every rule; the first broken rule is returned.
    pub fn validate(&self) -> Result<(), RuleViolation> {
        check_name(&self.name)?;
        let lengths: [(&'static str, f64, f64, f64); 9] = [
            (
                "tcp_length_m",
                self.tcp_length_m,
                TCP_LENGTH_MIN_M,
                TCP_LENGTH_MAX_M,
            ),
            (
                "max_width_m",
                self.max_width_m,
                JAW_WIDTH_MAX_MIN_M,
                JAW_WIDTH_MAX_MAX_M,
            ),
            ("min_width_m", self.min_width_m, 0.0, JAW_WIDTH_MAX_MAX_M),
            (
                "fingertip_below_tcp_m",
                self.fingertip_below_tcp_m,
                0.0,
                FINGERTIP_BELOW_TCP_MAX_M,
            ),
            (
                "finger.length_m",
                self.finger.length_m,
                FINGER_DIMENSION_MIN_M,
                TCP_LENGTH_MAX_M,
            ),
            (
                "finger.thickness_m",
                self.finger.thickness_m,
                FINGER_DIMENSION_MIN_M,
                FINGER_DIMENSION_MAX_M,
            ),
            (
                "finger.pad_length_m",
                self.finger.pad_length_m,
                FINGER_DIMENSION_MIN_M,
                FINGER_DIMENSION_MAX_M,
            ),
            (
                "finger.pad_width_m",
                self.finger.pad_width_m,
                FINGER_DIMENSION_MIN_M,
                FINGER_DIMENSION_MAX_M,
            ),
            (
                "calibration.tolerance_m",
                self.calibration.tolerance_m,
                CALIBRATION_TOLERANCE_MIN_M,
                CALIBRATION_TOLERANCE_MAX_M,
            ),
        ];
        for (field, value, min, max) in lengths {
            check_range(field, value, min, max)?;
        }
        if let Some(reach) = &self.reach {
            self.check_reach(reach)?;
        }
        if let Some((field, value, reason)) = self.mount.as_ref().and_then(Mount::broken_rule) {
            return Err(RuleViolation::new(field, value, reason));
        }
        if self.min_width_m >= self.max_width_m {
            return Err(RuleViolation::new(
                "min_width_m",
                self.min_width_m,
                format!("must be below max_width_m = {}", self.max_width_m),
            ));
        }
        if self.finger.length_m >= self.tcp_length_m {
            return Err(RuleViolation::new(
                "finger.length_m",
                self.finger.length_m,
                format!(
                    "a finger must be shorter than tcp_length_m = {}",
                    self.tcp_length_m
                ),
            ));
        }
        if self.fingertip_below_tcp_m > self.finger.pad_length_m {
            return Err(RuleViolation::new(
                "fingertip_below_tcp_m",
                self.fingertip_below_tcp_m,
                format!(
                    "the TCP lies on the pads, so the fingertip cannot reach further below it than \
                     finger.pad_length_m = {}",
                    self.finger.pad_length_m
                ),
            ));
        }
        Ok(())
    }

    fn check_reach(&self, reach: &HandReach) -> Result<(), RuleViolation> {
        check_range("reach.body_m", reach.body_m, 0.0, HAND_REACH_MAX_M)?;
        check_range(
            "reach.body_above_tcp_m",
            reach.body_above_tcp_m,
            0.0,
            TCP_LENGTH_MAX_M,
        )?;
        if reach.body_above_tcp_m > self.tcp_length_m {
            return Err(RuleViolation::new(
                "reach.body_above_tcp_m",
                reach.body_above_tcp_m,
                format!(
                    "the hand's body ends at the flange, tcp_length_m = {} above the TCP",
                    self.tcp_length_m
                ),
            ));
        }
        let Some(finger) = reach.finger_m else {
            return Ok(());
        };
        check_range(
            "reach.finger_m",
            finger,
            FINGER_DIMENSION_MIN_M,
            HAND_REACH_MAX_M,
        )?;
        // The open fingers' outer faces stand half the opening plus a finger's thickness out.
        let outer = self.max_width_m / 2.0 + self.finger.thickness_m;
        if finger < outer {
            return Err(RuleViolation::new(
                "reach.finger_m",
                finger,
                format!(
                    "the open fingers' outer faces stand max_width_m / 2 + finger.thickness_m \
                     = {outer} from the tool axis"
                ),
            ));
        }
        Ok(())
    }

    /// A stable id of this exact profile content: `name@` + 16 hex digits of a hash of the
    /// canonical JSON form. Two files with the same name but different numbers get different
    /// ids, so a chunk computed for one is never executed with the other.
    pub fn id(&self) -> String {
        let canonical = serde_json::to_string(self).expect("a validated profile always serialises");
        format!("{}@{}", self.name, content_hash(&canonical))
    }
}

/// One broken validation rule, before the file name is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleViolation {
    /// Dotted path of the field.
    pub field: &'static str,
    /// The refused value, formatted.
    pub value: String,
    /// The rule.
    pub reason: String,
}

impl RuleViolation {
    fn new(field: &'static str, value: impl std::fmt::Display, reason: String) -> Self {
        RuleViolation {
            field,
            value: value.to_string(),
            reason,
        }
    }
}

fn check_range(field: &'static str, value: f64, min: f64, max: f64) -> Result<(), RuleViolation> {
    if !value.is_finite() {
        return Err(RuleViolation::new(
            field,
            value,
            "must be a finite number".into(),
        ));
    }
    if value < min || value > max {
        return Err(RuleViolation::new(
            field,
            value,
            format!("must lie in [{min}, {max}] m"),
        ));
    }
    Ok(())
}

fn check_name(name: &str) -> Result<(), RuleViolation> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if name.is_empty() || name.len() > PROFILE_NAME_MAX_LEN || !name.chars().all(allowed) {
        return Err(RuleViolation::new(
            "name",
            format!("{name:?}"),
            format!(
                "must be 1-{PROFILE_NAME_MAX_LEN} characters of letters, digits, '_', '-', '.'"
            ),
        ));
    }
    Ok(())
}

/// 16 hex digits of a hash of `canonical`: a content id's suffix.
pub(crate) fn content_hash(canonical: &str) -> String {
    format!("{:016x}", content_hash_u64(canonical))
}

/// The same hash as a number.
pub(crate) fn content_hash_u64(canonical: &str) -> u64 {
    fnv1a64(canonical.as_bytes())
}

/// FNV-1a, 64 bit: stable across runs and platforms, unlike std's randomly seeded hasher.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The JSON schema of the profile format, as committed under `configs/schema/`.
pub fn profile_json_schema() -> String {
    let schema = schemars::schema_for!(GripperProfile);
    serde_json::to_string_pretty(&schema).expect("a schema always serialises") + "\n"
}
