"""The controller's settings: its rates, scheduler and swap rules, the cell's final bounds and
keep-out boxes, from a launch profile and its cell; journaled in every `init` record, so a replay
builds the core a run had."""

from __future__ import annotations

from dataclasses import dataclass, field

from gadp_stack.cell import Box
from gadp_stack.cell_profile import default_cell, spec_of
from gadp_stack.core import CellProfile
from gadp_stack.obstacles import target_box
from gadp_stack.stack.limits import CommandBounds


@dataclass(frozen=True)
class ControllerSettings:
    tick_period_s: float
    execution_offset_s: float
    max_starved_ticks: int
    aggregation: str
    resume_on_fresh_chunk: bool
    swap_at: str
    robot_state_timeout_s: float
    table_z_m: float
    eps_safe_m: float
    # A swap moves the fingertips by the change of gripper length, with no projection to check
    # the new ones: it waits until they would stay this high (the highest surface, table or
    # keep-out box top, plus eps_safe).
    swap_floor_z_m: float = float("-inf")  # journals written before the field replay without it
    # The final bounds of the cell's arm; journals written before cells were files replay with
    # the Panda cell's, which every journal then ran with.
    bounds: CommandBounds = field(default_factory=lambda: CommandBounds.of(default_cell()))
    # The cell's keep-out boxes (the bin's) that the final check keeps the hand out of, with the
    # run-time obstacles, and where those may be (the arm's target box). Journals written before
    # run-time obstacles replay without them: no box checked, no obstacles taken or published.
    keepout_boxes_m: tuple[Box, ...] = ()
    obstacle_region_m: Box | None = None

    def __post_init__(self) -> None:
        if isinstance(self.bounds, dict):  # read back from a journal (JSON: lists for tuples)
            b = self.bounds
            bounds = CommandBounds(
                b["step_m"], tuple(b["workspace_min_m"]), tuple(b["workspace_max_m"]), b["rotation_step_rad"]
            )
            object.__setattr__(self, "bounds", bounds)
        as_box = lambda box: (tuple(box[0]), tuple(box[1]))  # noqa: E731 (JSON read back: lists)
        object.__setattr__(self, "keepout_boxes_m", tuple(as_box(b) for b in self.keepout_boxes_m))
        if self.obstacle_region_m is not None:
            object.__setattr__(self, "obstacle_region_m", as_box(self.obstacle_region_m))

    @classmethod
    def from_profile(cls, spec, cell: CellProfile) -> ControllerSettings:
        """From a launch profile's spec and its cell (the table's top is the cell frame's z = 0)."""
        period = 1.0 / spec.rates.controller_hz
        s = spec.scheduler
        eps_safe = spec_of(cell).safety.eps_safe_m
        return cls(
            period,
            s.execution_offset_s,
            max(1, int(round(s.max_starved_s / period))),
            s.aggregation,
            s.resume_on_fresh_chunk,
            s.swap_at,
            spec.node("controller").inputs.robot_state_timeout_s,
            0.0,
            eps_safe,
            max([0.0, *(hi[2] for _, hi in cell.keepout_boxes())]) + eps_safe,
            CommandBounds.of(cell),
            tuple(cell.keepout_boxes()),
            target_box(spec_of(cell)),
        )
