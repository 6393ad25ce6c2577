"""Sensing: the cameras' frames (at most at `camera_hz`, the wrist depth self-filtered) and the
proprio the policy reads, in the base gripper's TCP frame."""

from __future__ import annotations

import numpy as np

from gadp_stack.sim import cameras as cam
from gadp_stack.sim.cells import GripperCell
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.geometry import euler_xyz, jaw_width


def proprio(cell: GripperCell, base_tcp_length_m: float) -> np.ndarray:
    """`(x, y, z, roll, pitch, yaw, width)`: the TCP the base gripper would have on this flange,
    the flange's orientation and the mounted jaw's opening."""
    d = cell.data
    flange = d.site_xpos[cell.flange_site]
    rot = d.site_xmat[cell.flange_site].reshape(3, 3)
    base_frame_tcp = flange + rot[:, 2] * base_tcp_length_m
    return np.concatenate([base_frame_tcp, euler_xyz(rot), [jaw_width(cell.model, d, cell.pads)]])


def wrist_depth(cell: GripperCell, wrist: cam.Camera, self_filtered: bool) -> np.ndarray:
    """The wrist depth image, with the pixels that see the robot itself filled when
    `self_filtered` (one render pass either way: the depth pass already draws segment colours)."""
    if not self_filtered:
        return wrist.render_depth(cell.data)
    geom_ids, depth = wrist.render(cell.data, segmentation=True)
    return cam.fill_robot_pixels(depth, wrist.robot_mask(geom_ids, cell.robot_body_geom))


class FrameCapture:
    """The newest camera frames, rendered at most once per camera period."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.last_t = -np.inf
        self.frames: dict = {}

    def capture(self, cell: GripperCell, seed: int) -> None:
        """Renders the cameras now unless they rendered less than a camera period ago
        (`camera_hz` bounds the rate); observations read the newest frames."""
        d, cfg = cell.data, self.config
        if not cell.cameras or d.time - self.last_t < 1.0 / cfg.camera_hz - 1e-9:
            return
        self.last_t = d.time
        front, wrist = cell.cameras["front"], cell.cameras["wrist"]
        geom_ids, depth = front.render(d, segmentation=True)
        world = front.points_world(d, depth)
        cams = cfg.scene.spec.cameras
        crop = (np.array(cams.crop_min_m), np.array(cams.crop_max_m))
        self.frames = {
            "front_depth": depth,
            "point_cloud": cam.crop_and_sample(world, crop, cfg.point_count, seed=seed),
            "wrist_depth": wrist_depth(cell, wrist, cfg.wrist_self_filter),
            "camera_time_s": d.time,
            "wrist_rgb": wrist.render_rgb(d) if cfg.wrist_rgb else None,
            "front_rgb": front.render_rgb(d) if cfg.front_rgb else None,
        }
        if cfg.self_filter:
            keep = ~front.robot_mask(geom_ids, cell.robot_body_geom).reshape(-1)
            self.frames["point_cloud_self_filtered"] = cam.crop_and_sample(
                world[keep], crop, cfg.point_count, seed=seed
            )
