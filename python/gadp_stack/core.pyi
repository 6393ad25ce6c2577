"""Type stubs of the Rust extension module gadp_stack.core."""

from collections.abc import Sequence
from os import PathLike

import numpy as np
import numpy.typing as npt

ACTION_DIM: int
CELL_CHECK_ANGLE_TOLERANCE_RAD: float
CELL_CHECK_TOLERANCE_M: float
CONTROLLER_GRIPPER_CHANNEL_MAX: float
CONTROLLER_GRIPPER_CHANNEL_MIN: float
EPS_SAFE_DEFAULT_M: float
MAX_HORIZON: int
PROJECTION_MODES: list[str]
PROPRIO_WIDTH_COLUMN: int
PROPRIO_YAW_COLUMN: int

class GadpError(ValueError): ...

class ProfileError(GadpError):
    file: str
    field: str | None
    value: str | None

class CellError(GadpError):
    file: str
    field: str | None
    value: str | None

class ProjectionError(GadpError): ...
class SchedulerError(GadpError): ...

class GripperProfile:
    @staticmethod
    def load(path: str | PathLike[str]) -> GripperProfile: ...
    @staticmethod
    def from_yaml(text: str, source: str = "<string>") -> GripperProfile: ...
    @property
    def name(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def tcp_length_m(self) -> float: ...
    @property
    def max_width_m(self) -> float: ...
    @property
    def min_width_m(self) -> float: ...
    @property
    def fingertip_below_tcp_m(self) -> float: ...
    @property
    def footprint_radius_m(self) -> float: ...
    @property
    def body_footprint_m(self) -> tuple[float, float] | None: ...
    @property
    def is_straight(self) -> bool: ...
    @property
    def mount_clock_deg(self) -> float: ...
    @property
    def mount_tilt_deg(self) -> float: ...
    @property
    def mount_offset_m(self) -> tuple[float, float]: ...
    def hand_in_flange(self) -> tuple[list[float], list[float]]: ...
    def tcp_in_flange(self) -> list[float]: ...
    def on_axis_bound(self, flange_tilt_deg: float = 0.0) -> GripperProfile: ...
    @property
    def id(self) -> str: ...
    def to_json(self) -> str: ...

_Box = tuple[tuple[float, float, float], tuple[float, float, float]]

class ControllerLimits:
    step_m: float
    rotation_step_rad: float
    workspace_min_m: tuple[float, float, float]
    workspace_max_m: tuple[float, float, float]
    gripper_channel_min: float
    gripper_channel_max: float

class ObjectError(GadpError):
    file: str
    field: str | None
    value: str | None

class ObjectProfile:
    @staticmethod
    def load(path: str | PathLike[str]) -> ObjectProfile: ...
    @staticmethod
    def from_yaml(text: str, source: str = "<string>") -> ObjectProfile: ...
    @property
    def name(self) -> str: ...
    @property
    def split(self) -> str: ...  # training | evaluation
    @property
    def description(self) -> str: ...
    @property
    def id(self) -> str: ...
    def extent_m(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]: ...
    def to_json(self) -> str: ...

class CellProfile:
    @staticmethod
    def load(path: str | PathLike[str]) -> CellProfile: ...
    @staticmethod
    def from_yaml(text: str, source: str = "<string>") -> CellProfile: ...
    @property
    def name(self) -> str: ...
    @property
    def id(self) -> str: ...
    def to_json(self) -> str: ...
    def keepout_boxes(self) -> list[_Box]: ...
    def bin_keepout_boxes(self) -> list[_Box]: ...
    def safety_constraints(self, table_z: float = 0.0) -> SafetyConstraints: ...
    def controller_limits(self) -> ControllerLimits: ...

class GripperMapping:
    def __init__(self, base: GripperProfile, mounted: GripperProfile, mount_in_se3: bool = True) -> None: ...
    @property
    def maps_mount(self) -> bool: ...
    @property
    def height_offset_m(self) -> float: ...
    @property
    def width_scale(self) -> float: ...
    def map_height(self, z: float) -> float: ...
    def unmap_height(self, z: float) -> float: ...
    def map_width(self, g: float) -> float: ...
    def unmap_width(self, g: float) -> float: ...
    def map_proprio(self, proprio: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def unmap_proprio(self, proprio: npt.ArrayLike) -> npt.NDArray[np.float64]: ...

_Vec3 = tuple[float, float, float] | Sequence[float]

class SafetyConstraints:
    def __init__(
        self,
        table_z: float = 0.0,
        eps_safe: float = 0.01,
        workspace_min: _Vec3 | None = None,
        workspace_max: _Vec3 | None = None,
        max_step_m: float | _Vec3 | None = None,
        keepout_boxes: Sequence[tuple[_Vec3, _Vec3]] = (),
        planes: Sequence[tuple[_Vec3, float]] = (),
        tracking_margin_m: float = 0.0,
    ) -> None: ...
    @staticmethod
    def for_arm(
        cell: CellProfile,
        table_z: float,
        eps_safe: float,
        keepout_boxes: Sequence[tuple[_Vec3, _Vec3]] = (),
    ) -> SafetyConstraints: ...
    @staticmethod
    def from_json(text: str) -> SafetyConstraints: ...
    table_z: float
    eps_safe: float
    tracking_margin_m: float  # kept above eps_safe by the projection (for_arm: the arm's)
    clearance_m: float  # eps_safe + tracking_margin_m: the fingertip path's floor above table_z
    workspace_min: tuple[float, float, float] | None
    workspace_max: tuple[float, float, float] | None
    max_step_m: tuple[float, float, float] | None
    keepout_boxes: list[tuple[tuple[float, float, float], tuple[float, float, float]]]
    planes: list[tuple[tuple[float, float, float], float]]
    def to_json(self) -> str: ...

class ProjectionResult:
    status: str  # unchanged | solved | infeasible | solver_failed | violated
    correction: npt.NDArray[np.float64]
    iterations: int
    cost: float
    max_violation_m: float
    is_hold: bool

class Projector:
    def __init__(
        self,
        profile: GripperProfile,
        constraints: SafetyConstraints,
        mode: str = "joint",
        solver: str = "auto",
    ) -> None: ...
    @property
    def mode(self) -> str: ...
    def project(
        self, start_tcp: npt.ArrayLike, deltas: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], ProjectionResult]: ...

def project_chunk(
    start_tcp: npt.ArrayLike,
    deltas: npt.ArrayLike,
    profile: GripperProfile,
    constraints: SafetyConstraints,
    mode: str = "joint",
    solver: str = "auto",
) -> tuple[npt.NDArray[np.float64], ProjectionResult]: ...

class SchedulerCommand:
    kind: str  # execute | wait | hold | stopped
    action: npt.NDArray[np.float64] | None
    due: float | None
    late_s: float | None
    seq: int | None
    starved_ticks: int

class SchedulerStats:
    chunks_accepted: int
    chunks_refused: int
    actions_stale: int
    actions_executed: int
    starved_ticks_total: int
    stops: int

class SubmitReport:
    queued: int
    stale: int
    merged: int
    superseded: int

class ActionScheduler:
    def __init__(
        self,
        profile_id: str,
        action_dim: int = 8,
        execution_offset_s: float = 0.0,
        max_starved_ticks: int = 10,
        aggregation: str = "latest_only",
    ) -> None: ...
    def submit(
        self, seq: int, t_obs: float, dt: float, profile_id: str, actions: npt.ArrayLike, now: float
    ) -> SubmitReport: ...
    def tick(self, now: float) -> SchedulerCommand: ...
    def mount_profile(self, profile_id: str) -> int: ...
    def resume(self, now: float) -> int: ...
    @property
    def mounted_profile(self) -> str: ...
    @property
    def queued(self) -> int: ...
    @property
    def is_stopped(self) -> bool: ...
    @property
    def clock_s(self) -> float: ...
    def stats(self) -> SchedulerStats: ...

def aggregation_names() -> list[str]: ...
def profile_json_schema() -> str: ...
def cell_json_schema() -> str: ...
def object_json_schema() -> str: ...
