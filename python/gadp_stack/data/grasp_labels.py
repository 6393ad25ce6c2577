"""Wrist depth images with analytic grasp labels, rendered in the emulator, to train GG-CNN (its
Cornell weights cannot be downloaded here) and to measure it.

Training renders (`render_training_set`) mount only the base gripper G0 and show the pink block
or one of a pool of procedural boxes, cylinders and capsules (`random_shape`): never the banana
and never another gripper, which the evaluation calls unseen. Evaluation renders
(`render_eval_set`) mount any gripper on the block or the banana, and draw their reset seeds from
`EVAL_SEEDS`, a range disjoint from the training renders' `TRAIN_SEEDS`.

Each sample places the object at a random pose, teleports the arm (kinematic IK) to a random TCP
pose above it (the hand-eye camera's scale changes with height) and renders the wrist camera's
depth and segmentation. The quality label is 1 on the object's surface within `GRASP_RADIUS_M` of
its grasp axis (the vertical line through its centre) and 0 elsewhere (table, bin, fingers); the
angle maps hold cos 2θ, sin 2θ of the jaw direction across the object in the image, the width map
the object's width across the jaws / `WIDTH_SCALE_M`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from gadp_stack.core import GripperProfile
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.seeds import GRASP_LABEL_SEEDS
from gadp_stack.sim.cameras import Camera
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import (
    PROCEDURAL_OBJECT,
    SHAPE_KINDS,
    ProceduralShape,
    SceneConfig,
    ShapeRanges,
)

GRASP_RADIUS_M = 0.025
WIDTH_SCALE_M = 0.15
# The objects GG-CNN's transfer is scored on (it trains on procedural shapes only), in the order
# that seeds their label streams, and their widths across the jaws where the labels put them: the
# block's side, the banana's middle capsule's diameter (configs/objects/).
TRANSFER_OBJECTS = ("block", "banana")
OBJECT_WIDTH_M = {"block": 0.05, "banana": 0.04}
IK_ITERATIONS = 60
# Reset seeds (they place the object), [start, stop): the label renders' own range (apart from
# demonstrations and policy evaluations), split so that training and evaluation never share one.
TRAIN_SEEDS = (GRASP_LABEL_SEEDS.start, GRASP_LABEL_SEEDS.start + len(GRASP_LABEL_SEEDS) // 2)
EVAL_SEEDS = (TRAIN_SEEDS[1], GRASP_LABEL_SEEDS.stop)
# Share of training samples on the block; the rest are on procedural shapes.
BLOCK_FRACTION = 0.3
# Compiling a scene takes about 2 s, a sample about 0.1 s: each procedural shape is built once
# and rendered this many times (at new poses) rather than once per sample.
SAMPLES_PER_SHAPE = 30
# Procedural shapes a closing 8 cm jaw can take: widths across the jaws, heights, lengths.
SHAPE_WIDTH_M = (0.02, 0.06)
SHAPE_HEIGHT_M = (0.02, 0.08)
SHAPE_LENGTH_MAX_M = 0.12
LABEL_SHAPES = ShapeRanges(SHAPE_WIDTH_M, SHAPE_HEIGHT_M, SHAPE_LENGTH_MAX_M, capsule_overhang_m=0.01)
SHAPE_YAW_RANGE_RAD = np.pi  # shapes lie at any yaw; the block keeps the scene's range
# Where the object is placed: clear of the bin's near wall (y = 0.1 m) by the largest shape's half
# length, since an object placed into the wall is thrown out or left tilted when the scene settles.
LABEL_OBJECT_REGION = ((0.4, -0.2), (0.62, 0.03))
# Random TCP targets: this far from the object in x and y, up to this height (m).
TCP_OFFSET_XY_M = 0.06
TCP_MAX_Z_M = 0.32
# The lowest TCP: fingertips this far above the table, or 1 cm below a taller object's top.
TCP_MIN_TIP_Z_M = 0.04
TIP_BELOW_TOP_M = 0.01
# Random-stream ids, so that the training, held-out and evaluation renders draw different poses.
TRAIN_STREAM, HELD_OUT_STREAM, EVAL_STREAM = 0, 1, 2


@dataclass
class LabelledDepth:
    """Rendered samples: wrist depth `(N, H, W)` and the label maps, with what made each sample
    (the mounted gripper's name, the object's name or shape kind, the reset seed)."""

    depth: np.ndarray
    quality: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    width: np.ndarray
    gripper: list[str]
    object: list[str]
    reset_seed: np.ndarray
    shapes: list[ProceduralShape]  # the procedural shapes built, in order

    def __len__(self) -> int:
        return len(self.depth)

    def maps(self) -> np.ndarray:
        """`(N, 4, H, W)` targets in the network's head order: quality, cos, sin, width."""
        return np.stack([self.quality, self.cos, self.sin, self.width], axis=1)


