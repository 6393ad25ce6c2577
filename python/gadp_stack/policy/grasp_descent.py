"""Closing the jaw at the projection's floor (opt-in, beyond the paper: `gadp eval --grasp-descent`,
a launch profile's `grasp.descent`).

The shipped policy learned where to close on the 5 cm block alone. On a lower, curved object it
often closes above the object's widest line, and the jaw then squeezes the object up and out of the
fingers on the way to the bin (traced in docs/experiments/banana-drops.md: with G0..G4 on the
banana, 43 of 46 grasps closed at most 28.5 mm above the table were placed, 2 of 54 higher ones).
So, before the chunk's action that first closes the jaw, one more action lowers the tool with the
jaw open to `CLEARANCE_ABOVE_FLOOR_M` above the projection's floor (the table, plus eps_safe and the
arm's tracking margin, plus the mounted gripper's fingertip depth below its TCP). The closing action
keeps its own motion: where it moves down too, the projection stops it at the floor.

The inserted step is part of the chunk: the whole chunk is projected again (the table, the cell's
keep-out boxes, the arm's per-step and workspace limits) and the controller's final check reads it
as it reads any chunk. A chunk whose second projection falls back to holding keeps its first
projection, without the descent.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from gadp_stack.core import GripperProfile, Projector, SafetyConstraints

if TYPE_CHECKING:  # the policy module imports torch; the stack's light commands import this one
    from gadp_stack.policy.policy import Sampler, SampleResult

# How far above the projection's floor the descent stops (m): the floor itself is what the
# projection keeps, so a descent to it would leave the QP no room for the arm's tracking error.
# 3 mm, the value screened on validation seeds (docs/checks/close-at-floor-probe/).
CLEARANCE_ABOVE_FLOOR_M = 0.003
# A close planned this near its target already is left as it is (m): a 1 mm step is within the
# arm's tracking error and would cost a whole action for nothing.
MIN_DESCENT_M = 0.001
# The gripper channels of the inserted action: open (the trained range is 0..1, open > close).
OPEN_CHANNELS = (1.0, 0.0)


def closes_at(actions: np.ndarray, closed: bool) -> int | None:
    """The index of the chunk's first action that closes an open jaw (`closed`: the jaw at the
    chunk's start); None when no action does."""
    for i, action in enumerate(actions):
        closing = bool(action[7] > action[6])
        if closing and not closed:
            return i
        closed = closing
    return None


@dataclasses.dataclass(frozen=True)
class Descent:
    """What `GraspDescent.apply` did to one chunk."""

    actions: np.ndarray  # the chunk to execute
    denoised: np.ndarray  # the sampler's rows before its last projection; the inserted row as asked
    status: str  # the projection status of `actions`
    descent_m: float  # how far the inserted action asks to lower the tool (0: none inserted)
    refused: bool  # a descent was due and the second projection did not certify it


class GraspDescent:
    """Inserts the descent into chunks for one mounted gripper, with the projection the sampler
    certifies its chunks with (`GraspDescent.of(sampler)`)."""

    def __init__(self, profile: GripperProfile, constraints: SafetyConstraints, projector: Projector) -> None:
        if constraints.max_step_m is None:
            raise ValueError("the grasp descent needs the arm's per-step limit in the safety constraints")
        self.projector = projector
        self.step_m = float(constraints.max_step_m[2])
        floor = constraints.table_z + constraints.clearance_m
        self.target_tcp_z = floor + profile.fingertip_below_tcp_m + CLEARANCE_ABOVE_FLOOR_M

    @classmethod
    def of(cls, sampler: Sampler) -> GraspDescent:
        """The descent certified by `sampler`'s projection (refused when its projection is off)."""
        if sampler.projector is None:
            raise ValueError("the grasp descent is certified by the safety projection: it needs it on")
        return cls(sampler.profile, sampler.constraints, sampler.projector)

    def apply(self, sampled: SampleResult, start_tcp: np.ndarray, closed: bool) -> Descent:
        """The sampled chunk, starting at `start_tcp` with the jaw `closed` or not, with the descent
        inserted where it is due (never into a chunk the projection replaced by a hold)."""
        actions, denoised = sampled.actions, sampled.denoised
        unchanged = Descent(actions, denoised, sampled.projection_status, 0.0, False)
        j = closes_at(actions, closed)
        if j is None or sampled.projection_held:
            return unchanged
        planned_z = float(start_tcp[2] + actions[:j, 2].sum())
        drop = min(planned_z - self.target_tcp_z, self.step_m)
        if drop < MIN_DESCENT_M:
            return unchanged
        step = np.zeros(actions.shape[1])
        step[2] = -drop
        step[6:8] = OPEN_CHANNELS
        longer = np.insert(actions, j, step, axis=0)
        safe, result = self.projector.project(start_tcp, longer[:, :3])
        if result.is_hold:
            return Descent(actions, denoised, sampled.projection_status, 0.0, True)
        longer[:, :3] = safe
        return Descent(longer, np.insert(denoised, j, step, axis=0), result.status, drop, False)
