"""The controller's final limits on every command, each with its margin (libfranka style). They
act after the safety projection, which keeps every chunk inside them (the core's
`SafetyConstraints.for_arm`), so they bite only on a chunk that should not have got this far.
The core owns the numbers: the arm's own clamps and the controller's margins inside them."""

import numpy as np

from gadp_stack.core import (
    ACTION_DIM,
    CONTROLLER_GRIPPER_CHANNEL_MAX,
    CONTROLLER_GRIPPER_CHANNEL_MIN,
    CONTROLLER_ROTATION_STEP_LIMIT_RAD,
    CONTROLLER_STEP_LIMIT_M,
    CONTROLLER_WORKSPACE_MAX_M,
    CONTROLLER_WORKSPACE_MIN_M,
)

# Largest translation one action may command per axis.
MAX_STEP_M = CONTROLLER_STEP_LIMIT_M
# The box the commanded TCP target stays in.
WORKSPACE_MIN_M = np.array(CONTROLLER_WORKSPACE_MIN_M)
WORKSPACE_MAX_M = np.array(CONTROLLER_WORKSPACE_MAX_M)
# Largest turn one action may command per rotation channel: inside the arm's own yaw step clamp
# (the emulator holds roll and pitch, a real arm may not).
MAX_ROTATION_STEP_RAD = CONTROLLER_ROTATION_STEP_LIMIT_RAD
# Gripper channels (open, close scores): the range the policy was trained on, with margin.
GRIPPER_CHANNEL_MIN = CONTROLLER_GRIPPER_CHANNEL_MIN
GRIPPER_CHANNEL_MAX = CONTROLLER_GRIPPER_CHANNEL_MAX


def clamp_action(
    action: np.ndarray, origin: np.ndarray, tcp_floor_z: float
) -> tuple[np.ndarray | None, bool]:
    """The action the arm may run from `origin`, and whether any limit changed it; None when it
    is not finite (it is then never sent)."""
    a = np.asarray(action, dtype=np.float64).copy()
    if a.shape != (ACTION_DIM,) or not np.all(np.isfinite(a)) or not np.all(np.isfinite(origin)):
        return None, True
    before = a.copy()
    a[:3] = np.clip(a[:3], -MAX_STEP_M, MAX_STEP_M)
    lo = np.maximum(WORKSPACE_MIN_M, [-np.inf, -np.inf, tcp_floor_z])
    goal = origin + a[:3]
    bounded = np.clip(goal, lo, WORKSPACE_MAX_M)
    a[:3] = np.where(bounded != goal, bounded - origin, a[:3])  # untouched axes keep their exact value
    a[3:6] = np.clip(a[3:6], -MAX_ROTATION_STEP_RAD, MAX_ROTATION_STEP_RAD)
    a[6:8] = np.clip(a[6:8], GRIPPER_CHANNEL_MIN, GRIPPER_CHANNEL_MAX)
    return a, bool(np.any(np.abs(a - before) > 1e-12))
