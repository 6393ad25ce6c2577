"""Headless rendering (EGL through Mesa) and depth -> world-frame point clouds."""

from __future__ import annotations

import fpsample
import mujoco
import numpy as np

# Points kept for the policy: above the table (drops the table plane) and inside the cell.
CROP_MIN = np.array([0.2, -0.4, 0.004])
CROP_MAX = np.array([0.85, 0.45, 0.45])


class Camera:
    """One named camera with a renderer of its own resolution (RGB and depth share it)."""

    def __init__(self, model: mujoco.MjModel, name: str, size: tuple[int, int]) -> None:
        self.name = name
        self.height, self.width = size
        self.cam_id = model.camera(name).id
        self.fovy = float(model.cam_fovy[self.cam_id])
        self.renderer = mujoco.Renderer(model, self.height, self.width)
        flags = self.renderer.scene.flags
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
            flags[flag] = False

    def render_depth(self, data: mujoco.MjData) -> np.ndarray:
        self.renderer.enable_depth_rendering()
        try:
            self.renderer.update_scene(data, camera=self.cam_id)
            return self.renderer.render().astype(np.float32)
        finally:
            self.renderer.disable_depth_rendering()

    def render_rgb(self, data: mujoco.MjData) -> np.ndarray:
        self.renderer.update_scene(data, camera=self.cam_id)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()

    def points_world(self, data: mujoco.MjData, depth: np.ndarray) -> np.ndarray:
        """Back-projects a depth image (distance along the optical axis) to world points."""
        f = 0.5 * self.height / np.tan(np.deg2rad(self.fovy) / 2.0)
        v, u = np.indices(depth.shape, dtype=np.float32)
        x = (u + 0.5 - self.width / 2.0) / f * depth
        y = -(v + 0.5 - self.height / 2.0) / f * depth
        cam = np.stack([x, y, -depth], axis=-1).reshape(-1, 3)
        rot = data.cam_xmat[self.cam_id].reshape(3, 3)
        return cam @ rot.T + data.cam_xpos[self.cam_id]


def crop_and_sample(points: np.ndarray, count: int, seed: int = 0) -> np.ndarray:
    """Workspace crop, then farthest-point sampling to `count` points (float32, (count, 3)).
    With fewer points than `count` after the crop, points repeat (a near-empty view)."""
    keep = np.all((points >= CROP_MIN) & (points <= CROP_MAX), axis=1)
    cropped = points[keep].astype(np.float32)
    if len(cropped) == 0:
        return np.zeros((count, 3), dtype=np.float32)
    if len(cropped) <= count:
        idx = np.resize(np.arange(len(cropped)), count)
        return cropped[idx]
    idx = fpsample.bucket_fps_kdline_sampling(cropped, count, h=5, start_idx=seed % len(cropped))
    return cropped[np.asarray(idx, dtype=np.int64)]
