"""One observation pipeline for training data and online inference (the reference code has two
that differ): point-cloud subset, gripper-mapped proprio, and the G* map (GG-CNN quality on the
wrist depth image, the paper's filter, resized) or, for the ablation, the wrist RGB image."""

from __future__ import annotations

import numpy as np

from gadp_stack.core import GripperMapping
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.grasp.gstar import gstar
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.torch_runtime import torch


class ObservationPipeline:
    def __init__(self, cfg: PolicyConfig, grasp: GraspPredictor | None) -> None:
        if cfg.use_gstar and grasp is None:
            raise ValueError("use_gstar needs GG-CNN weights")
        self.cfg = cfg
        self.grasp = grasp

    def points(self, clouds: np.ndarray) -> np.ndarray:
        """`(..., P, 3)` farthest-point-sampled clouds -> their first `point_count` points (an FPS
        prefix is itself a farthest-point sample)."""
        if clouds.shape[-2] < self.cfg.point_count:
            raise ValueError(
                f"clouds have {clouds.shape[-2]} points, the policy needs {self.cfg.point_count}"
            )
        return np.ascontiguousarray(clouds[..., : self.cfg.point_count, :], dtype=np.float32)

    def state(self, proprio: np.ndarray, mapping: GripperMapping) -> np.ndarray:
        """Proprio rows `(N, 7)` as the policy sees them (mapped to the base gripper when enabled)."""
        rows = np.asarray(proprio, dtype=np.float64).reshape(-1, 7)
        return (mapping.map_proprio(rows) if self.cfg.use_mapping else rows).astype(np.float32)

    def maps(self, wrist_depth: np.ndarray, wrist_rgb: np.ndarray) -> np.ndarray:
        """`(N, H, W)` depth and `(N, H, W, 3)` RGB -> `(N, C, map_size, map_size)` float32
        (C = 0 for a method that reads no wrist image)."""
        size = (self.cfg.map_size, self.cfg.map_size)
        if self.cfg.map_channels == 0:
            return np.zeros((len(wrist_depth), 0, *size), dtype=np.float32)
        if self.cfg.use_gstar:
            g = torch.from_numpy(gstar(self.grasp.quality(np.asarray(wrist_depth))))[:, None]
            return torch.nn.functional.interpolate(g, size=size, mode="nearest").numpy()
        rgb = torch.from_numpy(np.asarray(wrist_rgb, dtype=np.float32) / 255.0).permute(0, 3, 1, 2)
        return torch.nn.functional.interpolate(rgb, size=size, mode="bilinear", align_corners=False).numpy()
