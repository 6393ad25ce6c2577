"""Training samples from a `gadp collect` dataset: observation histories and action chunks,
padded at episode edges by repeating the edge step (as Diffusion Policy's sequence sampler)."""

from __future__ import annotations

import glob
import hashlib
import os
import time
from pathlib import Path

import numpy as np

from gadp_stack.core import GripperMapping, GripperProfile
from gadp_stack.grasp import gstar as gstar_module
from gadp_stack.paths import BASE_GRIPPER, gripper_profile_path
from gadp_stack.policy import observation as observation_module
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.torch_runtime import torch
from gadp_stack.training.lerobot_data import is_lerobot_dataset, lerobot_training_data
from gadp_stack.training.training_data import TrainingData, zarr_training_data


def open_training_data(path: Path, keys: tuple[str, ...], read_frames: bool = True) -> TrainingData:
    """A `gadp collect` zarr or a LeRobot dataset with the frames of `keys` (the zarr's names), or
    a ValueError naming what is missing or wrong; `read_frames` False only checks a LeRobot
    dataset (a zarr's frames are read when sliced)."""
    if is_lerobot_dataset(path):
        return lerobot_training_data(path, keys, read_frames)
    return zarr_training_data(path)


def cloud_key(cfg: PolicyConfig) -> str:
    return "point_cloud_self_filtered" if cfg.self_filter else "point_cloud"


def frame_keys(cfg: PolicyConfig) -> tuple[str, ...]:
    """The arrays (`data/*`) a policy of `cfg` trains on."""
    keys = ["state", "action", cloud_key(cfg), "wrist_depth"]
    if cfg.wrist_channels and not cfg.use_gstar:
        keys.append("wrist_rgb")
    if cfg.front_channels:
        keys.append("front_rgb")
    return tuple(keys)


def provenance(path: Path, only_successful: bool = True) -> dict:
    """What a policy trained on `path` saw: the objects, grippers, seeds and start poses of the
    episodes it keeps (read from the dataset's episode records, without its frames)."""
    return open_training_data(path, (), read_frames=False).provenance(only_successful)


CACHE_KEY_CHARS = 16  # of the key's hex digest in a cache's name

# G* caches kept per dataset, the most recently used: enough for two policies trained in turn from
# one dataset (another GG-CNN, another map size), without every past key's file piling up.
GSTAR_CACHES_KEPT = 2


def wrist_maps(path: Path, data, pipeline: ObservationPipeline) -> np.ndarray:
    """The image channels the policy reads, for every frame of a dataset. G* maps are cached beside
    the dataset (GG-CNN on every frame was 9 of a 29 min training here), keyed by everything they
    depend on: the depth frames and their shape, the GG-CNN weights and code, the G* and resizing
    code, the map size and the torch version. A changed input is another key: no stale read."""
    depth = data["wrist_depth"][:]
    cfg = pipeline.cfg
    if cfg.front_channels and "front_rgb" not in data:
        raise ValueError(
            f"{path}: no data/front_rgb, which a {cfg.method} policy reads: collect the "
            "dataset again (`gadp collect` records the fixed camera's RGB since the DP baseline)"
        )
    front = pipeline.front_view(data["front_rgb"][:]) if cfg.front_channels else None
    if not cfg.use_gstar:
        wrist_rgb = data["wrist_rgb"][:] if cfg.wrist_channels else None
        return pipeline.stack(pipeline.wrist_view(depth, wrist_rgb), front)
    key = hashlib.sha256(depth.tobytes())
    key.update(str(depth.shape).encode())
    key.update(pipeline.grasp.fingerprint.encode())
    for module in (gstar_module, observation_module):
        key.update(Path(module.__file__).read_bytes())
    key.update(f"{cfg.map_size} {torch.__version__}".encode())
    cache = path.parent / f".{path.name}.gstar-{key.hexdigest()[:CACHE_KEY_CHARS]}.npy"
    try:
        gstar_maps = np.load(cache).astype(np.float32)
        _mark_used(cache)
    except FileNotFoundError:  # not cached yet (or pruned by another training just now)
        gstar_maps = pipeline.wrist_view(depth, None)
        try:  # G* is 0 or 1: stored as bytes
            # One writer's own file: data-parallel ranks on several hosts may write it at once.
            tmp = cache.with_name(f"{cache.stem}.{os.getpid()}.tmp.npy")
            np.save(tmp, gstar_maps.astype(np.uint8))
            tmp.replace(cache)
            _mark_used(cache)
            _prune_gstar_caches(path)
        except OSError:  # a read-only dataset folder: compute again next time
            pass
    return pipeline.stack(gstar_maps, front)


def _mark_used(cache: Path) -> None:
    """Stamps the cache's last use as its mtime, from the fine clock (the file system's own stamp
    is coarse: two uses a few milliseconds apart could tie)."""
    now = time.time_ns()
    try:
        os.utime(cache, ns=(now, now))
    except OSError:  # a read-only dataset folder
        pass


