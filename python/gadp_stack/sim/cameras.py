"""Headless rendering (EGL through Mesa) and depth -> world-frame point clouds."""

from __future__ import annotations

import fpsample
import mujoco
import numpy as np


class Camera:
    """One named camera with a renderer of its own resolution (RGB and depth share it)."""

    def __init__(self, model: mujoco.MjModel, name: str, size: tuple[int, int]) -> None:
        self.name = name
        self.height, self.width = size
        self.cam_id = model.camera(name).id
        self.fovy = float(model.cam_fovy[self.cam_id])
        self.renderer = mujoco.Renderer(model, self.height, self.width)
        # Camera-frame direction of each pixel per metre of depth (f = H / (2 tan(fovy / 2))).
        f = 0.5 * self.height / np.tan(np.deg2rad(self.fovy) / 2.0)
        v, u = np.indices(size, dtype=np.float32)
        self._rays = np.stack(
            [
                (u + 0.5 - self.width / 2.0) / f,
                -(v + 0.5 - self.height / 2.0) / f,
                -np.ones(size, dtype=np.float32),
            ],
            axis=-1,
        ).reshape(-1, 3)
        flags = self.renderer.scene.flags
        for flag in (
            mujoco.mjtRndFlag.mjRND_SHADOW,
            mujoco.mjtRndFlag.mjRND_REFLECTION,
            mujoco.mjtRndFlag.mjRND_SKYBOX,
        ):
            flags[flag] = False

    def render_depth(self, data: mujoco.MjData) -> np.ndarray:
        return self.render(data, color=False)[1]

    def render_rgb(self, data: mujoco.MjData) -> np.ndarray:
        self.renderer.update_scene(data, camera=self.cam_id)
        return self.renderer.render()

    def render(
        self, data: mujoco.MjData, color: bool = True, segmentation: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """One render pass read twice: `(H, W, 3)` RGB (or, with `segmentation`, `(H, W)` the id of
        the geom each pixel sees, -1 for none) and `(H, W)` float32 depth along the optical axis.
        Reading colour and depth from the same pass halves the software rasteriser's work."""
        r = self.renderer
        r.update_scene(data, camera=self.cam_id)
        flags = r.scene.flags
        saved = flags.copy()
        if segmentation or not color:  # id colours, as mujoco.Renderer uses for its depth too
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
            flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            if r._gl_context:
                r._gl_context.make_current()
            mujoco.mjr_render(r._rect, r.scene, r._mjr_context)
            rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
            zbuffer = np.empty((self.height, self.width), dtype=np.float32)
            mujoco.mjr_readPixels(rgb, zbuffer, r._rect, r._mjr_context)
        finally:
            flags[:] = saved
        if r._gl_context:  # EGL, OSMesa and GLFW read the image bottom row first
            rgb, zbuffer = rgb[::-1], zbuffer[::-1]
        depth = self._metric_depth(zbuffer)
        if not segmentation:
            return rgb, depth
        segment = (
            rgb[..., 0].astype(np.int64)
            | (rgb[..., 1].astype(np.int64) << 8)
            | (rgb[..., 2].astype(np.int64) << 16)
        )
        scene = r.scene
        geom_of_segment = np.full(scene.ngeom + 1, -1, dtype=np.int64)  # segment 0 is the background
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if g.objtype == int(mujoco.mjtObj.mjOBJ_GEOM):
                geom_of_segment[g.segid + 1] = g.objid
        return geom_of_segment[np.clip(segment, 0, scene.ngeom)], depth

    def _metric_depth(self, zbuffer: np.ndarray) -> np.ndarray:
        """Reversed-Z buffer values (the renderer's `mjDEPTH_ZEROFAR` read mode) to metres,
        through the inverse of the perspective projection between the model's clip planes."""
        m = self.renderer.model
        near = np.float32(m.vis.map.znear * m.stat.extent)
        far = np.float32(m.vis.map.zfar * m.stat.extent)
        c = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
        return (d / (zbuffer.astype(np.float64) + c)).astype(np.float32)

    def robot_mask(self, geom_ids: np.ndarray, robot_geom: np.ndarray) -> np.ndarray:
        """`(H, W)` bool: pixels that see the robot itself. A real robot's self-filter renders its
        own model at the measured joint state for this; here the emulator's model is that model."""
        return (geom_ids >= 0) & robot_geom[np.clip(geom_ids, 0, len(robot_geom) - 1)]

    def close(self) -> None:
        self.renderer.close()

    def points_world(self, data: mujoco.MjData, depth: np.ndarray) -> np.ndarray:
        """Back-projects a depth image (distance along the optical axis) to world points."""
        cam = self._rays * depth.reshape(-1, 1)
        rot = data.cam_xmat[self.cam_id].reshape(3, 3)
        return cam @ rot.T.astype(np.float32) + data.cam_xpos[self.cam_id].astype(np.float32)


def fill_robot_pixels(depth: np.ndarray, robot: np.ndarray) -> np.ndarray:
    """A depth image with the pixels in `robot` set to the median depth of the others (the scene
    behind the robot, as near as one number says it). Unchanged when the robot fills no pixel or
    every pixel (then nothing says what lies behind it)."""
    if not robot.any() or robot.all():
        return depth
    filled = depth.copy()
    filled[robot] = np.median(depth[~robot])
    return filled


def crop_and_sample(
    points: np.ndarray, crop: tuple[np.ndarray, np.ndarray], count: int, seed: int = 0
) -> np.ndarray:
    """The points inside the cell's crop box `(min, max)` (above the table, which drops its plane,
    and inside the cell), then farthest-point sampling to `count` points (float32, (count, 3)).
    With fewer points than `count` after the crop, points repeat (a near-empty view)."""
    keep = np.all((points >= crop[0]) & (points <= crop[1]), axis=1)
    cropped = points[keep].astype(np.float32)
    if len(cropped) == 0:
        return np.zeros((count, 3), dtype=np.float32)
    if len(cropped) <= count:
        idx = np.resize(np.arange(len(cropped)), count)
        return cropped[idx]
    idx = fpsample.bucket_fps_kdline_sampling(cropped, count, h=5, start_idx=seed % len(cropped))
    return cropped[np.asarray(idx, dtype=np.int64)]
