//! The cell's two cameras (a fixed depth camera looking at the table, a wrist RGB-D camera on
//! the flange) and the box the point cloud is cropped to.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::limits::*;
use crate::rules::{check_unit_quaternion, each_in_range, in_range, ordered, Checked, Violation};

/// The fixed camera: a pinhole at `position_m` looking at `target_m` (cell frame, image up
/// towards +z).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrontCamera {
    /// Optical centre, in metres.
    pub position_m: [f64; 3],
    /// A point on the optical axis, in metres.
    pub target_m: [f64; 3],
    /// Vertical field of view, in degrees.
    #[schemars(range(min = CAMERA_FOVY_MIN_DEG, max = CAMERA_FOVY_MAX_DEG))]
    pub fovy_deg: f64,
    /// Image height and width, in pixels.
    pub size_px: [u32; 2],
}

/// The wrist camera, fixed to the arm's flange (flange frame: z along the tool).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WristCamera {
    /// Optical centre in the flange frame, in metres.
    pub position_m: [f64; 3],
    /// Orientation in the flange frame, a unit quaternion (w, x, y, z); the camera looks along
    /// its own -z.
    pub quat_wxyz: [f64; 4],
    /// Vertical field of view, in degrees.
    #[schemars(range(min = CAMERA_FOVY_MIN_DEG, max = CAMERA_FOVY_MAX_DEG))]
    pub fovy_deg: f64,
    /// Image height and width, in pixels.
    pub size_px: [u32; 2],
}

/// Both cameras and the point cloud's crop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Cameras {
    /// The fixed depth camera (the paper's D455).
    pub front: FrontCamera,
    /// The wrist RGB-D camera (the paper's Kinect).
    pub wrist: WristCamera,
    /// Lower corner of the box the policy's points are kept in, in metres (its z above the
    /// table drops the table's own plane).
    pub crop_min_m: [f64; 3],
    /// Upper corner of that box, in metres.
    pub crop_max_m: [f64; 3],
}

fn check_size(field: &str, size: [u32; 2]) -> Checked {
    let [h, w] = size;
    let (lo, hi_h, hi_w) = (IMAGE_SIDE_MIN_PX, IMAGE_HEIGHT_MAX_PX, IMAGE_WIDTH_MAX_PX);
    if !(lo..=hi_h).contains(&h) || !(lo..=hi_w).contains(&w) {
        return Err(Violation::new(
            field,
            size,
            format!("must be [height, width] within {lo}..{hi_h} x {lo}..{hi_w} pixels"),
        ));
    }
    Ok(())
}

impl Cameras {
    pub(crate) fn validate(&self) -> Checked {
        let c = COORDINATE_LIMIT_M;
        let (f, w) = (&self.front, &self.wrist);
        each_in_range("cameras.front.position_m", &f.position_m, -c, c, "m")?;
        each_in_range("cameras.front.target_m", &f.target_m, -c, c, "m")?;
        let axis: Vec<f64> = (0..3).map(|a| f.target_m[a] - f.position_m[a]).collect();
        let length = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
        if length < CAMERA_AXIS_MIN_M {
            return Err(Violation::new(
                "cameras.front.target_m",
                f.target_m,
                format!("must lie at least {CAMERA_AXIS_MIN_M} m from position_m"),
            ));
        }
        // Image up is towards +z: a camera looking straight up or down has no such direction.
        if (axis[0].hypot(axis[1]) / length) < CAMERA_AXIS_MIN_TILT {
            return Err(Violation::new(
                "cameras.front.target_m",
                f.target_m,
                "must not lie straight above or below position_m (image up is towards +z)",
            ));
        }
        let (lo, hi) = (CAMERA_FOVY_MIN_DEG, CAMERA_FOVY_MAX_DEG);
        in_range("cameras.front.fovy_deg", f.fovy_deg, lo, hi, "degrees")?;
        check_size("cameras.front.size_px", f.size_px)?;
        each_in_range("cameras.wrist.position_m", &w.position_m, -1.0, 1.0, "m")?;
        check_unit_quaternion("cameras.wrist.quat_wxyz", &w.quat_wxyz)?;
        in_range("cameras.wrist.fovy_deg", w.fovy_deg, lo, hi, "degrees")?;
        check_size("cameras.wrist.size_px", w.size_px)?;
        each_in_range("cameras.crop_min_m", &self.crop_min_m, -c, c, "m")?;
        each_in_range("cameras.crop_max_m", &self.crop_max_m, -c, c, "m")?;
        ordered("cameras.crop_max_m", &self.crop_min_m, &self.crop_max_m)?;
        if self.crop_min_m[2] <= 0.0 {
            return Err(Violation::new(
                "cameras.crop_min_m",
                self.crop_min_m,
                "its z must lie above the table's top (z = 0), or the table's plane fills it",
            ));
        }
        Ok(())
    }
}
