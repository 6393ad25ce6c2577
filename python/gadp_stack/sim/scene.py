"""The pick-and-place cell: table, Panda arm with the mounted gripper, the object (pink block, an
unseen banana, or a procedural training shape for GG-CNN), the bin to place it in, a fixed depth
camera (stands for the D455) and a wrist RGB-D camera (stands for the Kinect)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gadp_stack.sim.assets import panda_arm_xml
from gadp_stack.sim.grippers import ADAPTER_RADIUS_M, FINGERTIP_REACH_ERROR_MAX_M, GripperBuild

PHYSICS_TIMESTEP_S = 0.002  # 500 Hz
# Menagerie's Panda joint servo gains; kv = kp / 10. Torque limits: 87 N m (joints 1-4), 12 N m (5-7).
ARM_KP = (4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0)
ARM_FORCE_LIMIT_NM = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
ARM_HOME_Q = (0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853)
OBJECTS = ("block", "banana")
# A box, cylinder or capsule described by `SceneConfig.shape`: GG-CNN's training objects, so that
# the evaluation objects (the banana above all) stay unseen by the grasp network.
PROCEDURAL_OBJECT = "procedural"
SHAPE_KINDS = ("box", "cylinder", "capsule")
# Widths must leave the narrowest shipped jaw (G4, 7.5 cm) room to close on the shape.
SHAPE_WIDTH_RANGE_M = (0.01, 0.07)
SHAPE_LENGTH_MAX_M = 0.15
SHAPE_HEIGHT_RANGE_M = (0.01, 0.1)
SHAPE_MASS_KG = 0.1
BLOCK_HALF_M = 0.025
BLOCK_MASS_KG = 0.1
BANANA_ARC_RADIUS_M = 0.08
BANANA_SEGMENT_RADIUS_M = 0.02
BANANA_SEGMENTS = 5
BANANA_ARC_RAD = 1.6
BANANA_MASS_KG = 0.12
BIN_INNER_HALF_M = 0.09
BIN_WALL_HEIGHT_M = 0.06
BIN_WALL_THICKNESS_M = 0.01
TABLE_HALF = (0.7, 0.7, 0.02)
TABLE_CENTER_XY = (0.45, 0.0)
# Largest calibration error of a gripper's TCP length the emulator models (2 cm: a wrong adapter).
TCP_LENGTH_ERROR_MAX_M = 0.02
# A table calibrated more than 2 cm off is a set-up fault, not a calibration error.
TABLE_HEIGHT_ERROR_MAX_M = 0.02


@dataclass(frozen=True)
class ShapeRanges:
    """Where random procedural shapes are drawn from (m): width, height, the longest length, and
    how much longer than wide a capsule is at least."""

    width_m: tuple[float, float]
    height_m: tuple[float, float]
    length_max_m: float
    capsule_overhang_m: float


@dataclass(frozen=True)
class ProceduralShape:
    """A procedural object, in its body frame: `width_m` along x (across the jaws: the grasp closes
    along body x), `length_m` along y, `height_m` along z. Per kind:
    box: width x length x height, width <= length (the jaws close on the narrow side);
    cylinder: upright and round, so length_m == width_m (the diameter);
    capsule: lying along y, round section, so height_m == width_m (the diameter) and
    length_m > width_m (end to end, caps included). Validated at construction."""

    kind: str
    width_m: float
    length_m: float
    height_m: float

    @classmethod
    def box(cls, width_m: float, length_m: float, height_m: float) -> ProceduralShape:
        return cls("box", width_m, length_m, height_m)

    @classmethod
    def cylinder(cls, diameter_m: float, height_m: float) -> ProceduralShape:
        return cls("cylinder", diameter_m, diameter_m, height_m)

    @classmethod
    def capsule(cls, diameter_m: float, length_m: float) -> ProceduralShape:
        return cls("capsule", diameter_m, length_m, diameter_m)

    @classmethod
    def draw(cls, rng: np.random.Generator, kind: str, ranges: ShapeRanges) -> ProceduralShape:
        """A shape of `kind` with sizes drawn uniformly from `ranges` (width first, then length or
        height: the draw order is part of what a seed reproduces)."""
        width = float(rng.uniform(*ranges.width_m))
        if kind == "box":
            length = float(rng.uniform(width, ranges.length_max_m))
            return cls.box(width, length, float(rng.uniform(*ranges.height_m)))
        if kind == "cylinder":
            return cls.cylinder(width, float(rng.uniform(*ranges.height_m)))
        if kind == "capsule":
            return cls.capsule(
                width, float(rng.uniform(width + ranges.capsule_overhang_m, ranges.length_max_m))
            )
        raise ValueError(f"shape kind = {kind!r}: expected one of {SHAPE_KINDS}")

    def __post_init__(self) -> None:
        if self.kind not in SHAPE_KINDS:
            raise ValueError(f"shape.kind = {self.kind!r}: expected one of {SHAPE_KINDS}")
        for name in ("width_m", "length_m", "height_m"):
            value = getattr(self, name)
            is_number = isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
            if not (is_number and np.isfinite(value)):
                raise ValueError(f"shape.{name} = {value!r}: expected a finite number of metres")
        w, length, h = self.width_m, self.length_m, self.height_m
        if not (SHAPE_WIDTH_RANGE_M[0] <= w <= SHAPE_WIDTH_RANGE_M[1]):
            raise ValueError(f"shape.width_m = {w}: expected {SHAPE_WIDTH_RANGE_M} m (jaws must close on it)")
        if not (w <= length <= SHAPE_LENGTH_MAX_M):
            raise ValueError(f"shape.length_m = {length}: expected width_m ({w})..{SHAPE_LENGTH_MAX_M} m")
        if not (SHAPE_HEIGHT_RANGE_M[0] <= h <= SHAPE_HEIGHT_RANGE_M[1]):
            raise ValueError(f"shape.height_m = {h}: expected {SHAPE_HEIGHT_RANGE_M} m")
        if self.kind == "cylinder" and length != w:
            raise ValueError(f"shape.length_m = {length}: a cylinder is round, expected width_m ({w})")
        if self.kind == "capsule" and h != w:
            raise ValueError(f"shape.height_m = {h}: a capsule's section is round, expected width_m ({w})")
        if self.kind == "capsule" and length <= w:
            raise ValueError(f"shape.length_m = {length}: a capsule must be longer than its width_m ({w})")


@dataclass(frozen=True)
class SceneConfig:
    """Scene layout; validated at construction."""

    object: str = "block"
    randomize_object: bool = False
    object_xy: tuple[float, float] = (0.5, -0.08)
    object_region: tuple[tuple[float, float], tuple[float, float]] = ((0.44, -0.15), (0.58, -0.02))
    object_yaw_range_rad: float = 0.3
    bin_xy: tuple[float, float] = (0.48, 0.2)
    front_camera_pos: tuple[float, float, float] = (1.15, 0.05, 0.6)
    front_camera_target: tuple[float, float, float] = (0.5, 0.05, 0.0)
    front_camera_fovy_deg: float = 50.0
    wrist_camera_fovy_deg: float = 70.0
    front_size: tuple[int, int] = (240, 320)
    wrist_size: tuple[int, int] = (120, 160)
    shape: ProceduralShape | None = None  # only with object = PROCEDURAL_OBJECT
    # Calibration error: how much longer the mounted gripper truly is than its profile says. The
    # arm controls and reports the TCP its profile states, so with an error e the real fingertips
    # hang e lower than the policy and the projection believe (a real profile is a few mm off).
    tcp_length_error_m: float = 0.0
    # Calibration error of the fingertips: they truly reach this much lower below the TCP than the
    # profile's `fingertip_below_tcp_m` says (the TCP itself is right).
    fingertip_reach_error_m: float = 0.0
    # Calibration error of the table: its top truly lies this far above z = 0, where the safety
    # constraints, the point cloud's crop and the bin's keep-out boxes put it. The object and the
    # bin stand on the true table.
    table_height_error_m: float = 0.0

    def __post_init__(self) -> None:
        known = (*OBJECTS, PROCEDURAL_OBJECT)
        if self.object not in known:
            raise ValueError(f"scene.object = {self.object!r}: expected one of {known}")
        if self.object == PROCEDURAL_OBJECT and not isinstance(self.shape, ProceduralShape):
            raise ValueError(f"scene.shape = {self.shape!r}: object {PROCEDURAL_OBJECT!r} needs a shape")
        if self.object != PROCEDURAL_OBJECT and self.shape is not None:
            raise ValueError(f"scene.shape = {self.shape!r}: only object {PROCEDURAL_OBJECT!r} takes a shape")
        (x0, y0), (x1, y1) = self.object_region
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"scene.object_region = {self.object_region}: min must be below max")
        if not (abs(self.tcp_length_error_m) <= TCP_LENGTH_ERROR_MAX_M):
            raise ValueError(
                f"scene.tcp_length_error_m = {self.tcp_length_error_m}: expected within "
                f"+-{TCP_LENGTH_ERROR_MAX_M} m"
            )
        if not (abs(self.fingertip_reach_error_m) <= FINGERTIP_REACH_ERROR_MAX_M):
            raise ValueError(
                f"scene.fingertip_reach_error_m = {self.fingertip_reach_error_m}: expected within "
                f"+-{FINGERTIP_REACH_ERROR_MAX_M} m"
            )
        if not (abs(self.table_height_error_m) <= TABLE_HEIGHT_ERROR_MAX_M):
            raise ValueError(
                f"scene.table_height_error_m = {self.table_height_error_m}: expected within "
                f"+-{TABLE_HEIGHT_ERROR_MAX_M} m"
            )
        for name, (h, w) in (("front_size", self.front_size), ("wrist_size", self.wrist_size)):
            if not (16 <= h <= 1080 and 16 <= w <= 1920):
                raise ValueError(f"scene.{name} = {(h, w)}: expected 16..1080 x 16..1920 pixels")


def _look_at(pos: np.ndarray, target: np.ndarray) -> list[float]:
    forward = (target - pos) / np.linalg.norm(target - pos)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return [*right, *up]


def _add_shape(body: mujoco.MjsBody, shape: ProceduralShape) -> None:
    common = dict(
        name="object_geom",
        mass=SHAPE_MASS_KG,
        rgba=[0.3, 0.75, 0.55, 1.0],
        friction=[1.0, 0.02, 0.001],
        condim=4,
    )
    w, length, h = shape.width_m / 2, shape.length_m / 2, shape.height_m / 2
    if shape.kind == "box":
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[w, length, h], **common)
    elif shape.kind == "cylinder":
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[w, h, 0], **common)
    else:  # capsule, its axis along body y: the cylinder part is the length less the two caps
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, w - length, 0, 0, length - w, 0],
            size=[w, 0, 0],
            **common,
        )


def _add_object(world: mujoco.MjsBody, kind: str, shape: ProceduralShape | None = None) -> None:
    body = world.add_body(name="object", pos=[0.5, 0.0, 0.1])
    body.add_freejoint(name="object_free")
    if kind == PROCEDURAL_OBJECT:
        _add_shape(body, shape)
        return
    if kind == "block":
        body.add_geom(
            name="object_geom",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[BLOCK_HALF_M] * 3,
            mass=BLOCK_MASS_KG,
            rgba=[1.0, 0.45, 0.7, 1.0],
            friction=[1.0, 0.02, 0.001],
            condim=4,
        )
        return
    # The banana: a curved chain of capsules along an arc in the horizontal plane.
    angles = np.linspace(-BANANA_ARC_RAD / 2, BANANA_ARC_RAD / 2, BANANA_SEGMENTS + 1)
    points = np.stack(
        [BANANA_ARC_RADIUS_M * (np.cos(angles) - 1.0), BANANA_ARC_RADIUS_M * np.sin(angles)], axis=1
    )
    points[:, 0] -= points[:, 0].mean()  # centre the arc on the body origin
    for i in range(BANANA_SEGMENTS):
        a, b = points[i], points[i + 1]
        taper = 1.0 - 0.25 * abs(i - (BANANA_SEGMENTS - 1) / 2) / ((BANANA_SEGMENTS - 1) / 2)
        body.add_geom(
            name=f"object_geom{i}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[a[0], a[1], 0.0, b[0], b[1], 0.0],
            size=[BANANA_SEGMENT_RADIUS_M * taper, 0, 0],
            mass=BANANA_MASS_KG / BANANA_SEGMENTS,
            rgba=[0.95, 0.85, 0.2, 1.0],
            friction=[1.0, 0.02, 0.001],
            condim=4,
        )


def bin_floor_box(bin_xy: tuple[float, float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """World-frame `(min, max)` corners of the bin's floor slab (it spans the walls' outer edges)."""
    t, r = BIN_WALL_THICKNESS_M, BIN_INNER_HALF_M
    x, y = bin_xy
    return (x - r - t, y - r - t, 0.0), (x + r + t, y + r + t, t)


def bin_wall_boxes(bin_xy: tuple[float, float]) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """World-frame `(min, max)` corners of the bin's four walls."""
    h, t, r = BIN_WALL_HEIGHT_M, BIN_WALL_THICKNESS_M, BIN_INNER_HALF_M
    walls = (  # centre offset and half sizes in the bin's frame: the x walls span the y walls' ends
        (r + t / 2, 0, t / 2, r + t),
        (-r - t / 2, 0, t / 2, r + t),
        (0, r + t / 2, r, t / 2),
        (0, -r - t / 2, r, t / 2),
    )
    x, y = bin_xy
    return [((x + px - sx, y + py - sy, 0.0), (x + px + sx, y + py + sy, h)) for px, py, sx, sy in walls]


