"""A LeRobot dataset (codebase v3.0, as `gadp export lerobot` and LeRobot's own recorder write it)
as training data: its features mapped by name onto the zarr's arrays (`FEATURES` of
data/lerobot_source.py), and its episodes' `source/*` columns onto the checkpoint's record.

LeRobot reads it: .venv-lerobot's python runs training/lerobot_reader.py in a subprocess, which
opens it with LeRobotDataset and writes the frames training needs to a temporary folder. The
training itself stays in .venv: .venv-lerobot puts its own huggingface-hub 0.35 and PyAV 15 ahead
of .venv's (diffusers 0.43 is built on huggingface-hub 2.8), so the training stack is not run there,
and the reader imports only LeRobot and numpy."""

from __future__ import annotations

import json
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gadp_stack.data.lerobot_source import ACTION_NAMES, FEATURES, STATE_NAMES, WRIST_SELF_FILTER_FIELD
from gadp_stack.paths import REPO_ROOT
from gadp_stack.training.training_data import TrainingData

LEROBOT_PYTHON = REPO_ROOT / ".venv-lerobot" / "bin" / "python"
READER = Path(__file__).with_name("lerobot_reader.py")
FLOAT_DTYPES = ("float32", "float64")
# What .venv's environment would point the reader's python at instead of .venv-lerobot's own.
FOREIGN_ENVIRONMENT = ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")


class LeRobotDataError(ValueError):
    """A LeRobot dataset training cannot read: the message names the dataset and each feature or
    episode column that is missing or mistyped, with what it should be."""


@dataclass(frozen=True)
class Expected:
    """What a feature must be: a float array of `shape` (as shown; `dims` dimensions after the
    frame axis, the last one `last` where fixed), a vector's `names` including these (read in this
    order)."""

    shape: str
    dims: int
    meaning: str
    last: int | None = None
    names: tuple[str, ...] = ()

    def shown(self) -> str:
        names = f" with names including {', '.join(self.names)}" if self.names else ""
        return f"float32 {self.shape}{names}: {self.meaning}"


EXPECTED = {
    "state": Expected(
        "(n,)", 1, "the TCP pose in the robot's base frame (m, rad) and the jaw width (m)", names=STATE_NAMES
    ),
    "action": Expected(
        "(n,)", 1, "the TCP step (m, rad) and the open and close commands", names=ACTION_NAMES
    ),
    "point_cloud": Expected("(P, 3)", 2, "the fixed camera's point cloud, world frame (m)", last=3),
    "point_cloud_self_filtered": Expected(
        "(P, 3)", 2, "the fixed camera's point cloud without the robot's own points, world frame (m)", last=3
    ),
    "wrist_depth": Expected("(H, W)", 2, "the wrist camera's depth, m along its optical axis"),
}


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_xyz(v: object) -> bool:
    return (
        isinstance(v, list)
        and len(v) == 3
        and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v)
    )


# Each episode's record, as `source/<field>` columns of meta/episodes: (check, what it should be).
EPISODE_FIELDS = {
    "seed": (_is_int, "an int, the episode's seed (`gadp eval` refuses a seed a checkpoint trained on)"),
    "success": (
        lambda v: isinstance(v, bool),
        "a bool, whether the episode succeeded (training keeps those)",
    ),
    "object": (lambda v: isinstance(v, str), "a str, the object's name (configs/objects/)"),
    "gripper": (lambda v: isinstance(v, str), "a str, the mounted gripper's name or profile path"),
    "object_pose": (_is_xyz, "3 numbers, the object's x, y (m) and yaw (rad) at the start"),
    "start_offset_m": (_is_xyz, "3 numbers, the TCP's start offset from the home pose (m)"),
    WRIST_SELF_FILTER_FIELD: (
        lambda v: isinstance(v, bool),
        "a bool, whether the wrist depth had the robot's own pixels filled in",
    ),
}


def is_lerobot_dataset(path: Path) -> bool:
    return (path / "meta" / "info.json").is_file()


