"""One dataset as training reads it, whichever its format (a `gadp collect` zarr here, a LeRobot
dataset in training/lerobot_data.py): its frames by the zarr's array names and, per episode,
what sampling and the checkpoint's record of its training data need."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gadp_stack.data.dataset import open_dataset


@dataclass(frozen=True)
class TrainingData:
    """`frames` maps the zarr's names (`data/*` of data/dataset.py) to (N, ...) arrays, read when
    sliced; the episode fields have one entry per episode, in frame order."""

    path: Path
    frames: Mapping
    episode_ends: np.ndarray
    success: np.ndarray
    seeds: np.ndarray
    objects: list[str]
    grippers: list[str]
    object_poses: np.ndarray
    start_offsets_m: np.ndarray
    wrist_self_filter: bool

    def provenance(self, only_successful: bool = True) -> dict:
        """What a policy trained on this dataset saw: the objects, grippers, seeds and start poses
        of the episodes it keeps."""
        keep = self.success if only_successful else np.ones(len(self.episode_ends), dtype=bool)
        return {
            "path": str(self.path),
            "objects": sorted({o for o, k in zip(self.objects, keep, strict=True) if k}),
            "grippers": sorted({g for g, k in zip(self.grippers, keep, strict=True) if k}),
            "seeds": [int(x) for x in self.seeds[keep]],
            "object_poses": np.round(self.object_poses[keep], 5).tolist(),
            "start_offsets_m": np.round(self.start_offsets_m[keep], 5).tolist(),
            "wrist_self_filter": self.wrist_self_filter,
        }


def zarr_training_data(path: Path) -> TrainingData:
    """A `gadp collect` dataset (refused with data/dataset.py's ValueError); frames stay on disk
    until sliced."""
    root = open_dataset(path)
    records = root.attrs["episodes"]
    return TrainingData(
        path=path,
        frames=root["data"],
        episode_ends=np.asarray(root["meta/episode_ends"][:]),
        success=np.asarray(root["meta/episode_success"][:], dtype=bool),
        seeds=np.asarray(root["meta/episode_seed"][:]),
        objects=[r["object"] for r in records],
        grippers=[r["gripper"] for r in records],
        object_poses=np.asarray(root["meta/episode_object_pose"][:]),
        start_offsets_m=np.asarray(root["meta/episode_start_offset_m"][:]),
        # Datasets written before the wrist self-filter existed hold the raw wrist depth.
        wrist_self_filter=bool(root.attrs.get("wrist_self_filter", False)),
    )
