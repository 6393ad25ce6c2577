"""Motion: how an action becomes a TCP goal and a tool turn, the servo command, the start pose's
kinematic IK and the open jaw's joint posture."""

from __future__ import annotations

import mujoco
import numpy as np

from gadp_stack.cell_profile import ArmLimits
from gadp_stack.core import ACTION_DIM
from gadp_stack.sim.controller import JOINT_RANGE_MARGIN_RAD, CartesianController
from gadp_stack.sim.grippers import GripperBuild

# Re-base the commanded target on the measured TCP when they drift this far apart (m).
RESYNC_DISTANCE_M = 0.01
# Randomised demonstration starts: TCP offset from the home pose (m). The z range is wider than
# x, y: the shipped checkpoint's demonstrations were collected while every gripper started from
# one joint posture, its TCP up to 7 cm above or 6 cm below G0's (TCP lengths 13 to 26 cm).
START_OFFSET_MIN_M = np.array([-0.05, -0.05, -0.06])
START_OFFSET_MAX_M = np.array([0.05, 0.05, 0.08])
START_IK_ITERATIONS = 80


def checked_action(action: np.ndarray) -> np.ndarray:
    """The action as floats, refused before it reaches a motor unless `(ACTION_DIM,)` and finite."""
    a = np.asarray(action, dtype=float)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"action must have shape ({ACTION_DIM},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action {a.tolist()} is not finite: refused before it reaches a motor")
    return a


def yaw_goal(a: np.ndarray, yaw_start: float, tool_yaw: bool, limits: ArmLimits) -> float:
    """The tool's yaw at the action's end: turned by a[5] within the cell arm's clamps when `tool_yaw`.
    Roll and pitch (a[3:5]) are accepted but held: the tool keeps pointing down, as in the
    reference implementation; the yaw too unless `tool_yaw`."""
    if not tool_yaw:
        return yaw_start
    step = np.clip(a[5], -limits.yaw_step_rad, limits.yaw_step_rad)
    return float(np.clip(yaw_start + step, -limits.yaw_rad, limits.yaw_rad))


def tcp_goal(start: np.ndarray, a: np.ndarray, limits: ArmLimits) -> np.ndarray:
    """Where the action's translation leads from `start`, clamped per axis and to the target box
    (the cell arm's own clamps)."""
    delta = np.clip(a[:3], -limits.step_m, limits.step_m)
    return np.clip(start + delta, np.array(limits.target_min_m), np.array(limits.target_max_m))


def smooth_fraction(k: int, ticks: int) -> float:
    """How far along the action servo tick `k` of `ticks` is (cosine-eased, 0 to 1)."""
    return 0.5 - 0.5 * np.cos(np.pi * k / ticks)