def bin_keepout_boxes(bin_xy: tuple[float, float]) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """The bin as the scene builds it, and as the cell's safety constraints keep the fingers out of
    it: its four walls, then its floor (without the floor, a finger above the bin could come down
    to the floor's top, 1 cm above the table, and miss eps_safe above the surface below it)."""
    return [*bin_wall_boxes(bin_xy), bin_floor_box(bin_xy)]


def _add_bin(world: mujoco.MjsBody, xy: tuple[float, float], table_top_z: float) -> None:
    # The boxes are in the nominal world frame (table top at z = 0); the body sits on the true top.
    body = world.add_body(name="bin", pos=[xy[0], xy[1], table_top_z])
    t, r = BIN_WALL_THICKNESS_M, BIN_INNER_HALF_M
    rgba = [0.2, 0.4, 0.85, 1.0]
    body.add_geom(  # `bin_floor_box`, centred on the body
        name="bin_floor",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[r + t, r + t, t / 2],
        pos=[0, 0, t / 2],
        rgba=rgba,
    )
    for i, (lo, hi) in enumerate(bin_wall_boxes(xy)):
        body.add_geom(
            name=f"bin_wall{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(b - a) / 2 for a, b in zip(lo, hi, strict=True)],
            pos=[(a + b) / 2 - o for a, b, o in zip(lo, hi, (*xy, 0.0), strict=True)],
            rgba=rgba,
        )


