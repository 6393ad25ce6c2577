"""The `gadp collect` dataset `gadp export lerobot` reads, checked for everything the export
reads before it writes anything: each damage is a LeRobotExportError naming the file, the field
and the value (data/lerobot_export.py writes the export)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import zarr

from gadp_stack.data.dataset import open_dataset

# LeRobotDataset's default tolerance between a frame's timestamp and the one it decodes.
TIMESTAMP_TOLERANCE_S = 1e-4

STATE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "width")
ACTION_NAMES = ("dx", "dy", "dz", "droll", "dpitch", "dyaw", "open", "close")
CAMERAS = {"wrist_rgb": "observation.images.wrist", "front_rgb": "observation.images.front"}
# The zarr's arrays exported as float32 features of the same shape (after the frame axis), and what
# `gadp train` reads back from a LeRobot dataset by these names (training/lerobot_data.py).
FEATURES = {
    "state": "observation.state",
    "action": "action",
    "point_cloud": "observation.point_cloud",
    "point_cloud_self_filtered": "observation.point_cloud_self_filtered",
    "wrist_depth": "observation.wrist_depth",
}
# Each episode's record (attrs.episodes) kept in the episode metadata as `source/<field>`.
SOURCE_FIELDS = (
    "seed",
    "success",
    "cause",
    "object",
    "gripper",
    "profile_id",
    "object_pose",
    "start_offset_m",
)
# attrs.wrist_self_filter, a column of every episode too (LeRobot keeps no dataset-wide record of
# its own), so that a checkpoint trained on the export records it.
WRIST_SELF_FILTER_FIELD = "wrist_self_filter"


class LeRobotExportError(ValueError):
    """A dataset that cannot be exported, or an OUT that must not be written; the message names
    the file and the field."""


# What reading a zarr array raises for a chunk it cannot decode (numcodecs: RuntimeError from
# blosc, ValueError for a wrong size) besides zarr's own errors; OSError is left to the caller
# (a file that cannot be read at all).
_UNREADABLE = (RuntimeError, ValueError, zarr.errors.BaseZarrError)


def _array(path: Path, root: zarr.Group, key: str, kinds: str, expected: str) -> zarr.Array:
    """`root[key]`, refused unless it is an array whose dtype kind is one of `kinds`."""
    array = root[key]
    if not isinstance(array, zarr.Array):
        raise LeRobotExportError(f"{path}: {key} is a group, expected an array of {expected}")
    if array.dtype.kind not in kinds:
        raise LeRobotExportError(f"{path}: {key} has dtype {array.dtype}, expected {expected}")
    return array


def read_array(path: Path, array: zarr.Array, key: str, start: int | None = None, end: int | None = None):
    """`array[start:end]`, or a LeRobotExportError naming the array a damaged chunk is in."""
    try:
        return np.asarray(array[start:end])
    except _UNREADABLE as e:
        raise LeRobotExportError(f"{path}: {key}: a chunk cannot be read ({type(e).__name__}: {e})") from e


@dataclass(frozen=True)
class Source:
    path: Path
    root: zarr.Group
    episode_ends: np.ndarray
    fps: int
    cameras: tuple[str, ...]
    records: list[dict]
    wrist_self_filter: bool

    @property
    def episode_starts(self) -> np.ndarray:
        return np.concatenate([[0], self.episode_ends[:-1]])


def read_source(path: Path) -> Source:
    """The dataset at `path`, checked for everything the export reads."""
    if not path.exists():
        raise LeRobotExportError(f"{path}: no such dataset")
    if not path.is_dir():
        raise LeRobotExportError(f"{path}: not a folder (a `gadp collect` dataset is a zarr folder)")
    try:
        root = open_dataset(path)
    except zarr.errors.BaseZarrError as e:
        raise LeRobotExportError(f"{path}: not a zarr group ({e})") from e
    except json.JSONDecodeError as e:  # a damaged .zattrs or .zgroup
        raise LeRobotExportError(f"{path}: its zarr metadata is not JSON ({e})") from e
    except ValueError as e:
        raise LeRobotExportError(str(e)) from e
    required = ("timestamp", "wrist_rgb", *FEATURES)
    for key in (*(f"data/{k}" for k in required), "meta/episode_ends"):
        if key not in root:
            raise LeRobotExportError(f"{path}: no {key}")
    ends_array = _array(path, root, "meta/episode_ends", "iu", "integer frame ends")
    if ends_array.ndim != 1:
        raise LeRobotExportError(f"{path}: meta/episode_ends has shape {ends_array.shape}, expected (E,)")
    ends = read_array(path, ends_array, "meta/episode_ends").astype(np.int64)
    if len(ends) == 0 or ends[0] <= 0 or np.any(np.diff(ends) <= 0):
        raise LeRobotExportError(f"{path}: meta/episode_ends = {ends.tolist()}: expected increasing ends > 0")
    frames = int(ends[-1])
    cameras = tuple(k for k in CAMERAS if f"data/{k}" in root)
    for key in ("timestamp", *FEATURES):
        _array(path, root, f"data/{key}", "iuf", "numbers")
    for key in cameras:
        _array(path, root, f"data/{key}", "u", "(N, H, W, 3) uint8 RGB")
    expected = {"state": (len(STATE_NAMES),), "action": (len(ACTION_NAMES),), "timestamp": ()}
    for key in ("timestamp", *FEATURES, *cameras):
        shape = root[f"data/{key}"].shape
        if shape[0] != frames:
            raise LeRobotExportError(
                f"{path}: data/{key} has {shape[0]} frames, meta/episode_ends ends at {frames}"
            )
        if key in expected and shape[1:] != expected[key]:
            raise LeRobotExportError(f"{path}: data/{key} has shape {shape}, expected (N, *{expected[key]})")
        if key in ("point_cloud", "point_cloud_self_filtered") and (len(shape) != 3 or shape[2] != 3):
            raise LeRobotExportError(f"{path}: data/{key} has shape {shape}, expected (N, P, 3)")
        if key == "wrist_depth" and len(shape) != 3:
            raise LeRobotExportError(f"{path}: data/wrist_depth has shape {shape}, expected (N, H, W)")
        if key in cameras and (len(shape) != 4 or shape[3] != 3 or root[f"data/{key}"].dtype != np.uint8):
            raise LeRobotExportError(f"{path}: data/{key} is not (N, H, W, 3) uint8 RGB ({shape})")
    records = check_records(path, root.attrs.get("episodes", []), len(ends))
    timestamps = read_array(path, root["data/timestamp"], "data/timestamp").astype(np.float64)
    fps = frame_rate(path, timestamps, ends)
    wrist_self_filter = root.attrs.get("wrist_self_filter", False)
    if not isinstance(wrist_self_filter, bool):
        raise LeRobotExportError(
            f"{path}: attrs.wrist_self_filter = {wrist_self_filter!r}, expected true or false"
        )
    return Source(path, root, ends, fps, cameras, records, wrist_self_filter)


def check_records(path: Path, records: object, episodes: int) -> list[dict]:
    """attrs.episodes: one record per episode, each with the SOURCE_FIELDS, each field of one type
    across episodes (it becomes one column of the episode metadata)."""
    if not isinstance(records, list):
        raise LeRobotExportError(
            f"{path}: attrs.episodes has type {type(records).__name__}, expected a list of episode records"
        )
    if len(records) != episodes:
        raise LeRobotExportError(
            f"{path}: attrs.episodes has {len(records)} records for {episodes} episodes in meta/episode_ends"
        )
    for i, record in enumerate(records):
        if not isinstance(record, dict):
            raise LeRobotExportError(
                f"{path}: attrs.episodes[{i}] has type {type(record).__name__}, expected a record (a mapping)"
            )
        missing = [k for k in SOURCE_FIELDS if k not in record]
        if missing:
            raise LeRobotExportError(f"{path}: attrs.episodes[{i}] has no {', '.join(missing)}")
    for field in SOURCE_FIELDS:
        values = [r[field] for r in records]
        try:
            pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError) as e:
            first = type(values[0])
            i = next((i for i, v in enumerate(values) if type(v) is not first), 0)
            raise LeRobotExportError(
                f"{path}: attrs.episodes[{i}].{field} = {values[i]!r} has type {type(values[i]).__name__}, "
                f"attrs.episodes[0].{field} type {first.__name__}: a field is one column of the export "
                f"({e})"
            ) from e
    return records


def frame_rate(path: Path, timestamps: np.ndarray, ends: np.ndarray) -> int:
    """The whole number of frames per second the steps were recorded at (LeRobot's `fps` is an
    int, and its timestamps are frame_index / fps)."""
    bad = np.flatnonzero(~np.isfinite(timestamps))
    if len(bad):
        raise LeRobotExportError(f"{path}: data/timestamp[{bad[0]}] = {timestamps[bad[0]]}: not finite")
    within_episode = np.ones(len(timestamps) - 1, dtype=bool)
    within_episode[ends[:-1] - 1] = False
    steps = np.diff(timestamps)[within_episode]
    if len(steps) == 0:
        raise LeRobotExportError(f"{path}: every episode has one frame; data/timestamp gives no frame rate")
    if np.any(steps <= 0):
        i = int(np.flatnonzero(within_episode)[np.argmax(steps <= 0)])
        raise LeRobotExportError(
            f"{path}: data/timestamp[{i}..{i + 1}] = {timestamps[i]}, {timestamps[i + 1]}: "
            "not increasing within an episode"
        )
    fps = round(1.0 / float(np.median(steps)))
    if fps < 1 or np.max(np.abs(steps - 1.0 / fps)) > TIMESTAMP_TOLERANCE_S:
        raise LeRobotExportError(
            f"{path}: data/timestamp steps {np.min(steps):.6f}..{np.max(steps):.6f} s are not one frame "
            f"period of a whole number of frames per second (within {TIMESTAMP_TOLERANCE_S} s)"
        )
    return fps
