"""The controller's final limits come from the core and sit inside the arm's own clamps, so a
command the controller lets through is never one the arm would change."""

from __future__ import annotations

import numpy as np

from gadp_stack.core import (
    ARM_STEP_LIMIT_M,
    ARM_TARGET_MAX_M,
    ARM_TARGET_MIN_M,
    ARM_YAW_STEP_LIMIT_RAD,
    CONTROLLER_GRIPPER_CHANNEL_MAX,
    CONTROLLER_GRIPPER_CHANNEL_MIN,
    CONTROLLER_ROTATION_STEP_LIMIT_RAD,
)
from gadp_stack.stack import limits


def test_the_controller_limits_are_the_core_s():
    assert limits.MAX_ROTATION_STEP_RAD == CONTROLLER_ROTATION_STEP_LIMIT_RAD
    assert (limits.GRIPPER_CHANNEL_MIN, limits.GRIPPER_CHANNEL_MAX) == (
        CONTROLLER_GRIPPER_CHANNEL_MIN,
        CONTROLLER_GRIPPER_CHANNEL_MAX,
    )


def test_the_controller_limits_sit_inside_the_arm_s():
    assert 0.0 < limits.MAX_STEP_M < ARM_STEP_LIMIT_M
    assert 0.0 < limits.MAX_ROTATION_STEP_RAD < ARM_YAW_STEP_LIMIT_RAD
    assert np.all(np.array(ARM_TARGET_MIN_M) < limits.WORKSPACE_MIN_M)
    assert np.all(limits.WORKSPACE_MIN_M < limits.WORKSPACE_MAX_M)
    assert np.all(limits.WORKSPACE_MAX_M < np.array(ARM_TARGET_MAX_M))
    # The arm bounds neither gripper score; the controller keeps both around the trained 0..1.
    assert limits.GRIPPER_CHANNEL_MIN < 0.0 and limits.GRIPPER_CHANNEL_MAX > 1.0


def test_a_runaway_turn_is_clamped_inside_the_arm_s_yaw_step():
    origin = np.array([0.5, 0.0, 0.2])
    wild = np.array([0.0, 0.0, 0.0, -1.0, 1.0, 0.5, 2.0, -2.0])
    action, changed = limits.clamp_action(wild, origin, tcp_floor_z=0.0)
    assert changed and np.all(np.abs(action[3:6]) < ARM_YAW_STEP_LIMIT_RAD)
    assert action[6:8].tolist() == [CONTROLLER_GRIPPER_CHANNEL_MAX, CONTROLLER_GRIPPER_CHANNEL_MIN]
