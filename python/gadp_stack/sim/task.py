"""Task grading, kept out of the robot (as robosuite keeps task success out of its robots): the
pick-and-place progress of each servo tick (lifted, dropped, released, resting in the bin), the
episode's success and the cause it stands where it does."""

from __future__ import annotations

from typing import Protocol

from gadp_stack.sim.scene import SceneConfig
from gadp_stack.sim.stats import EpisodeStats

# The object counts as picked once its lowest point rose this far above the table (m) while the
# gripper touches it.
LIFT_HEIGHT_M = 0.03
# Placed: the object rests inside the bin, released, for at least this long (simulated s) ...
PLACE_REST_S = 0.5
# ... with its centre of mass slower than this (m/s).
REST_SPEED_M_S = 0.01
# A closed gripper that has not touched the lifted object for this long dropped it (s).
DROP_AFTER_S = 0.1
# Failure causes of an episode, in the order they are judged.
CAUSES = ("success", "contact", "missed_grasp", "drop", "timeout")


class TaskScene(Protocol):
    """What grading reads of the cell (privileged state, as an emulator has it)."""

    gripper_closed: bool

    @property
    def table_top_z(self) -> float: ...

    def touching_object(self) -> bool: ...

    def tcp_z(self) -> float: ...

    def object_lowest_z(self) -> float: ...

    def object_speed(self) -> float: ...

    def in_bin(self) -> bool: ...


def in_bin(position, scene: SceneConfig, table_top_z: float) -> bool:
    """Whether an object at `position` lies inside the scene's bin (within its walls, below their
    top)."""
    bx, by = scene.layout().bin_xy
    half, height = scene.spec.bin.inner_half_m, scene.spec.bin.wall_height_m
    inside = abs(position[0] - bx) < half and abs(position[1] - by) < half
    return bool(inside and position[2] < table_top_z + height)


class PickAndPlace:
    """Grades one episode tick by tick into `EpisodeStats`."""

    def __init__(self) -> None:
        self.untouched_s = 0.0  # how long a closed gripper has not touched the lifted object

    def grade_tick(self, s: EpisodeStats, scene: TaskScene, dt: float) -> None:
        """Picked (lifted while touched), dropped (left a closed gripper in transit), released
        (the gripper opened while holding it) and resting in the bin after the release; the grasp
        height: where the TCP was on the first tick with the close commanded and the hand touching it."""
        touched = scene.touching_object()
        if s.grasp_height_m is None and touched and scene.gripper_closed:
            s.grasp_height_m = scene.tcp_z() - scene.table_top_z
        if not s.lifted and touched and scene.object_lowest_z() > scene.table_top_z + LIFT_HEIGHT_M:
            s.lifted = True
        if s.lifted and not s.released and not s.dropped:
            if scene.gripper_closed:
                self.untouched_s = 0.0 if touched else self.untouched_s + dt
                if self.untouched_s >= DROP_AFTER_S:
                    s.dropped = True
            elif touched or self.untouched_s < DROP_AFTER_S:
                s.released = True
        if s.released and not s.dropped:
            resting = scene.in_bin() and scene.object_speed() < REST_SPEED_M_S and not touched
            s.rest_in_bin_s = s.rest_in_bin_s + dt if resting else 0.0


def success(s: EpisodeStats) -> bool:
    """The paper's success: picked from the table and placed in the box. Placed means the
    gripper opened while holding it and it then rested inside the bin for `PLACE_REST_S`;
    a drop in transit or a reflex stop fails the episode wherever the object lands."""
    return bool(
        s.lifted and s.released and not s.dropped and not s.reflex and s.rest_in_bin_s >= PLACE_REST_S
    )


def cause(s: EpisodeStats, object_in_bin: bool) -> str:
    """Why the episode stands where it does: one of `CAUSES` (judged in that order)."""
    if success(s):
        return "success"
    if s.reflex or s.collisions:
        return "contact"
    if not s.lifted:
        return "missed_grasp"
    if s.dropped or (s.released and not object_in_bin):
        return "drop"
    return "timeout"
