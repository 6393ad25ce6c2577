"""The extended gripper mapping (`gadp eval --extended-mapping`, the stack's `mapping.extended`;
beyond the paper, measured in the README): the two readings the paper's mapping (z' = z + dh,
g' = alpha g) leaves as the mounted gripper gives them, mapped here for the evaluation and the
stack alike."""

from __future__ import annotations

import numpy as np

from gadp_stack.core import PROPRIO_WIDTH_COLUMN, GripperMapping
from gadp_stack.policy.wrist_view import shifted_depth


def wrist_depth(depth: np.ndarray, mapping: GripperMapping) -> np.ndarray:
    """The wrist depth as the base gripper's camera would see it: that camera sits `-dh` lower above
    the mounted TCP (`wrist_view`)."""
    return shifted_depth(depth, -mapping.height_offset_m)


def closed_jaw_state(
    state: np.ndarray, proprio: np.ndarray, closed: bool, held_width_cap_m: float | None = None
) -> np.ndarray:
    """The mapped `state` with the jaw's width read unscaled from `proprio` while the jaw is commanded
    closed: closed on an object it measures that object's width, which G0 would measure too. While
    the jaw still moves, the policy's hold (`GADPPolicy._normalized_state`) keeps that reading
    inside G0's range. With `held_width_cap_m` (`policy/held_width.py`), a closed reading wider than
    it reads as the cap."""
    if not closed:
        return state
    out = state.copy()
    width = proprio[PROPRIO_WIDTH_COLUMN]
    out[PROPRIO_WIDTH_COLUMN] = width if held_width_cap_m is None else min(width, held_width_cap_m)
    return out