def random_shape(rng: np.random.Generator, kind: str) -> ProceduralShape:
    """A box, cylinder or capsule of random size that a closing 8 cm jaw can take."""
    return ProceduralShape.draw(rng, kind, LABEL_SHAPES)


def _teleport(sim: PandaSim, target: np.ndarray) -> None:
    """Moves the arm kinematically so that its TCP reaches `target` (tool down)."""
    ctrl = sim.controller
    for _ in range(IK_ITERATIONS):
        ctrl.servo(target, 0.05)
    sim.data.qpos[:7] = ctrl.q_des
    sim.data.qvel[:] = 0
    mujoco.mj_forward(sim.model, sim.data)


class _LabelCell:
    """One gripper and one object, compiled once and rendered many times. Only the wrist camera
    gets a renderer (the sim's own cameras would render the front view at every reset)."""

    def __init__(self, profile: GripperProfile, scene: SceneConfig) -> None:
        self.profile, self.scene = profile, scene
        self.sim = PandaSim(profile, SimConfig(render=False, scene=scene))
        self.wrist = Camera(self.sim.model, "wrist", scene.layout().wrist_size)
        if scene.object == PROCEDURAL_OBJECT:
            shape = scene.shape
            self.name, self.width_m, self.height_m = shape.kind, shape.width_m, shape.height_m
        else:
            (_, _, bottom), (_, _, top) = scene.object_profile.extent_m()
            self.name, self.width_m, self.height_m = scene.object, OBJECT_WIDTH_M[scene.object], top - bottom
        # The block is labelled with the jaws across its body y; the banana (turned by pi/2 in
        # `PandaSim.reset`) and the procedural shapes have their width along body x.
        self.jaw_offset_rad = np.pi / 2 if scene.object == "block" else 0.0

    def close(self) -> None:
        self.wrist.close()
        self.sim.close()

    def render(self, rng: np.random.Generator, reset_seed: int) -> tuple[np.ndarray, ...]:
        """Depth, quality, cos, sin and width maps of one sample."""
        sim, camera = self.sim, self.wrist
        sim.reset(reset_seed)
        pos, yaw = sim.object_pose()
        low = self.profile.fingertip_below_tcp_m + max(TCP_MIN_TIP_Z_M, self.height_m - TIP_BELOW_TOP_M)
        offset = rng.uniform(-TCP_OFFSET_XY_M, TCP_OFFSET_XY_M, size=2)
        _teleport(sim, np.array([pos[0] + offset[0], pos[1] + offset[1], rng.uniform(low, TCP_MAX_Z_M)]))
        # Geom ids and depth from one render pass: the labels cannot come out of register with
        # the image (two passes read by different code paths once did, flipped).
        geom, depth = camera.render(sim.data, segmentation=True)
        body = np.where(geom >= 0, sim.model.geom_bodyid[np.clip(geom, 0, None)], -1)
        world = camera.points_world(sim.data, depth).reshape(*depth.shape, 3)
        near_axis = np.linalg.norm(world[..., :2] - pos[:2], axis=-1) < GRASP_RADIUS_M
        mask = (body == sim.object_body) & near_axis
        cam_rot = sim.data.cam_xmat[camera.cam_id].reshape(3, 3)
        jaw = yaw + self.jaw_offset_rad - np.arctan2(cam_rot[1, 0], cam_rot[0, 0])
        quality = mask.astype(np.float32)
        width = quality * (self.width_m / WIDTH_SCALE_M)
        return depth, quality, quality * np.cos(2 * jaw), quality * np.sin(2 * jaw), width


