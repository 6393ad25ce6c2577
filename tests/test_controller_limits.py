"""The controller's final limits come from the core (the cell's arm, less the controller's margins)
and sit inside the arm's own clamps, so a command the controller lets through is never one the arm
would change."""

from __future__ import annotations

import numpy as np

from gadp_stack.cell_profile import default_cell, spec_of
from gadp_stack.core import CONTROLLER_GRIPPER_CHANNEL_MAX, CONTROLLER_GRIPPER_CHANNEL_MIN
from gadp_stack.stack import limits

CELL = default_cell()
ARM = spec_of(CELL).arm.limits
BOUNDS = limits.CommandBounds.of(CELL)


def test_the_controller_limits_are_the_core_s():
    core = CELL.controller_limits()
    assert BOUNDS.rotation_step_rad == core.rotation_step_rad
    assert BOUNDS.step_m == core.step_m
    assert (BOUNDS.workspace_min_m, BOUNDS.workspace_max_m) == (core.workspace_min_m, core.workspace_max_m)
    assert (core.gripper_channel_min, core.gripper_channel_max) == (
        CONTROLLER_GRIPPER_CHANNEL_MIN,
        CONTROLLER_GRIPPER_CHANNEL_MAX,
    )


def test_the_controller_limits_sit_inside_the_arm_s():
    assert 0.0 < BOUNDS.step_m < ARM.step_m
    assert 0.0 < BOUNDS.rotation_step_rad < ARM.yaw_step_rad
    assert np.all(np.array(ARM.target_min_m) < BOUNDS.workspace_min_m)
    assert np.all(np.array(BOUNDS.workspace_min_m) < BOUNDS.workspace_max_m)
    assert np.all(np.array(BOUNDS.workspace_max_m) < np.array(ARM.target_max_m))
    # The arm bounds neither gripper score; the controller keeps both around the trained 0..1.
    assert CONTROLLER_GRIPPER_CHANNEL_MIN < 0.0 and CONTROLLER_GRIPPER_CHANNEL_MAX > 1.0


def test_a_runaway_turn_is_clamped_inside_the_arm_s_yaw_step():
    origin = np.array([0.5, 0.0, 0.2])
    wild = np.array([0.0, 0.0, 0.0, -1.0, 1.0, 0.5, 2.0, -2.0])
    action, changed = limits.clamp_action(wild, origin, 0.0, BOUNDS)
    assert changed and np.all(np.abs(action[3:6]) < ARM.yaw_step_rad)
    assert action[6:8].tolist() == [CONTROLLER_GRIPPER_CHANNEL_MAX, CONTROLLER_GRIPPER_CHANNEL_MIN]