def lerobot_training_data(path: Path, keys: tuple[str, ...], read_frames: bool = True) -> TrainingData:
    """The dataset at `path` with the frames of `keys` (the zarr's names), every feature and
    episode column checked first; `read_frames` False checks them and reads no frame."""
    cameras = [k for k in keys if k not in EXPECTED]
    if cameras:
        raise LeRobotDataError(
            f"{path}: this method trains on data/{', data/'.join(cameras)} (camera RGB), which training "
            "does not read from a LeRobot dataset (its videos are lossy AV1): train it from the "
            "`gadp collect` zarr"
        )
    with tempfile.TemporaryDirectory(prefix="gadp-lerobot-") as folder:
        out = Path(folder)
        meta = _read(path, out, [FEATURES[k] for k in keys] if read_frames else [])
        problems = _problems(meta, keys)
        if problems:
            raise LeRobotDataError(
                f"{path}: refused as training data, {len(problems)} problem(s):\n  - "
                + "\n  - ".join(problems)
            )
        frames = {}
        if read_frames:
            if not np.array_equal(np.load(out / "index.npy"), np.arange(meta["total_frames"])):
                raise LeRobotDataError(
                    f"{path}: its frames' index is not 0..{meta['total_frames'] - 1} in order"
                )
            for key in keys:
                values = np.load(out / f"{FEATURES[key]}.npy")
                names = EXPECTED[key].names
                if names:  # the named elements, in the zarr's order
                    given = meta["features"][FEATURES[key]]["names"]
                    values = values[:, [given.index(n) for n in names]]
                frames[key] = values.astype(np.float32)
    episodes = meta["episodes"]
    return TrainingData(
        path=path,
        frames=frames,
        episode_ends=np.asarray(episodes["dataset_to_index"], dtype=np.int64),
        success=np.asarray(episodes["source/success"], dtype=bool),
        seeds=np.asarray(episodes["source/seed"], dtype=np.int64),
        objects=list(episodes["source/object"]),
        grippers=list(episodes["source/gripper"]),
        object_poses=np.asarray(episodes["source/object_pose"], dtype=np.float64),
        start_offsets_m=np.asarray(episodes["source/start_offset_m"], dtype=np.float64),
        wrist_self_filter=bool(episodes[f"source/{WRIST_SELF_FILTER_FIELD}"][0]),
    )


def _read(path: Path, out: Path, features: list[str]) -> dict:
    """Runs the reader; its meta.json, or a LeRobotDataError with LeRobot's own complaint."""
    if not LEROBOT_PYTHON.exists():
        raise LeRobotDataError(
            f"{path}: a LeRobot dataset is read with LeRobot's LeRobotDataset in "
            f"{LEROBOT_PYTHON.parent.parent}, which is missing: scripts/setup-lerobot.sh makes it "
            "(scripts/setup.sh runs it)"
        )
    env = {k: v for k, v in os.environ.items() if k not in FOREIGN_ENVIRONMENT}
    r = subprocess.run(
        [str(LEROBOT_PYTHON), str(READER), str(path), str(out), *features],
        capture_output=True,
        text=True,
        env=env,
    )
    if r.returncode != 0:
        lines = r.stderr.strip().splitlines() or [f"exit code {r.returncode}"]
        raise LeRobotDataError(f"{path}: LeRobot's LeRobotDataset cannot read it: {lines[-1]}")
    return json.loads((out / "meta.json").read_text())


def _problems(meta: dict, keys: tuple[str, ...]) -> list[str]:
    """Each feature of `keys` and each episode column missing or mistyped, and episodes that do
    not tile the frames."""
    problems = [p for k in keys if (p := _feature_problem(FEATURES[k], meta["features"], EXPECTED[k]))]
    episodes = meta["episodes"]
    for field, (check, meaning) in EPISODE_FIELDS.items():
        if problem := _column_problem(field, episodes, check, meaning):
            problems.append(problem)
    starts, ends = episodes["dataset_from_index"], episodes["dataset_to_index"]
    if not ends or starts != [0, *ends[:-1]] or ends[-1] != meta["total_frames"]:
        problems.append(
            f"meta/episodes: dataset_from_index {starts}, dataset_to_index {ends}: the episodes do not "
            f"cover frames 0..{meta['total_frames']} back to back, in order"
        )
    if not problems and len(set(episodes[f"source/{WRIST_SELF_FILTER_FIELD}"])) > 1:
        problems.append(
            f"meta/episodes: source/{WRIST_SELF_FILTER_FIELD} differs between episodes; a dataset is "
            "of one wrist depth kind (train on them as separate datasets)"
        )
    return problems


def _feature_problem(name: str, features: dict, expected: Expected) -> str | None:
    if name not in features:
        return f"{name}: missing; expected {expected.shown()}"
    feature = features[name]
    dtype, shape, names = feature.get("dtype"), list(feature.get("shape") or []), feature.get("names")
    if dtype not in FLOAT_DTYPES:
        return f"{name}: dtype {dtype}, expected {expected.shown()}"
    if len(shape) != expected.dims or (expected.last is not None and shape[-1] != expected.last):
        return f"{name}: shape {shape}, expected {expected.shown()}"
    if expected.names:
        if not isinstance(names, list):
            return f"{name}: names {names!r}, expected {expected.shown()}"
        lacking = [n for n in expected.names if n not in names]
        if lacking:
            return f"{name}: names {names} lack {', '.join(lacking)}; expected {expected.shown()}"
    return None


def _column_problem(field: str, episodes: dict, check, meaning: str) -> str | None:
    name = f"source/{field}"
    if name not in episodes:
        return f"meta/episodes: no column {name}; expected {meaning}"
    bad = next((i for i, v in enumerate(episodes[name]) if not check(v)), None)
    if bad is not None:
        return f"meta/episodes: {name} of episode {bad} is {episodes[name][bad]!r}; expected {meaning}"
    return None