def tool_orientation(yaw: float, home: np.ndarray) -> np.ndarray:
    """The tool `yaw` rad about the vertical from its `home` orientation."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ home


def planning_origin(target: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """The commanded TCP target, or the measured TCP when the two drifted apart by more than
    `RESYNC_DISTANCE_M` (e.g. blocked by a contact)."""
    if np.linalg.norm(target - measured) > RESYNC_DISTANCE_M:
        return measured.copy()
    return target.copy()


def servo_command(controller: CartesianController, target: np.ndarray, dt: float) -> np.ndarray:
    """The joint command of one servo tick towards `target`; a non-finite one is refused."""
    ctrl = controller.servo(target, dt)
    if not np.all(np.isfinite(ctrl)):
        raise FloatingPointError("non-finite joint command refused")
    return ctrl


def ik_to_offset(
    controller: CartesianController, m: mujoco.MjModel, d: mujoco.MjData, offset: np.ndarray
) -> None:
    """Moves the arm kinematically (before any physics step) to the commanded TCP plus `offset`."""
    target = controller.commanded_tcp() + offset
    for _ in range(START_IK_ITERATIONS):
        controller.servo(target, 0.05)
    d.qpos[:7] = controller.q_des
    mujoco.mj_forward(m, d)
    controller.reset(d.qpos[:7])


class MountUnreachableError(ValueError):
    """The arm cannot hold a bent mount's TCP frame as G0's at the start pose (a joint at its
    range): the profile's mount asks for a rotation this arm's wrist does not have. Raised where
    the emulator resets (so `gadp eval` refuses the gripper before any episode, and `gadp sim
    check` reports it); the message names the hand."""


# A start pose whose orientation or position the IK leaves further off than this is refused.
START_IK_TURN_TOLERANCE_RAD = 1e-3
START_IK_POSITION_TOLERANCE_M = 1e-3


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle of the rotation taking `a` to `b` (rad, 0 to pi): the IK's small-angle error
    vanishes again at pi, so it cannot tell a half turn from none."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


def turned_home(controller: CartesianController, orientation: np.ndarray, clock_rad: float) -> np.ndarray:
    """The arm's home posture with its last joint (the flange axis) turned back by a mount's
    clocking, whichever way leaves the controlled TCP frame nearer `orientation` (by the whole
    angle: the IK's small-angle error vanishes again at a half turn). The IK alone would spread
    the turn over the arm's other joints, and a nullspace pull to the unturned home would keep
    twisting them: this posture is a bent mount's nullspace home, a function of the arm and the
    mount only, so every episode and every swap into the mount pulls alike."""
    low, high = controller.q_range[6] + [JOINT_RANGE_MARGIN_RAD, -JOINT_RANGE_MARGIN_RAD]
    candidates = []
    for turn in (clock_rad, -clock_rad):
        q = controller.arm_home_q.copy()
        q[6] = np.clip(q[6] + turn, low, high)
        candidates.append((rotation_angle(controller.site_pose(q)[1], orientation), q))
    return min(candidates, key=lambda c: c[0])[1]


def ik_to_pose(
    controller: CartesianController,
    m: mujoco.MjModel,
    d: mujoco.MjData,
    offset: np.ndarray,
    orientation: np.ndarray,
    clock_rad: float,
    hand: str,
) -> None:
    """`ik_to_offset` with the controlled TCP frame turned to `orientation` (a bent mount's
    compensation), from the mount's `turned_home`, which becomes the nullspace home. Refuses a
    pose the arm's joints do not reach (`MountUnreachableError`, naming `hand`)."""
    target = controller.commanded_tcp() + offset
    controller.home_q = turned_home(controller, orientation, clock_rad)
    d.qpos[:7] = controller.home_q
    mujoco.mj_forward(m, d)
    controller.reset(d.qpos[:7])
    controller.orientation = orientation
    ik_to_offset(controller, m, d, target - controller.commanded_tcp())
    pos, rot = controller.site_pose(controller.q_des)
    turn = rotation_angle(rot, orientation)
    miss = float(np.linalg.norm(pos - target))
    if turn > START_IK_TURN_TOLERANCE_RAD or miss > START_IK_POSITION_TOLERANCE_M:
        raise MountUnreachableError(
            f"{hand}: the arm cannot hold the mounted TCP as G0's at the start: {np.degrees(turn):.2f} deg "
            f"and {1e3 * miss:.1f} mm off after the IK (joints {np.round(controller.q_des, 3).tolist()})"
        )
    controller.orientation = orientation.copy()  # the IK's reset took the reached one


def open_fingers(m: mujoco.MjModel, d: mujoco.MjData, gripper: GripperBuild) -> None:
    """Puts the finger joints where the open jaw has them."""
    for j in range(m.njnt):
        name = m.joint(j).name
        if name.startswith("gripper/") and int(m.jnt_type[j]) in (
            int(mujoco.mjtJoint.mjJNT_SLIDE),
            int(mujoco.mjtJoint.mjJNT_HINGE),
        ):
            lo, hi = m.jnt_range[j]
            d.qpos[m.jnt_qposadr[j]] = hi if gripper.open_at_joint_upper else 0.0
