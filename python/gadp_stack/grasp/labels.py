"""Wrist depth images with analytic grasp labels, rendered in the emulator, to train GG-CNN (its
Cornell weights cannot be downloaded here).

Each sample mounts one of the shipped grippers (so the network sees every gripper's fingers in
the wrist view and learns to ignore them), places the block or the banana at a random pose,
teleports the arm (kinematic IK) to a random TCP pose above it (the hand-eye camera's scale
changes with height) and renders the wrist camera's depth and segmentation. The quality label
is 1 on the object's surface within `GRASP_RADIUS_M` of its grasp axis (the vertical line through
its centre) and 0 elsewhere (table, bin, fingers); the angle maps hold cos 2θ, sin 2θ of the jaw
direction across the object in the image, the width map the object width / `WIDTH_SCALE_M`.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.sim.env import PandaSim, SimConfig
from gadp_stack.sim.scene import SceneConfig

GRASP_RADIUS_M = 0.025
WIDTH_SCALE_M = 0.15
OBJECT_WIDTH_M = {"block": 0.05, "banana": 0.04}
IK_ITERATIONS = 60


def _teleport(sim: PandaSim, target: np.ndarray) -> None:
    """Moves the arm kinematically so that its TCP reaches `target` (tool down)."""
    ctrl = sim.controller
    for _ in range(IK_ITERATIONS):
        ctrl.servo(target, 0.05)
    sim.data.qpos[:7] = ctrl.q_des
    sim.data.qvel[:] = 0
    mujoco.mj_forward(sim.model, sim.data)


def render_dataset(count: int, seed: int, scene: SceneConfig = SceneConfig()) -> dict[str, np.ndarray]:
    """`count` labelled samples: wrist depth (N, H, W) and quality, cos, sin, width maps."""
    rng = np.random.default_rng(seed)
    size = scene.wrist_size
    out = {k: np.zeros((count, *size), dtype=np.float32) for k in ("depth", "quality", "cos", "sin", "width")}
    profiles = [GripperProfile.load(p) for p in sorted(GRIPPER_DIR.glob("G*.yaml"))]
    sims = {}
    for n in range(count):
        profile = profiles[n % len(profiles)]
        obj = "block" if rng.random() < 0.6 else "banana"
        key = (profile.name, obj)
        if key not in sims:
            cfg = SimConfig(render=True, scene=replace(scene, object=obj, randomize_object=True, object_region=((0.4, -0.2), (0.62, 0.1))))
            sims[key] = PandaSim(profile, cfg)
        sim = sims[key]
        sim.reset(int(rng.integers(1 << 30)))
        pos, yaw = sim.object_pose()
        low = profile.fingertip_below_tcp_m + 0.04
        target = np.array([pos[0] + rng.uniform(-0.06, 0.06), pos[1] + rng.uniform(-0.06, 0.06), rng.uniform(low, 0.32)])
        _teleport(sim, target)
        camera = sim.cameras["wrist"]
        depth = camera.render_depth(sim.data)
        renderer = camera.renderer
        renderer.enable_segmentation_rendering()
        renderer.update_scene(sim.data, camera=camera.cam_id)
        seg = renderer.render()[..., 0].copy()
        renderer.disable_segmentation_rendering()
        world = camera.points_world(sim.data, depth).reshape(*size, 3)
        m = sim.model
        body = np.where(seg >= 0, m.geom_bodyid[np.clip(seg, 0, None)], -1)
        mask = (body == sim.object_body) & (np.linalg.norm(world[..., :2] - pos[:2], axis=-1) < GRASP_RADIUS_M)
        cam_rot = sim.data.cam_xmat[camera.cam_id].reshape(3, 3)
        jaw = yaw + (np.pi / 2 if obj == "block" else 0.0) - np.arctan2(cam_rot[1, 0], cam_rot[0, 0])
        out["depth"][n] = depth
        out["quality"][n][mask] = 1.0
        out["cos"][n][mask] = np.cos(2 * jaw)
        out["sin"][n][mask] = np.sin(2 * jaw)
        out["width"][n][mask] = OBJECT_WIDTH_M[obj] / WIDTH_SCALE_M
    for sim in sims.values():
        for c in sim.cameras.values():
            c.close()
    return out
