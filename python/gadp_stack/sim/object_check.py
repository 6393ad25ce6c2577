"""`gadp sim check --object`: an object profile in a cell, as `--cell` checks a cell. The object
builds (its meshes where the profile says, `scene.check_object_extent`); it comes to rest where it
is put at the corners and the centre of the cell's object region; its footprint fits the bin at any
yaw; and which shipped grippers' jaws open wide enough to take it at every yaw the cell places it
at (a gripper whose jaw cannot is left out of that object's evaluation, with this reason)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gadp_stack.cell_profile import spec_of as cell_spec_of
from gadp_stack.core import CellProfile, GripperProfile, ObjectProfile
from gadp_stack.object_profile import spec_of
from gadp_stack.paths import BASE_GRIPPER, GRIPPER_DIR
from gadp_stack.sim.cell_check import CellMeasurement
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.geometry import exact_lowest_z
from gadp_stack.sim.scene import SceneConfig

# Room the jaw needs beyond the object's width, a side (m): the policy's placement error across
# the jaw is a few millimetres (`policy/jaw_alignment.py`: 5 mm a side at yaw 0 took the block).
JAW_CLEARANCE_M = 0.005
# An object put down has come to rest within this of the table (m) ...
REST_HEIGHT_TOLERANCE_M = 0.002
# ... moving slower than this (m/s) ...
REST_SPEED_M_S = 0.01
# ... this near where it was put (m): a ball that rolls away is not where the camera saw it.
REST_DRIFT_M = 0.01


def jaw_width_needed_m(obj: ObjectProfile, yaw_range_rad: float) -> float:
    """The widest the object lies across the jaw at the cell's worst yaw, plus the clearance both
    sides. The jaw closes along the world y of the placed object (after its placement yaw): across
    the body axis that lies along y; turned by `yaw_range_rad`, a straight object's section across
    the jaw grows by 1 / cos(yaw)."""
    lo, hi = (np.array(c) for c in obj.extent_m())
    turn = spec_of(obj).placement_yaw_rad
    across = abs(math.cos(turn)) * (hi[1] - lo[1]) + abs(math.sin(turn)) * (hi[0] - lo[0])
    return float(across / math.cos(yaw_range_rad) + 2 * JAW_CLEARANCE_M)


def _fits_bin(obj: ObjectProfile, cell: CellProfile) -> CellMeasurement:
    lo, hi = (np.array(c) for c in obj.extent_m())
    diagonal = float(np.hypot(hi[0] - lo[0], hi[1] - lo[1]))
    inside = 2 * cell_spec_of(cell).bin.inner_half_m
    return CellMeasurement(
        "footprint fits the bin at any yaw (its diagonal)",
        f"<= {inside * 1e3:.0f} mm (inside width)",
        f"{diagonal * 1e3:.1f} mm",
        diagonal <= inside,
    )


def _rests(sim: PandaSim, xy: tuple[float, float]) -> CellMeasurement:
    sim.reset(0, object_xy=xy)
    pos, _ = sim.object_pose()
    height = exact_lowest_z(sim.model, sim.data, sim.cell.object_geom_ids) - sim.table_top_z
    speed, drift = sim.object_speed(), float(np.hypot(pos[0] - xy[0], pos[1] - xy[1]))
    ok = abs(height) <= REST_HEIGHT_TOLERANCE_M and speed <= REST_SPEED_M_S and drift <= REST_DRIFT_M
    return CellMeasurement(
        f"rests where put at [{xy[0]:.3f}, {xy[1]:.3f}]",
        f"on the table, < {REST_SPEED_M_S} m/s, <= {REST_DRIFT_M * 1e3:.0f} mm away",
        f"{height * 1e3:+.1f} mm, {speed:.3f} m/s, {drift * 1e3:.1f} mm",
        ok,
    )


@dataclass(frozen=True)
class JawFit:
    """Whether one shipped gripper's jaw opens wide enough for the object at the cell's yaws."""

    gripper: str
    fits: bool
    needed_mm: float
    opens_mm: float


@dataclass(frozen=True)
class ObjectCheck:
    """The object's checks in a cell (all must pass) and the grippers whose jaws take it."""

    object: str
    cell: str
    checks: list[CellMeasurement]
    jaws: list[JawFit]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)


def jaw_fit(obj: ObjectProfile, gripper: GripperProfile, cell: CellProfile) -> JawFit:
    """Whether `gripper`'s jaw opens wide enough for the object at `cell`'s yaws."""
    needed = jaw_width_needed_m(obj, cell_spec_of(cell).objects.yaw_range_rad)
    opens = gripper.max_width_m
    return JawFit(gripper.name, needed <= opens, round(1e3 * needed, 1), round(1e3 * opens, 1))


def jaw_fits(obj: ObjectProfile, cell: CellProfile) -> list[JawFit]:
    """`jaw_fit` for every shipped gripper."""
    return [jaw_fit(obj, GripperProfile.load(p), cell) for p in sorted(GRIPPER_DIR.glob("G*.yaml"))]


def check_object(obj: ObjectProfile, given: str, cell: CellProfile) -> ObjectCheck:
    """Every check of the object in `cell`, G0 mounted; a build the emulator refuses is one failed
    check naming why."""
    jaws = jaw_fits(obj, cell)
    try:
        scene = SceneConfig(given, cell=cell)
        sim = PandaSim(GripperProfile.load(BASE_GRIPPER), SimConfig(render=False, scene=scene))
    except ValueError as e:
        return ObjectCheck(
            obj.name, cell.name, [CellMeasurement("builds", "as its profile says", str(e), False)], jaws
        )
    checks = [CellMeasurement("builds", "as its profile says", "yes", True)]
    (x0, y0), (x1, y1) = scene.layout().object_region
    for xy in ((x0, y0), (x0, y1), (x1, y0), (x1, y1), ((x0 + x1) / 2, (y0 + y1) / 2)):
        checks.append(_rests(sim, xy))
    sim.close()
    checks.append(_fits_bin(obj, cell))
    taken = [j.gripper for j in jaws if j.fits]
    checks.append(
        CellMeasurement(
            "a shipped gripper's jaw takes it",
            "at least one (5 mm a side at the worst yaw)",
            ", ".join(taken) or "none",
            bool(taken),
        )
    )
    return ObjectCheck(obj.name, cell.name, checks, jaws)
