"""The cell interface: what the policy's closed loop exchanges with a robot cell (an arm, its
gripper, its cameras and the task on its table). The emulator (`sim.env.PandaSim`) implements it;
a real arm's driver would implement the same protocol and plug into `policy.runner` unchanged.

Everything that crosses it is a typed record defined here, so this module stands on the core
alone: the policy never imports the emulator."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, TypedDict

import numpy as np

from gadp_stack.core import CellProfile, GripperProfile

# An axis-aligned box, `((x0, y0, z0), (x1, y1, z1))` in the world frame (m).
Box = tuple[tuple[float, ...], tuple[float, ...]]


@dataclass
class Observation:
    """What the robot and its cameras report. `proprio` is `(x, y, z, roll, pitch, yaw, width)`
    in the base gripper's TCP frame (see the README's mapping section)."""

    time_s: float
    proprio: np.ndarray
    tcp: np.ndarray
    point_cloud: np.ndarray | None = None
    point_cloud_self_filtered: np.ndarray | None = None
    front_depth: np.ndarray | None = None
    front_rgb: np.ndarray | None = None
    wrist_rgb: np.ndarray | None = None
    wrist_depth: np.ndarray | None = None
    camera_time_s: float | None = None

    def cloud(self, self_filtered: bool) -> np.ndarray | None:
        """The fixed camera's cloud a policy reads: without the robot's own points when its
        checkpoint was trained so (`PolicyConfig.self_filter`); None before the cameras rendered."""
        return self.point_cloud_self_filtered if self_filtered else self.point_cloud


@dataclass(frozen=True)
class CellFeatures:
    """What the cell was set up to offer, fixed for its lifetime."""

    self_filtered_cloud: bool  # observations carry `point_cloud_self_filtered`
    tool_yaw: bool  # an action's yaw (a[5]) turns the tool; otherwise every rotation is held
    # A bent mount (the profile's `mount`) is turned back: the cell controls the mounted TCP frame
    # and holds it as G0's, and its readings map in SE(3); off, the paper's eq. 5 alone.
    mount_compensation: bool = True


@dataclass(frozen=True)
class CellConstraints:
    """The cell's fixed safety geometry, what the projection keeps the fingertips out of. Where
    the next action starts from changes every action: `Cell.planning_origin()`. The table is not
    here: the projection keeps the fingertips above the table its checkpoint's projection config
    names (`table_z_m`, the calibrated table), never the emulator's true table, which a scene's
    `table_height_error_m` moves on purpose."""

    keepout_boxes: tuple[Box, ...]  # the bin's walls and floor
    cell: CellProfile  # the cell profile: its arm's clamps bound the projection too


@dataclass(frozen=True)
class WristCameraGeometry:
    """The wrist camera's pose relative to the mounted jaw: constants of the mount while the
    tool points down (the camera is fixed to the hand and looks along the tool)."""

    jaw_direction_rad: float  # the jaw's closing axis (pad to pad) in the image's x-y plane, mod pi
    fingertip_depth_m: float  # the fingertips' depth along the optical axis, as the profile says
    fovy_deg: float  # the camera's vertical field of view


@dataclass(frozen=True)
class EpisodeProgress:
    """Where the current episode stands after the last action."""

    actions: int  # actions executed since the reset
    success: bool  # picked and placed (the task's grade)
    reflex: bool  # the collision reflex stopped the arm

    @property
    def ended(self) -> bool:
        """The cell ended the episode: the task succeeded or the arm stopped."""
        return self.success or self.reflex


class EpisodeOutcome(TypedDict):
    """The record an episode leaves (episode records store it as is, plus the runner's figures).
    `cause` is one of `sim.task.CAUSES`; contacts count onsets per surface (`table`, `bin`, and
    `obstacle` where the scene has obstacles);
    `grasp_height_m` is the TCP's height above the table on the first tick with the close
    commanded and the hand touching the object (None when that never came);
    poses are `(x, y, yaw)` of the object at the start and the TCP's start offset (m)."""

    gripper: str
    profile_id: str
    object: str
    seed: int
    success: bool
    cause: str
    collisions: int
    contacts: dict[str, int]
    reflex: bool
    peak_table_force_n: float
    min_clearance_m: float
    lifted: bool
    released: bool
    dropped: bool
    grasp_height_m: float | None
    actions: int
    sim_time_s: float
    object_pose: list[float]
    start_offset_m: list[float]


class Cell(Protocol):
    """A robot cell the policy drives: one relative TCP action at a time (see `core.ACTION_DIM`),
    an observation after each, episodes started by `reset` and graded by the cell."""

    @property
    def profile(self) -> GripperProfile:
        """The mounted gripper's profile."""
        ...

    @property
    def features(self) -> CellFeatures: ...

    @property
    def gripper_closed(self) -> bool:
        """Whether the last action commanded the jaw closed."""
        ...

    @property
    def tool_yaw(self) -> float:
        """The commanded turn of the tool about the vertical from its home orientation (rad)."""
        ...

    @property
    def time_s(self) -> float:
        """The cell's clock (s)."""
        ...

    def reset(self, seed: int) -> Observation:
        """Starts an episode: the arm at home, the jaw open, the object placed as `seed` says."""
        ...

    def observe(self, frames: bool = True) -> Observation:
        """Proprio now; with `frames`, the newest camera frames too."""
        ...

    def step(self, action: np.ndarray, *, frames: bool = True) -> Observation:
        """Executes one action over one action period and returns the observation after it."""
        ...

    def progress(self) -> EpisodeProgress: ...

    def outcome(self) -> EpisodeOutcome: ...

    def constraints(self) -> CellConstraints: ...

    def planning_origin(self) -> np.ndarray:
        """Where the next action starts from; the projection plans from this point."""
        ...

    def fingertip_clearance(self) -> float:
        """The lowest finger point's height above the surface below it now (m)."""
        ...

    def wrist_camera_geometry(self) -> WristCameraGeometry: ...

    def render_front_rgb(self) -> np.ndarray:
        """The fixed camera's RGB image now (for videos; observations need not carry it)."""
        ...

    def swap_gripper(self, profile: GripperProfile) -> None:
        """Mounts another gripper in place; the arm and the object keep their state."""
        ...
