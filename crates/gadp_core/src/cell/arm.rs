//! The arm of a cell: which packaged model, where it stands, its home posture, its joint servos
//! and the clamps it applies to every action (the controller's final check keeps inside them).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::limits::*;
use crate::rules::{check_unit_quaternion, each_in_range, in_range, ordered, Checked, Violation};

/// An arm model the emulator can build from packaged assets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ArmModel {
    /// Franka Emika Panda (MuJoCo Menagerie's model), 7 joints.
    FrankaPanda,
    /// KUKA LBR iiwa 7 R800 (robosuite's model), 7 joints.
    KukaIiwa7,
    /// Kinova Gen3 (robosuite's model), 7 joints.
    KinovaGen3,
}

impl ArmModel {
    /// Number of arm joints (the servo and posture vectors' length).
    pub fn joints(self) -> usize {
        match self {
            ArmModel::FrankaPanda | ArmModel::KukaIiwa7 | ArmModel::KinovaGen3 => 7,
        }
    }
}

/// Joint position servos: torque = kp (q_target - q) - kv qdot, clipped to the force limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Servo {
    /// Position gain per joint, in N m / rad.
    pub kp: Vec<f64>,
    /// Velocity gain as a fraction of the position gain, in s.
    #[schemars(range(min = SERVO_KV_PER_KP_MIN_S, max = SERVO_KV_PER_KP_MAX_S))]
    pub kv_per_kp: f64,
    /// Torque limit per joint, in N m.
    pub force_limit_nm: Vec<f64>,
}

/// The clamps the arm applies to every action, and how closely it tracks a commanded path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmLimits {
    /// Largest TCP displacement per action along each axis, in metres.
    #[schemars(range(min = ARM_STEP_LIMIT_MIN_M, max = ARM_STEP_LIMIT_MAX_M))]
    pub step_m: f64,
    /// Largest turn of the tool about its downward axis per action, in radians.
    #[schemars(range(min = ARM_YAW_STEP_LIMIT_MIN_RAD, max = ARM_YAW_STEP_LIMIT_MAX_RAD))]
    pub yaw_step_rad: f64,
    /// Largest turn of the tool from its home orientation, in radians.
    #[schemars(range(min = 0.0, max = std::f64::consts::PI))]
    pub yaw_rad: f64,
    /// Lower corner of the box the commanded TCP target stays in (cell frame), in metres.
    pub target_min_m: [f64; 3],
    /// Upper corner of that box, in metres.
    pub target_max_m: [f64; 3],
    /// How far the executed fingertip path passes below the commanded one, measured on this
    /// arm, in metres: the projection keeps the commanded path this much higher.
    #[schemars(range(min = 0.0, max = TRACKING_MARGIN_MAX_M))]
    pub tracking_margin_m: f64,
}

impl ArmLimits {
    /// The controller's largest step per axis: the arm's, less the controller's margin.
    pub fn controller_step_m(&self) -> f64 {
        self.step_m * CONTROLLER_STEP_MARGIN
    }

    /// The controller's largest turn per rotation channel and action.
    pub fn controller_rotation_step_rad(&self) -> f64 {
        self.yaw_step_rad * CONTROLLER_ROTATION_STEP_MARGIN
    }

    /// The controller's target box `(min, max)`: the arm's, shrunk by the controller's margin.
    pub fn controller_workspace_m(&self) -> ([f64; 3], [f64; 3]) {
        let m = CONTROLLER_WORKSPACE_MARGIN_M;
        (
            self.target_min_m.map(|v| v + m),
            self.target_max_m.map(|v| v - m),
        )
    }

    /// Checks every clamp; the first broken rule is returned.
    pub fn validate(&self) -> Checked {
        in_range(
            "arm.limits.step_m",
            self.step_m,
            ARM_STEP_LIMIT_MIN_M,
            ARM_STEP_LIMIT_MAX_M,
            "m",
        )?;
        in_range(
            "arm.limits.yaw_step_rad",
            self.yaw_step_rad,
            ARM_YAW_STEP_LIMIT_MIN_RAD,
            ARM_YAW_STEP_LIMIT_MAX_RAD,
            "rad",
        )?;
        in_range(
            "arm.limits.yaw_rad",
            self.yaw_rad,
            0.0,
            std::f64::consts::PI,
            "rad",
        )?;
        let c = COORDINATE_LIMIT_M;
        each_in_range("arm.limits.target_min_m", &self.target_min_m, -c, c, "m")?;
        each_in_range("arm.limits.target_max_m", &self.target_max_m, -c, c, "m")?;
        // The controller's box lies its margin inside on each side: the arm's must be wider.
        let room: Vec<f64> = self
            .target_min_m
            .iter()
            .map(|v| v + 2.0 * CONTROLLER_WORKSPACE_MARGIN_M)
            .collect();
        ordered("arm.limits.target_max_m", &room, &self.target_max_m)?;
        in_range(
            "arm.limits.tracking_margin_m",
            self.tracking_margin_m,
            0.0,
            TRACKING_MARGIN_MAX_M,
            "m",
        )
    }
}