def _render(
    groups: list[tuple[GripperProfile, SceneConfig, int]],
    rng: np.random.Generator,
    seeds: tuple[int, int],
    on_sample: Callable[[], None] | None,
) -> LabelledDepth:
    """Renders `count` samples of each `(gripper, scene, count)` group, one cell built at a time."""
    total = sum(count for *_, count in groups)
    h, w = groups[0][1].layout().wrist_size
    maps = {k: np.zeros((total, h, w), dtype=np.float32) for k in ("depth", "quality", "cos", "sin", "width")}
    grippers, objects, shapes = [], [], []
    reset_seeds = rng.integers(*seeds, size=total)
    n = 0
    for profile, scene, count in groups:
        if count == 0:
            continue
        cell = _LabelCell(profile, scene)
        try:
            for _ in range(count):
                for key, image in zip(maps, cell.render(rng, int(reset_seeds[n])), strict=True):
                    maps[key][n] = image
                grippers.append(profile.name)
                objects.append(cell.name)
                n += 1
                if on_sample is not None:
                    on_sample()
        finally:
            cell.close()
        if scene.shape is not None:
            shapes.append(scene.shape)
    return LabelledDepth(**maps, gripper=grippers, object=objects, reset_seed=reset_seeds, shapes=shapes)


def render_training_set(
    count: int,
    seed: int,
    scene: SceneConfig = SceneConfig(),
    held_out: bool = False,
    samples_per_shape: int = SAMPLES_PER_SHAPE,
    on_sample: Callable[[], None] | None = None,
) -> LabelledDepth:
    """`count` samples with G0 mounted: `BLOCK_FRACTION` of them on the block, the rest on a pool
    of procedural shapes (`samples_per_shape` each, kinds in turn). `held_out` draws the same
    distribution with evaluation seeds (new shapes, new poses): the in-distribution check."""
    if count < 1:
        raise ValueError(f"count = {count}: expected at least 1 sample")
    if samples_per_shape < 1:
        raise ValueError(f"samples_per_shape = {samples_per_shape}: expected at least 1")
    rng = np.random.default_rng([seed, HELD_OUT_STREAM if held_out else TRAIN_STREAM])
    g0 = GripperProfile.load(BASE_GRIPPER)
    region = replace(
        scene, object="block", shape=None, randomize_object=True, object_region=LABEL_OBJECT_REGION
    )
    n_block = int(round(BLOCK_FRACTION * count))
    groups = [(g0, region, n_block)]
    n_shape_samples = count - n_block
    pool = -(-n_shape_samples // samples_per_shape)
    for i, n in enumerate(np.array_split(np.arange(n_shape_samples), pool) if pool else []):
        shape = random_shape(rng, SHAPE_KINDS[i % len(SHAPE_KINDS)])
        shape_scene = replace(
            region, object=PROCEDURAL_OBJECT, shape=shape, object_yaw_range_rad=SHAPE_YAW_RANGE_RAD
        )
        groups.append((g0, shape_scene, len(n)))
    return _render(groups, rng, EVAL_SEEDS if held_out else TRAIN_SEEDS, on_sample)


def render_eval_set(
    count: int,
    seed: int,
    gripper: GripperProfile,
    obj: str,
    scene: SceneConfig = SceneConfig(),
    on_sample: Callable[[], None] | None = None,
) -> LabelledDepth:
    """`count` samples with `gripper` mounted on `obj` (the block or the banana), reset seeds
    from `EVAL_SEEDS`: the transfer to grippers and objects the network never saw."""
    if obj not in TRANSFER_OBJECTS:
        raise ValueError(f"obj = {obj!r}: expected one of {TRANSFER_OBJECTS}")
    if count < 1:
        raise ValueError(f"count = {count}: expected at least 1 sample")
    # One stream per (gripper, object): sets do not repeat each other's poses.
    stream = [seed, EVAL_STREAM, int.from_bytes(gripper.name.encode(), "little"), TRANSFER_OBJECTS.index(obj)]
    region = replace(scene, object=obj, shape=None, randomize_object=True, object_region=LABEL_OBJECT_REGION)
    return _render([(gripper, region, count)], np.random.default_rng(stream), EVAL_SEEDS, on_sample)
