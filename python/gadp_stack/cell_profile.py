"""Cell profiles (`configs/cells/`): the Rust core parses and validates a cell file (one parser,
as for gripper profiles); this module reads the validated cell's fields as typed Python records
for the code that builds and runs the cell (the emulator, the controller's limits)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import msgspec

from gadp_stack.core import CellProfile
from gadp_stack.paths import DEFAULT_CELL, cell_profile_path


class _Record(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    pass


class Servo(_Record):
    kp: tuple[float, ...]
    kv_per_kp: float
    force_limit_nm: tuple[float, ...]


class ArmLimits(_Record):
    step_m: float
    yaw_step_rad: float
    yaw_rad: float
    target_min_m: tuple[float, float, float]
    target_max_m: tuple[float, float, float]
    tracking_margin_m: float


class Arm(_Record):
    model: str
    base_xyz_m: tuple[float, float, float]
    base_yaw_rad: float
    home_joints_rad: tuple[float, ...]
    home_tcp_m: tuple[float, float, float]
    home_tool_quat_wxyz: tuple[float, float, float, float]
    joint_speed_limit_rad_s: tuple[float, ...]
    servo: Servo
    limits: ArmLimits


class Table(_Record):
    center_xy_m: tuple[float, float]
    half_size_m: tuple[float, float, float]


class Bin(_Record):
    center_xy_m: tuple[float, float]
    inner_half_m: float
    wall_height_m: float
    wall_thickness_m: float


class Objects(_Record):
    fixed_xy_m: tuple[float, float]
    region_min_xy_m: tuple[float, float]
    region_max_xy_m: tuple[float, float]
    yaw_range_rad: float


class FrontCamera(_Record):
    position_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    fovy_deg: float
    size_px: tuple[int, int]


class WristCamera(_Record):
    position_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    fovy_deg: float
    size_px: tuple[int, int]


class Cameras(_Record):
    front: FrontCamera
    wrist: WristCamera
    crop_min_m: tuple[float, float, float]
    crop_max_m: tuple[float, float, float]


class KeepOutBox(_Record):
    min: tuple[float, float, float]
    max: tuple[float, float, float]


class Safety(_Record):
    eps_safe_m: float
    keepout_boxes: tuple[KeepOutBox, ...]


class CellSpec(_Record):
    """A validated cell's fields (the Rust `CellProfile`, every field filled in)."""

    version: int
    name: str
    description: str
    arm: Arm
    table: Table
    bin: Bin
    objects: Objects
    cameras: Cameras
    safety: Safety

    @classmethod
    def of(cls, cell: CellProfile) -> CellSpec:
        return msgspec.json.decode(cell.to_json(), type=cls)


def load_cell(name_or_path: str | Path) -> CellProfile:
    """A cell by name (`panda`) or path, validated; raises the core's `CellError` naming the file,
    field and value."""
    return CellProfile.load(cell_profile_path(str(name_or_path)))


@lru_cache(maxsize=1)
def default_cell() -> CellProfile:
    """The cell the demonstrations were recorded in (`configs/cells/panda.yaml`)."""
    return CellProfile.load(DEFAULT_CELL)


@lru_cache(maxsize=16)
def spec_of(cell: CellProfile) -> CellSpec:
    """The typed fields of `cell` (cached: the emulator reads them at every build)."""
    return CellSpec.of(cell)
