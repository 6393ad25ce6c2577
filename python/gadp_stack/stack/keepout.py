"""The controller's run-time obstacles (what `obstacles/set` told it) and its final keep-out check:
no command is sent whose path would put the mounted hand into a keep-out box (the cell's, the bin's,
or a run-time obstacle), whatever chunk it came from."""

from __future__ import annotations

import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.cell import Box
from gadp_stack.core import GripperProfile, ProjectionError, Projector, SafetyConstraints
from gadp_stack.obstacles import MAX_RUNTIME_OBSTACLES, Obstacle, ObstacleError, check_obstacle


class HeldObstacles:
    """The run-time obstacles, by name, inside `region` (the arm's target box; None: a controller
    from before run-time obstacles, which takes none). `revision` counts the changes."""

    def __init__(self, region: Box | None) -> None:
        self.region = region
        self.by_name: dict[str, Obstacle] = {}
        self.revision = 0
        self.refusal = ""  # why the last request was refused (empty: it was not)

    def boxes(self) -> list[Box]:
        return [o.box for o in self.by_name.values()]

    def apply(self, request: msg.ObstacleRequest) -> bool:
        """Takes `request` (True), or refuses it (False), keeping the obstacles held and saying
        why in `refusal`."""
        try:
            self.by_name = self._after(request)
        except ObstacleError as e:
            self.refusal = str(e)
            return False
        self.refusal = ""
        self.revision += 1
        return True

    def _after(self, request: msg.ObstacleRequest) -> dict[str, Obstacle]:
        """The obstacles `request` leaves, or `ObstacleError` naming the field and the rule."""
        if self.region is None:
            raise ObstacleError("this controller's settings name no obstacle region: it takes no obstacles")
        held = dict(self.by_name)
        if request.op == "clear":
            return {}
        if request.op == "remove":
            if request.name not in held:
                raise ObstacleError(f"remove {request.name!r}: no such obstacle (held: {sorted(held)})")
            del held[request.name]
            return held
        field = f"add {request.name!r}"
        for key in ("min_m", "max_m"):
            if getattr(request, key) is None:
                raise ObstacleError(f"{field}: {key} is missing")
        o = check_obstacle(request.name, request.min_m, request.max_m, self.region, field)
        held[o.name] = o
        if len(held) > MAX_RUNTIME_OBSTACLES:
            raise ObstacleError(f"{field}: {MAX_RUNTIME_OBSTACLES} obstacles held, the most")
        return held


class KeepoutCheck:
    """The projection's geometry for the hand (the fingers' and the body's reach about the tool
    axis) with no clearance: it refuses a command whose straight path would put the hand into a
    box, not one that comes nearer than the projection's eps_safe (the arm's tracking moves a
    certified command about that much). Rebuilt when the gripper or the obstacles change."""

    def __init__(self, fixed_boxes: tuple[Box, ...], table_z_m: float) -> None:
        self.fixed_boxes, self.table_z_m = fixed_boxes, table_z_m
        self._built: tuple[tuple[str, int], Projector | None] | None = None

    def clear(
        self, profile: GripperProfile, held: HeldObstacles, origin: np.ndarray, action: np.ndarray
    ) -> bool:
        key = (profile.id, held.revision)
        if self._built is None or self._built[0] != key:
            boxes = [*self.fixed_boxes, *held.boxes()]
            c = SafetyConstraints(table_z=self.table_z_m, eps_safe=0.0, keepout_boxes=boxes)
            self._built = (key, Projector(profile, c) if boxes else None)
        check = self._built[1]
        if check is None:
            return True
        try:
            _, result = check.project(origin, action[None, :3])
        except ProjectionError:  # an origin outside the cell: nothing is certified from there
            return False
        return result.status == "unchanged"