/// The arm of a cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// Which packaged model the emulator builds.
    pub model: ArmModel,
    /// Where the arm's base stands in the cell frame (table top at z = 0), in metres.
    pub base_xyz_m: [f64; 3],
    /// The base's turn about the vertical, in radians.
    pub base_yaw_rad: f64,
    /// Joint posture at home, in radians; the base gripper's TCP then lies at `home_tcp_m`.
    pub home_joints_rad: Vec<f64>,
    /// Where the base gripper G0's TCP lies at home (cell frame), in metres: the
    /// demonstrations' start, which the policy's first observation is measured from.
    pub home_tcp_m: [f64; 3],
    /// The flange's orientation at home (cell frame), a unit quaternion (w, x, y, z): the tool
    /// pointing down and the jaw turned as in the demonstrations, so that the wrist camera sees
    /// what it saw there.
    pub home_tool_quat_wxyz: [f64; 4],
    /// Joint speed limits, in rad/s (the datasheet's): the IK keeps each joint under this less
    /// the controller's margin.
    pub joint_speed_limit_rad_s: Vec<f64>,
    /// Joint servos.
    pub servo: Servo,
    /// The arm's action clamps and tracking margin.
    pub limits: ArmLimits,
}

impl ArmSpec {
    pub(crate) fn validate(&self) -> Checked {
        let c = COORDINATE_LIMIT_M;
        each_in_range("arm.base_xyz_m", &self.base_xyz_m, -c, c, "m")?;
        let pi = std::f64::consts::PI;
        in_range("arm.base_yaw_rad", self.base_yaw_rad, -pi, pi, "rad")?;
        let n = self.model.joints();
        self.check_len("arm.home_joints_rad", &self.home_joints_rad, n)?;
        each_in_range(
            "arm.home_joints_rad",
            &self.home_joints_rad,
            -JOINT_ANGLE_MAX_RAD,
            JOINT_ANGLE_MAX_RAD,
            "rad",
        )?;
        each_in_range("arm.home_tcp_m", &self.home_tcp_m, -c, c, "m")?;
        check_unit_quaternion("arm.home_tool_quat_wxyz", &self.home_tool_quat_wxyz)?;
        self.check_len(
            "arm.joint_speed_limit_rad_s",
            &self.joint_speed_limit_rad_s,
            n,
        )?;
        each_in_range(
            "arm.joint_speed_limit_rad_s",
            &self.joint_speed_limit_rad_s,
            JOINT_SPEED_MIN_RAD_S,
            JOINT_SPEED_MAX_RAD_S,
            "rad/s",
        )?;
        self.check_len("arm.servo.kp", &self.servo.kp, n)?;
        each_in_range(
            "arm.servo.kp",
            &self.servo.kp,
            SERVO_KP_MIN,
            SERVO_KP_MAX,
            "N m/rad",
        )?;
        in_range(
            "arm.servo.kv_per_kp",
            self.servo.kv_per_kp,
            SERVO_KV_PER_KP_MIN_S,
            SERVO_KV_PER_KP_MAX_S,
            "s",
        )?;
        self.check_len("arm.servo.force_limit_nm", &self.servo.force_limit_nm, n)?;
        each_in_range(
            "arm.servo.force_limit_nm",
            &self.servo.force_limit_nm,
            JOINT_TORQUE_MIN_NM,
            JOINT_TORQUE_MAX_NM,
            "N m",
        )?;
        self.limits.validate()?;
        let (lo, hi) = (&self.limits.target_min_m, &self.limits.target_max_m);
        if (0..3).any(|a| self.home_tcp_m[a] < lo[a] || self.home_tcp_m[a] > hi[a]) {
            return Err(Violation::new(
                "arm.home_tcp_m",
                self.home_tcp_m,
                format!("must lie inside the arm's target box {lo:?}..{hi:?}"),
            ));
        }
        Ok(())
    }

    fn check_len(&self, field: &str, values: &[f64], n: usize) -> Checked {
        if values.len() != n {
            return Err(Violation::new(
                field,
                values,
                format!("must hold {n} values, one per joint of {:?}", self.model),
            ));
        }
        Ok(())
    }
}
