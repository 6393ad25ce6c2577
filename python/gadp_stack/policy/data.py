"""Training samples from a `gadp collect` dataset: observation histories and action chunks,
padded at episode edges by repeating the edge step (as Diffusion Policy's sequence sampler)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import zarr

from gadp_stack.core import GripperMapping, GripperProfile
from gadp_stack.paths import BASE_GRIPPER, gripper_profile_path
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.sim.dataset import load_episode_ends
from gadp_stack.torch_runtime import torch


class DemoDataset(torch.utils.data.Dataset):
    """All steps of all successful episodes, preloaded as tensors (workers would only compete
    for the two cores)."""

    def __init__(self, path: Path, cfg: PolicyConfig, pipeline: ObservationPipeline, only_successful: bool = True) -> None:
        root = zarr.open_group(str(path), mode="r")
        ends = load_episode_ends(path)
        starts = np.concatenate([[0], ends[:-1]])
        keep = root["meta/episode_success"][:] if only_successful else np.ones(len(ends), dtype=bool)
        self.cfg = cfg
        data = root["data"]
        self.points = torch.from_numpy(pipeline.points(data["point_cloud"][:]))
        # Proprio goes through the same mapping as online, for the gripper each demo was made with.
        state = data["state"][:]
        base = GripperProfile.load(BASE_GRIPPER)
        for (s, e), record in zip(zip(starts, ends), root.attrs["episodes"]):
            mounted = GripperProfile.load(gripper_profile_path(record["gripper"]))
            state[s:e] = pipeline.state(state[s:e], GripperMapping(base, mounted))
        self.state = torch.from_numpy(state.astype(np.float32))
        self.action = torch.from_numpy(data["action"][:].astype(np.float32))
        self.map = torch.from_numpy(pipeline.maps(data["wrist_depth"][:], data["wrist_rgb"][:]))
        c = cfg
        rows = [(i, s, e) for s, e, k in zip(starts, ends, keep) if k for i in range(s, e)]
        i, s, e = (np.array(x)[:, None] for x in zip(*rows))
        # Per sample: the observation steps and the action steps it reads, clamped to its episode.
        self.obs_index = torch.from_numpy(np.clip(i + np.arange(-c.n_obs_steps + 1, 1), s, e - 1))
        self.rows = torch.from_numpy(i[:, 0])  # the dataset rows of the kept episodes
        self.action_index = torch.from_numpy(np.clip(i - c.action_start + np.arange(c.horizon), s, e - 1))

    def __len__(self) -> int:
        return len(self.obs_index)

    def batch(self, samples: torch.Tensor) -> dict[str, torch.Tensor]:
        obs, act = self.obs_index[samples], self.action_index[samples]
        return {"points": self.points[obs], "state": self.state[obs], "map": self.map[obs], "action": self.action[act]}

    def __getitem__(self, k: int) -> dict[str, torch.Tensor]:
        return {key: v[0] for key, v in self.batch(torch.tensor([k])).items()}
