"""One observation pipeline for training data and online inference (the reference code has two
that differ): point-cloud subset, gripper-mapped proprio, and the G* map (GG-CNN quality on the
wrist depth image, the paper's filter, resized) or the wrist RGB image (ours w/o G*, DP), and the
fixed camera's RGB image (DP)."""

from __future__ import annotations

import numpy as np

from gadp_stack.core import GripperMapping
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.grasp.gstar import gstar
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.torch_runtime import torch

RESIZE_BATCH = 256  # frames resized at a time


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

    def maps(
        self,
        wrist_depth: np.ndarray,
        wrist_rgb: np.ndarray | None,
        front_rgb: np.ndarray | None = None,
        quality: np.ndarray | None = None,
    ) -> np.ndarray:
        """`(N, H, W)` wrist depth, `(N, H, W, 3)` wrist RGB and fixed-camera RGB ->
        `(N, C, map_size, map_size)` float32: the wrist input's channels (G* or RGB), then the fixed
        camera's (C = 0 for a method that reads no image). `quality`: GG-CNN's maps of
        `wrist_depth`, when the caller has them already."""
        front = self.front_view(front_rgb) if self.cfg.front_channels else None
        return self.stack(self.wrist_view(wrist_depth, wrist_rgb, quality), front)

    def wrist_view(
        self, wrist_depth: np.ndarray, wrist_rgb: np.ndarray | None, quality: np.ndarray | None = None
    ) -> np.ndarray:
        """The wrist input's channels: G*, the RGB image, or none."""
        if self.cfg.use_gstar:
            if quality is None:
                quality = self.grasp.quality(np.asarray(wrist_depth))
            g = torch.from_numpy(gstar(quality))[:, None]
            size = (self.cfg.map_size, self.cfg.map_size)
            return torch.nn.functional.interpolate(g, size=size, mode="nearest").numpy()
        if self.cfg.wrist_channels:
            return self._rgb(wrist_rgb, "wrist_rgb")
        return np.zeros((len(wrist_depth), 0, self.cfg.map_size, self.cfg.map_size), dtype=np.float32)

    def front_view(self, front_rgb: np.ndarray | None) -> np.ndarray:
        """The fixed camera's RGB channels (for a method that reads them)."""
        return self._rgb(front_rgb, "front_rgb")

    @staticmethod
    def stack(wrist: np.ndarray, front: np.ndarray | None) -> np.ndarray:
        """The policy's image tensor: the wrist view's channels, then the fixed view's."""
        return wrist if front is None else np.concatenate([wrist, front], axis=1)

    def _rgb(self, images: np.ndarray | None, name: str) -> np.ndarray:
        """`(N, H, W, 3)` uint8 -> `(N, 3, map_size, map_size)` float32 in [0, 1], in slices (a
        dataset's frames as float32 at full size would not fit in memory)."""
        if images is None:
            raise ValueError(f"the policy reads {name}, and the observation has none")
        size = (self.cfg.map_size, self.cfg.map_size)
        out = []
        for i in range(0, len(images), RESIZE_BATCH):
            rgb = torch.from_numpy(np.asarray(images[i : i + RESIZE_BATCH], dtype=np.float32) / 255.0)
            out.append(
                torch.nn.functional.interpolate(
                    rgb.permute(0, 3, 1, 2), size=size, mode="bilinear", align_corners=False
                ).numpy()
            )
        return np.concatenate(out) if out else np.zeros((0, 3, *size), dtype=np.float32)