def _prune_gstar_caches(path: Path) -> None:
    # Exactly the caches' names: a `.tmp.npy` another process is writing is not one.
    pattern = f".{glob.escape(path.name)}.gstar-{'[0-9a-f]' * CACHE_KEY_CHARS}.npy"
    used = {}
    for cache in path.parent.glob(pattern):
        try:
            used[cache] = cache.stat().st_mtime_ns
        except FileNotFoundError:  # pruned by another training meanwhile
            pass
    for stale in sorted(used, key=used.get)[:-GSTAR_CACHES_KEPT]:
        stale.unlink(missing_ok=True)


def shift_clouds(points: torch.Tensor, max_shift_m: float, generator: torch.Generator) -> torch.Tensor:
    """`(B, To, N, 3)` clouds, each sample's moved by one uniform random x, y offset (the same over
    its observation history, as a calibration error of the fixed camera would be)."""
    offset = torch.zeros((points.shape[0], 1, 1, 3))
    offset[..., :2] = (2.0 * torch.rand((points.shape[0], 1, 1, 2), generator=generator) - 1.0) * max_shift_m
    return points + offset.to(points.device)


class DemoDataset(torch.utils.data.Dataset):
    """All steps of all successful episodes of one or more datasets (`gadp collect` zarrs or
    LeRobot datasets), preloaded as tensors (workers would only compete for the two cores).
    `provenance` lists what the policy was trained on: per dataset its path, object and the seeds
    and start poses of the episodes kept."""

    def __init__(
        self,
        paths: Path | list[Path],
        cfg: PolicyConfig,
        pipeline: ObservationPipeline,
        only_successful: bool = True,
    ) -> None:
        self.cfg = cfg
        base = GripperProfile.load(BASE_GRIPPER)
        parts: dict[str, list[np.ndarray]] = {"points": [], "state": [], "action": [], "map": []}
        obs_index, action_index, rows = [], [], []
        self.provenance = []
        offset = 0
        for path in [paths] if isinstance(paths, (str, Path)) else list(paths):
            source = open_training_data(Path(path), frame_keys(cfg))
            ends = source.episode_ends
            starts = np.concatenate([[0], ends[:-1]])
            keep = source.success if only_successful else np.ones(len(ends), dtype=bool)
            data = source.frames
            parts["points"].append(pipeline.points(data[cloud_key(cfg)][:]))
            # Proprio goes through the same mapping as online, for the gripper each demo was made with
            # (on a copy: a LeRobot dataset's frames are arrays, sliced as views).
            state = np.array(data["state"][:])
            for s, e, gripper in zip(starts, ends, source.grippers, strict=True):
                mounted = GripperProfile.load(gripper_profile_path(gripper))
                state[s:e] = pipeline.state(state[s:e], GripperMapping(base, mounted))
            parts["state"].append(state.astype(np.float32))
            parts["action"].append(data["action"][:].astype(np.float32))
            parts["map"].append(wrist_maps(Path(path), data, pipeline))
            c = cfg
            kept = [(i, s, e) for s, e, k in zip(starts, ends, keep, strict=True) if k for i in range(s, e)]
            if kept:
                i, s, e = (np.array(x)[:, None] for x in zip(*kept, strict=True))
                # Per sample: the observation and action steps it reads, clamped to its episode.
                obs_index.append(offset + np.clip(i + np.arange(-c.n_obs_steps + 1, 1), s, e - 1))
                action_index.append(offset + np.clip(i - c.action_start + np.arange(c.horizon), s, e - 1))
                rows.append(offset + i[:, 0])
            offset += int(ends[-1]) if len(ends) else 0
            self.provenance.append(source.provenance(only_successful))
        if not rows:
            raise ValueError(f"{paths}: no successful episode to train on")
        self.points = torch.from_numpy(np.concatenate(parts["points"]))
        self.state = torch.from_numpy(np.concatenate(parts["state"]))
        self.action = torch.from_numpy(np.concatenate(parts["action"]))
        self.map = torch.from_numpy(np.concatenate(parts["map"]))
        self.obs_index = torch.from_numpy(np.concatenate(obs_index))
        self.action_index = torch.from_numpy(np.concatenate(action_index))
        self.rows = torch.from_numpy(np.concatenate(rows))  # the dataset rows of the kept episodes

    def __len__(self) -> int:
        return len(self.obs_index)

    def batch(self, samples: torch.Tensor) -> dict[str, torch.Tensor]:
        obs, act = self.obs_index[samples], self.action_index[samples]
        return {
            "points": self.points[obs],
            "state": self.state[obs],
            "map": self.map[obs],
            "action": self.action[act],
        }

    def __getitem__(self, k: int) -> dict[str, torch.Tensor]:
        return {key: v[0] for key, v in self.batch(torch.tensor([k])).items()}
