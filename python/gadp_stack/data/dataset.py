"""Demonstration datasets in zarr, laid out like Diffusion Policy's replay buffer:

```
PATH/
  data/point_cloud   (N, P, 3) float32   world-frame points, front depth camera, cropped, FPS
  data/point_cloud_self_filtered (N, P, 3) float32  the same without the robot's own points
  data/wrist_rgb     (N, H, W, 3) uint8
  data/front_rgb     (N, H, W, 3) uint8     the fixed camera's image (datasets since the DP baseline)
  data/wrist_depth   (N, H, W) float32  metres along the optical axis
  data/state         (N, 7) float32     x, y, z, roll, pitch, yaw, width (base gripper TCP frame)
  data/action        (N, 8) float32     dx, dy, dz, droll, dpitch, dyaw, open, close
  data/timestamp     (N,) float64       sim time the action was issued
  data/camera_timestamp (N,) float64    sim time of the camera frames in the observation
  meta/episode_ends  (E,) int64         exclusive end index of each episode in data/*
  meta/episode_seed, episode_success, episode_collisions, episode_min_clearance_m
  meta/episode_object_pose (E, 3)        object x, y, yaw at the start
  meta/episode_start_offset_m (E, 3)     TCP start offset from the home pose
  attrs: format, version, wrist_self_filter (whether wrist_depth had the robot's own pixels filled
         in, `SimConfig.wrist_self_filter`), and per-episode records (gripper, profile id, object, outcome)
```
Every step is one observation and the action taken from it (2 Hz)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zarr

FORMAT = "gadp-replay-buffer"
VERSION = 2
STEP_CHUNK = 64


class DemoWriter:
    """Appends whole episodes; a partly recorded episode is never written."""

    def __init__(
        self,
        path: Path,
        point_count: int,
        wrist_size: tuple[int, int],
        wrist_self_filter: bool,
        front_size: tuple[int, int] | None = None,
    ) -> None:
        """`front_size` records the fixed camera's RGB image at that size (None: not at all)."""
        # Zarr format 2: the format Diffusion Policy's ReplayBuffer (zarr 2.x) opens.
        self.root = zarr.open_group(str(path), mode="w", zarr_format=2)
        h, w = wrist_size
        data = self.root.create_group("data")
        meta = self.root.create_group("meta")
        specs = {
            "point_cloud": ((point_count, 3), "float32"),
            "point_cloud_self_filtered": ((point_count, 3), "float32"),
            "wrist_rgb": ((h, w, 3), "uint8"),
            "wrist_depth": ((h, w), "float32"),
            "state": ((7,), "float32"),
            "action": ((8,), "float32"),
            "timestamp": ((), "float64"),
            "camera_timestamp": ((), "float64"),
        }
        if front_size is not None:
            specs["front_rgb"] = ((*front_size, 3), "uint8")
        self.data = {
            k: data.create_array(k, shape=(0, *s), chunks=(STEP_CHUNK, *s), dtype=t)
            for k, (s, t) in specs.items()
        }
        meta_specs = {
            "episode_ends": "int64",
            "episode_seed": "int64",
            "episode_success": "bool",
            "episode_collisions": "int64",
            "episode_min_clearance_m": "float64",
        }
        self.meta = {
            k: meta.create_array(k, shape=(0,), chunks=(1024,), dtype=t) for k, t in meta_specs.items()
        }
        for k in ("episode_object_pose", "episode_start_offset_m"):
            self.meta[k] = meta.create_array(k, shape=(0, 3), chunks=(1024, 3), dtype="float64")
        self.records: list[dict] = []
        self.steps = 0
        self.root.attrs.update(
            {"format": FORMAT, "version": VERSION, "wrist_self_filter": wrist_self_filter, "episodes": []}
        )

    def add_episode(self, steps: list[dict], outcome: dict, profile_id: str) -> None:
        if not steps:
            raise ValueError("an episode needs at least one step")
        for key, array in self.data.items():
            array.append(np.stack([s[key] for s in steps]).astype(array.dtype))
        self.steps += len(steps)
        values = {
            "episode_ends": self.steps,
            "episode_seed": outcome["seed"],
            "episode_success": outcome["success"],
            "episode_collisions": outcome["collisions"],
            "episode_min_clearance_m": outcome["min_clearance_m"],
            "episode_object_pose": outcome["object_pose"],
            "episode_start_offset_m": outcome["start_offset_m"],
        }
        for key, value in values.items():
            self.meta[key].append(np.array([value], dtype=self.meta[key].dtype))
        self.records.append({**outcome, "profile_id": profile_id, "steps": len(steps)})
        self.root.attrs["episodes"] = self.records


def open_dataset(path: Path) -> zarr.Group:
    """A `gadp collect` dataset of this version, or a ValueError naming the file and attribute."""
    if not Path(path).is_dir():
        raise ValueError(f"{path}: no such dataset folder (a `gadp collect` dataset is a zarr folder)")
    root = zarr.open_group(str(path), mode="r")
    if root.attrs.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} dataset (attrs.format = {root.attrs.get('format')!r})")
    if root.attrs.get("version") != VERSION:
        raise ValueError(
            f"{path}: attrs.version = {root.attrs.get('version')!r}, this code reads version {VERSION}: "
            "re-collect it"
        )
    return root


def load_episode_ends(path: Path) -> np.ndarray:
    return np.asarray(open_dataset(path)["meta/episode_ends"][:])
