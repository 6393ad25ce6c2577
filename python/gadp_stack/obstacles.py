"""Obstacles: axis-aligned boxes in a cell besides its bin, which the safety projection keeps the
hand out of. `gadp eval --obstacle` builds them into the emulated scene (solids the policy never
saw) and the projection's constraints; the running stack takes them at run time through the
controller's `obstacles/set` queryable. One rule for both: a box is six finite numbers, its lower
corner below its upper one on every axis, inside the arm's target box (the cell profile's
`arm.limits.target_min_m` .. `target_max_m`, where the arm can command its TCP) and, standing on
the table or above it, never below the table's top (z = 0 in the cell frame)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # an operator command checks boxes without the array libraries
    from gadp_stack.cell import Box
    from gadp_stack.cell_profile import CellSpec

# Run-time obstacles a stack holds at once: each adds two boxes (fingers and body) to every
# projection, whose chain solver is linear in them; a cell with more needs a planner, not boxes.
MAX_RUNTIME_OBSTACLES = 16
# A run-time obstacle's name: as an object profile's (1-64 letters, digits, `_`, `-`, `.`).
OBSTACLE_NAME_PATTERN = r"^[A-Za-z0-9_.\-]{1,64}$"
# The thinnest obstacle side (m): a thinner one is a typo, and the emulator's contacts would
# tunnel through it.
MIN_OBSTACLE_SIDE_M = 0.002


class ObstacleError(ValueError):
    """A box that is not an obstacle this cell can take (names the field, the value and the rule)."""


@dataclass(frozen=True)
class Obstacle:
    """A named box (world frame, m)."""

    name: str
    min_m: tuple[float, float, float]
    max_m: tuple[float, float, float]

    @property
    def box(self) -> Box:
        return (self.min_m, self.max_m)


def target_box(cell: CellSpec) -> Box:
    """Where a cell's obstacles may be: its arm's target box."""
    return (cell.arm.limits.target_min_m, cell.arm.limits.target_max_m)


def check_obstacle(
    name: str, min_m: Sequence[float], max_m: Sequence[float], within: Box, field: str
) -> Obstacle:
    """`min_m`/`max_m` as an obstacle inside `within` (`target_box`), or `ObstacleError` naming
    `field`."""
    if not isinstance(name, str) or not re.match(OBSTACLE_NAME_PATTERN, name):
        raise ObstacleError(f"{field}.name = {name!r}: expected 1-64 letters, digits, '_', '-' or '.'")
    corners = []
    for key, corner in (("min_m", min_m), ("max_m", max_m)):
        values = list(corner) if isinstance(corner, list | tuple) else [corner]
        if len(values) != 3 or not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            raise ObstacleError(f"{field}.{key} = {values!r}: expected three finite numbers (m)")
        corners.append(tuple(float(v) for v in values))
    lo, hi = corners
    for axis, (a, b) in zip("xyz", zip(lo, hi, strict=True), strict=True):
        if b - a < MIN_OBSTACLE_SIDE_M:
            raise ObstacleError(
                f"{field}: {axis} from {a} to {b} m: the upper corner must lie at least "
                f"{MIN_OBSTACLE_SIDE_M} m above the lower one"
            )
    box_lo, box_hi = within
    if not all(box_lo[a] <= lo[a] and hi[a] <= box_hi[a] for a in range(3)):
        raise ObstacleError(
            f"{field} = {lo}..{hi}: outside the arm's target box {tuple(box_lo)}..{tuple(box_hi)}"
        )
    if lo[2] < 0.0:
        raise ObstacleError(f"{field}.min_m z = {lo[2]}: below the table's top (z = 0)")
    return Obstacle(name, lo, hi)


def parse_obstacle(text: str, within: Box, index: int) -> Obstacle:
    """`x0,y0,z0,x1,y1,z1` (m) as an obstacle named `obstacle{index}` (the `--obstacle` option)."""
    field = f"--obstacle #{index + 1}"
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ObstacleError(
            f"{field} = {text!r}: expected six comma-separated numbers x0,y0,z0,x1,y1,z1 (m)"
        ) from None
    if len(values) != 6:
        raise ObstacleError(
            f"{field} = {text!r}: expected six numbers x0,y0,z0,x1,y1,z1 (m), got {len(values)}"
        )
    return check_obstacle(f"obstacle{index}", values[:3], values[3:], within, field)


def overlaps_xy(a: Box, b: Box) -> bool:
    """The boxes' footprints on the table overlap (touching edges do not)."""
    return all(a[0][k] < b[1][k] and b[0][k] < a[1][k] for k in range(2))


def check_scene_obstacles(
    obstacles: Sequence[Obstacle], within: Box, object_region_xy: tuple, bin_box: Box
) -> None:
    """Each of a scene's obstacles a box inside `within`, clear of the object's region (the object
    would spawn inside it) and of the bin; `ObstacleError` names the first that is not."""
    (rx0, ry0), (rx1, ry1) = object_region_xy
    region = ((rx0, ry0, 0.0), (rx1, ry1, 0.0))
    for i, o in enumerate(obstacles):
        field = f"scene.obstacles[{i}]"
        if not isinstance(o, Obstacle):
            raise ObstacleError(f"{field} = {o!r}: expected an Obstacle (gadp_stack.obstacles)")
        check_obstacle(o.name, o.min_m, o.max_m, within, field)
        for what, box in (("the object region", region), ("the bin", bin_box)):
            if overlaps_xy(o.box, box):
                raise ObstacleError(
                    f"{field} = {o.min_m}..{o.max_m}: overlaps {what} {box[0][:2]}..{box[1][:2]}"
                )
