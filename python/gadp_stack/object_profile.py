"""Object profiles (`configs/objects/`): the Rust core parses and validates an object file (one
parser, as for gripper and cell profiles); this module finds objects by name or path and reads a
validated object's fields as typed records for the emulator that builds it."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import msgspec

from gadp_stack.core import ObjectProfile
from gadp_stack.paths import OBJECT_DIR, object_profile_path


class _Geom(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="type"):
    pass


class Box(_Geom, tag="box"):
    half_size_m: tuple[float, float, float]
    pos_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]


class Cylinder(_Geom, tag="cylinder"):
    radius_m: float
    half_height_m: float
    pos_m: tuple[float, float, float]


class Capsule(_Geom, tag="capsule"):
    from_m: tuple[float, float, float]
    to_m: tuple[float, float, float]
    radius_m: float


class Sphere(_Geom, tag="sphere"):
    radius_m: float
    pos_m: tuple[float, float, float]


class Mesh(_Geom, tag="mesh"):
    asset: str  # `robosuite:PATH` or a path relative to the object file (`sim.assets.object_mesh_path`)
    scale: tuple[float, float, float]
    pos_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    extent_min_m: tuple[float, float, float]
    extent_max_m: tuple[float, float, float]


Geom = Box | Cylinder | Capsule | Sphere | Mesh


class ObjectSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A validated object's fields (the Rust `ObjectProfile`, every field filled in)."""

    version: int
    name: str
    description: str
    split: str
    mass_kg: float
    friction: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    placement_yaw_rad: float
    geoms: tuple[Geom, ...]


def load_object(name_or_path: str | Path) -> ObjectProfile:
    """An object by name (`banana`: `configs/objects/banana.yaml`) or path, validated; raises the
    core's `ObjectError` naming the file, field and value."""
    return ObjectProfile.load(object_profile_path(str(name_or_path)))


def shipped_object_names() -> list[str]:
    """The names of the objects under `configs/objects/` (a file's name is its object's)."""
    return sorted(p.stem for p in OBJECT_DIR.glob("*.yaml"))


def shipped_objects() -> list[ObjectProfile]:
    """Every object under `configs/objects/`, by file name."""
    return [ObjectProfile.load(p) for p in sorted(OBJECT_DIR.glob("*.yaml"))]


@lru_cache(maxsize=64)
def spec_of(obj: ObjectProfile) -> ObjectSpec:
    """The typed fields of `obj` (cached: the emulator reads them at every build)."""
    return msgspec.json.decode(obj.to_json(), type=ObjectSpec)