def build_scene(gripper: GripperBuild, cfg: SceneConfig) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(panda_arm_xml()))
    spec.option.timestep = PHYSICS_TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.global_.offwidth = max(cfg.front_size[1], cfg.wrist_size[1], 640)
    spec.visual.global_.offheight = max(cfg.front_size[0], cfg.wrist_size[0], 480)
    spec.visual.quality.shadowsize = 0
    world = spec.worldbody
    world.add_light(
        name="sun",
        pos=[0.5, 0.0, 2.0],
        dir=[0.0, 0.0, -1.0],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.6, 0.6, 0.6],
        castshadow=False,
    )
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(TABLE_HALF),
        pos=[TABLE_CENTER_XY[0], TABLE_CENTER_XY[1], cfg.table_height_error_m - TABLE_HALF[2]],
        rgba=[0.55, 0.45, 0.35, 1.0],
    )
    for i, (kp, limit) in enumerate(zip(ARM_KP, ARM_FORCE_LIMIT_NM, strict=True), start=1):
        joint = spec.joint(f"joint{i}")
        joint.actgravcomp = True
        spec.add_actuator(
            name=f"actuator{i}",
            target=f"joint{i}",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gaintype=mujoco.mjtGain.mjGAIN_FIXED,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            gainprm=[kp] + [0.0] * 9,
            biasprm=[0.0, -kp, -kp / 10.0] + [0.0] * 7,
            ctrlrange=list(joint.range),
            forcerange=[-limit, limit],
        )
    for body in spec.bodies:
        if body.name.startswith("link") or body.name == "attachment":
            body.gravcomp = 1.0
    mount = spec.body("attachment")
    # The hand is built to the profile (the truth); the TCP the arm controls sits the calibration
    # error above the true one.
    believed_tcp_m = gripper.profile.tcp_length_m - cfg.tcp_length_error_m
    mount.add_site(name="tcp", pos=[0.0, 0.0, believed_tcp_m], size=[0.004, 0, 0], group=4)
    mount.add_camera(
        name="wrist", pos=[0.075, 0.0, 0.03], quat=[0.0, 1.0, 0.0, 0.0], fovy=cfg.wrist_camera_fovy_deg
    )
    if gripper.mount_offset_m > 0:
        adapter = mount.add_body(name="adapter")
        adapter.add_geom(
            name="adapter_geom",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[0, 0, 0, 0, 0, gripper.mount_offset_m],
            size=[ADAPTER_RADIUS_M, 0, 0],
            rgba=[0.15, 0.15, 0.15, 1.0],
            mass=0.05,
        )
        adapter.gravcomp = 1.0
        site = adapter.add_site(
            name="gripper_mount", pos=[0.0, 0.0, gripper.mount_offset_m], quat=[0.7071068, 0, 0, 0.7071068]
        )
    else:
        site = spec.site("attachment_site")
    spec.attach(gripper.spec, prefix="gripper/", site=site)
    for body in spec.bodies:
        if body.name.startswith("gripper/"):
            body.gravcomp = 1.0
    _add_object(world, cfg.object, cfg.shape)
    _add_bin(world, cfg.bin_xy, cfg.table_height_error_m)
    pos = np.array(cfg.front_camera_pos)
    world.add_camera(
        name="front",
        pos=list(pos),
        xyaxes=_look_at(pos, np.array(cfg.front_camera_target)),
        fovy=cfg.front_camera_fovy_deg,
    )
    return spec
