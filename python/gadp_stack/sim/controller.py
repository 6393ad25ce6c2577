"""Cartesian control of the Panda: damped least-squares IK of the TCP site on the *commanded*
joint positions, fixed tool-down orientation, a weak nullspace pull to the home posture, joint
position servos with velocity feed-forward.

Each relative action moves the commanded TCP target from the previous commanded target (not the
measured TCP, which would make the wrist fight contacts) along a smooth cosine profile over the
action period; the servo runs at 100 Hz on 500 Hz physics.
"""

from __future__ import annotations

import mujoco
import numpy as np

from gadp_stack.cell_profile import Arm

IK_DAMPING = 0.05
NULLSPACE_GAIN = 0.05
# The IK keeps each joint under this fraction of the arm's speed limit (its cell profile's).
JOINT_SPEED_MARGIN = 0.9
# Commanded joint positions stay this far inside the joint ranges (rad).
JOINT_RANGE_MARGIN_RAD = 0.02
_DAMPING_6 = IK_DAMPING**2 * np.eye(6)
_EYE_7 = np.eye(7)


def orientation_error(current: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """Small-angle rotation (world frame) taking `current` to `desired` (3x3 matrices)."""
    a, b = current, desired  # sum over columns i of a[:, i] x b[:, i], written out (np.cross is slow at 3x3)
    return 0.5 * np.array(
        [
            a[1] @ b[2] - a[2] @ b[1],
            a[2] @ b[0] - a[0] @ b[2],
            a[0] @ b[1] - a[1] @ b[0],
        ]
    )


class CartesianController:
    """Servo-rate IK from a TCP target to joint position commands."""

    def __init__(self, model: mujoco.MjModel, tcp_site: str, arm: Arm) -> None:
        self.model = model
        self.site_id = model.site(tcp_site).id
        self.kin = mujoco.MjData(model)
        # The arm's home posture, and the posture the nullspace pulls to (a bent mount's turned home).
        self.arm_home_q = np.asarray(arm.home_joints_rad, dtype=float)
        self.home_q = self.arm_home_q.copy()
        self.joint_speed_limit = np.array(arm.joint_speed_limit_rad_s) * JOINT_SPEED_MARGIN
        # The joint servos damp with kv = kp * kv_per_kp: a position servo lags by that times the
        # velocity, which the command leads by.
        self.servo_lag_s = arm.servo.kv_per_kp
        # A continuous joint (no range) is bounded by nothing.
        limited = model.jnt_limited[:7].astype(bool)
        self.q_range = np.where(limited[:, None], model.jnt_range[:7], [-np.inf, np.inf])
        self.jacp = np.zeros((3, model.nv))
        self.jacr = np.zeros((3, model.nv))
        self.q_des = self.home_q.copy()
        self.orientation = np.eye(3)

    def reset(self, q: np.ndarray) -> None:
        """Starts commanding from joint positions `q`, keeping the TCP orientation they give."""
        self.q_des = np.array(q[:7], dtype=float)
        self.orientation = self.site_pose(self.q_des)[1]

    def site_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.kin.qpos[:7] = q
        mujoco.mj_kinematics(self.model, self.kin)
        return self.kin.site_xpos[self.site_id].copy(), self.kin.site_xmat[self.site_id].reshape(3, 3).copy()

    def commanded_tcp(self) -> np.ndarray:
        return self.site_pose(self.q_des)[0]

    def servo(self, target: np.ndarray, dt: float) -> np.ndarray:
        """One servo tick towards `target`; returns the 7 arm actuator commands."""
        pos, rot = self.site_pose(self.q_des)
        mujoco.mj_comPos(self.model, self.kin)
        mujoco.mj_jacSite(self.model, self.kin, self.jacp, self.jacr, self.site_id)
        jac = np.vstack([self.jacp[:, :7], self.jacr[:, :7]])
        err = np.concatenate([target - pos, orientation_error(rot, self.orientation)])
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + _DAMPING_6)  # damped pseudo-inverse, one 6x6 inverse
        dq = pinv @ err + (_EYE_7 - pinv @ jac) @ (NULLSPACE_GAIN * (self.home_q - self.q_des))
        dq = np.clip(dq, -self.joint_speed_limit * dt, self.joint_speed_limit * dt)
        q_new = np.clip(
            self.q_des + dq,
            self.q_range[:, 0] + JOINT_RANGE_MARGIN_RAD,
            self.q_range[:, 1] - JOINT_RANGE_MARGIN_RAD,
        )
        qdot = (q_new - self.q_des) / dt
        self.q_des = q_new
        return q_new + self.servo_lag_s * qdot
