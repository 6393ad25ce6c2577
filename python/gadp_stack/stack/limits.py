"""The controller's final limits on every command, each with its margin (libfranka style). They
act after the safety projection, which keeps every chunk inside them (the core's
`SafetyConstraints.for_arm`), so they bite only on a chunk that should not have got this far.
The core owns the numbers: the cell arm's own clamps (its cell profile) and the controller's
margins inside them (`CellProfile.controller_limits()`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gadp_stack.core import (
    ACTION_DIM,
    CONTROLLER_GRIPPER_CHANNEL_MAX,
    CONTROLLER_GRIPPER_CHANNEL_MIN,
    CellProfile,
)


@dataclass(frozen=True)
class CommandBounds:
    """One cell's final bounds: the largest translation one action may command per axis, the box
    the commanded TCP target stays in, and the largest turn per rotation channel (inside the arm's
    own yaw step clamp: the emulator holds roll and pitch, a real arm may not). Gripper channels
    (open, close scores) stay in the range the policy was trained on, with margin, in every cell."""

    step_m: float
    workspace_min_m: tuple[float, float, float]
    workspace_max_m: tuple[float, float, float]
    rotation_step_rad: float

    @classmethod
    def of(cls, cell: CellProfile) -> CommandBounds:
        c = cell.controller_limits()
        return cls(c.step_m, c.workspace_min_m, c.workspace_max_m, c.rotation_step_rad)


def clamp_action(
    action: np.ndarray, origin: np.ndarray, tcp_floor_z: float, bounds: CommandBounds
) -> tuple[np.ndarray | None, bool]:
    """The action the arm may run from `origin`, and whether any limit changed it; None when it
    is not finite (it is then never sent)."""
    a = np.asarray(action, dtype=np.float64).copy()
    if a.shape != (ACTION_DIM,) or not np.all(np.isfinite(a)) or not np.all(np.isfinite(origin)):
        return None, True
    before = a.copy()
    a[:3] = np.clip(a[:3], -bounds.step_m, bounds.step_m)
    lo = np.maximum(bounds.workspace_min_m, [-np.inf, -np.inf, tcp_floor_z])
    goal = origin + a[:3]
    bounded = np.clip(goal, lo, bounds.workspace_max_m)
    a[:3] = np.where(bounded != goal, bounded - origin, a[:3])  # untouched axes keep their exact value
    turn = bounds.rotation_step_rad
    a[3:6] = np.clip(a[3:6], -turn, turn)
    a[6:8] = np.clip(a[6:8], CONTROLLER_GRIPPER_CHANNEL_MIN, CONTROLLER_GRIPPER_CHANNEL_MAX)
    return a, bool(np.any(np.abs(a - before) > 1e-12))
