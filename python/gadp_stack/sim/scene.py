"""The pick-and-place scene built from a cell profile (`configs/cells/`): the table, the arm with
the mounted gripper, the bin, both cameras, and the object (an object profile, `configs/objects/`,
or a procedural training shape for GG-CNN)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np

from gadp_stack import object_profile as objects
from gadp_stack.cell_profile import CellSpec, default_cell, spec_of
from gadp_stack.core import CellProfile, ObjectError, ObjectProfile
from gadp_stack.obstacles import Obstacle, ObstacleError, check_scene_obstacles, target_box
from gadp_stack.paths import object_profile_path
from gadp_stack.sim.arms import load_arm
from gadp_stack.sim.assets import object_mesh_path
from gadp_stack.sim.grippers import FINGERTIP_REACH_ERROR_MAX_M, GripperBuild
from gadp_stack.sim.mount import mount_gripper

PHYSICS_TIMESTEP_S = 0.002  # 500 Hz
# A box, cylinder or capsule described by `SceneConfig.shape`: GG-CNN's training objects, so that
# the evaluation objects (the banana above all) stay unseen by the grasp network.
PROCEDURAL_OBJECT = "procedural"
SHAPE_KINDS = ("box", "cylinder", "capsule")
# Widths must leave the narrowest shipped jaw (G4, 7.5 cm) room to close on the shape.
SHAPE_WIDTH_RANGE_M = (0.01, 0.07)
SHAPE_LENGTH_MAX_M = 0.15
SHAPE_HEIGHT_RANGE_M = (0.01, 0.1)
SHAPE_MASS_KG = 0.1
# Every object's contacts: MuJoCo's elliptic cone with torsional friction (condim 4), so that a
# jaw's squeeze resists the object turning about the squeeze axis.
OBJECT_CONDIM = 4
# How far an object's built mesh may lie from the extent its profile states (m): the rounding of
# written millimetres.
MESH_EXTENT_TOLERANCE_M = 0.001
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


Box = tuple[tuple[float, ...], tuple[float, ...]]


@dataclass(frozen=True)
class SceneLayout:
    """Where things stand in one scene: the cell's, or a scene's own override of it."""

    object_xy: tuple[float, float]
    object_region: tuple[tuple[float, float], tuple[float, float]]
    object_yaw_range_rad: float
    bin_xy: tuple[float, float]
    front_size: tuple[int, int]
    wrist_size: tuple[int, int]


@dataclass(frozen=True)
class SceneConfig:
    """One scene in a cell: which object, how it is placed, the calibration errors the emulator
    builds in, and (for tools and tests) overrides of the cell's layout and image sizes, None
    meaning the cell's (`layout()` resolves them). Validated at construction."""

    # An object profile's name (`configs/objects/`) or path, or PROCEDURAL_OBJECT with `shape`.
    object: str = "block"
    randomize_object: bool = False
    cell: CellProfile = field(default_factory=default_cell)
    object_xy: tuple[float, float] | None = None
    object_region: tuple[tuple[float, float], tuple[float, float]] | None = None
    object_yaw_range_rad: float | None = None
    bin_xy: tuple[float, float] | None = None
    front_size: tuple[int, int] | None = None
    wrist_size: tuple[int, int] | None = None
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
    # Boxes standing in the cell besides the bin (nominal frame, on the true table like the bin),
    # built as solids and kept out of by the safety projection (`PandaSim.keepout_boxes`).
    obstacles: tuple[Obstacle, ...] = ()
    # Whether the arm turns a bent mount back (the SE(3) mapping: it controls the mounted TCP and
    # holds it as G0's was held); off, it controls the flange as if the hand sat straight (the
    # paper's mapping alone, the mount ablation).
    mount_compensation: bool = True
    # The object's profile as read from `object` when the scene was made (None: procedural).
    object_profile: ObjectProfile | None = field(default=None, init=False, compare=False, repr=False)

    @cached_property
    def spec(self) -> CellSpec:
        """The cell's typed fields (read once: the servo loop asks for them)."""
        return spec_of(self.cell)

    def layout(self) -> SceneLayout:
        return self._layout

    @cached_property
    def _layout(self) -> SceneLayout:
        c = self.spec
        o, cams = c.objects, c.cameras
        pick = lambda override, cell_value: cell_value if override is None else override  # noqa: E731
        return SceneLayout(
            object_xy=pick(self.object_xy, o.fixed_xy_m),
            object_region=pick(self.object_region, (o.region_min_xy_m, o.region_max_xy_m)),
            object_yaw_range_rad=pick(self.object_yaw_range_rad, o.yaw_range_rad),
            bin_xy=pick(self.bin_xy, c.bin.center_xy_m),
            front_size=pick(self.front_size, cams.front.size_px),
            wrist_size=pick(self.wrist_size, cams.wrist.size_px),
        )

    def bin_keepout_boxes(self) -> list[Box]:
        """The bin as the scene builds it and as the safety constraints keep the fingers out of it:
        its four walls, then its floor (the core's boxes, moved with an overridden bin)."""
        boxes = self.cell.bin_keepout_boxes()
        if self.bin_xy is None:
            return boxes
        dx, dy = (a - b for a, b in zip(self.bin_xy, self.spec.bin.center_xy_m, strict=True))
        move = lambda c: (c[0] + dx, c[1] + dy, c[2])  # noqa: E731
        return [(move(lo), move(hi)) for lo, hi in boxes]

    def _check_obstacles(self) -> None:
        """Each obstacle a box of the cell's, clear of where the object may lie (its region grown by
        its reach from its centre at any yaw) and of the bin."""
        (x0, y0), (x1, y1) = self.layout().object_region
        reach = 0.0
        if self.object_profile is not None:
            lo, hi = self.object_profile.extent_m()
            reach = float(np.hypot(max(-lo[0], hi[0]), max(-lo[1], hi[1])))
        region = ((x0 - reach, y0 - reach), (x1 + reach, y1 + reach))
        try:  # the bin's floor spans the bin
            check_scene_obstacles(self.obstacles, target_box(self.spec), region, self.bin_keepout_boxes()[-1])
        except ObstacleError as e:
            raise ValueError(str(e)) from None

    def __post_init__(self) -> None:
        if self.object != PROCEDURAL_OBJECT:
            try:
                object.__setattr__(self, "object_profile", objects.load_object(self.object))
            except ObjectError as e:
                raise ValueError(f"scene.object = {self.object!r}: {e}") from None
        if self.object == PROCEDURAL_OBJECT and not isinstance(self.shape, ProceduralShape):
            raise ValueError(f"scene.shape = {self.shape!r}: object {PROCEDURAL_OBJECT!r} needs a shape")
        if self.object != PROCEDURAL_OBJECT and self.shape is not None:
            raise ValueError(f"scene.shape = {self.shape!r}: only object {PROCEDURAL_OBJECT!r} takes a shape")
        if not isinstance(self.cell, CellProfile):
            raise ValueError(f"scene.cell = {self.cell!r}: expected a CellProfile (gadp_stack.cell_profile)")
        if self.object_region is not None:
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
        self._check_obstacles()
        for name, size in (("front_size", self.front_size), ("wrist_size", self.wrist_size)):
            if size is None:
                continue
            h, w = size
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
        condim=OBJECT_CONDIM,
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


def add_profile_geoms(mj: mujoco.MjSpec, body: mujoco.MjsBody, obj: ObjectProfile, folder: Path) -> None:
    """The object profile's geoms, its mass shared equally among them; mesh files resolve
    against `folder`, the object file's."""
    spec = objects.spec_of(obj)
    for i, geom in enumerate(spec.geoms):
        common = dict(
            name="object_geom" if len(spec.geoms) == 1 else f"object_geom{i}",
            mass=spec.mass_kg / len(spec.geoms),
            rgba=list(spec.rgba),
            friction=list(spec.friction),
            condim=OBJECT_CONDIM,
        )
        if isinstance(geom, objects.Box):
            placed = dict(pos=list(geom.pos_m), quat=list(geom.quat_wxyz))
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(geom.half_size_m), **placed, **common)
        elif isinstance(geom, objects.Cylinder):
            size = [geom.radius_m, geom.half_height_m, 0]
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=size, pos=list(geom.pos_m), **common)
        elif isinstance(geom, objects.Capsule):
            fromto = [*geom.from_m, *geom.to_m]
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=fromto, size=[geom.radius_m, 0, 0], **common
            )
        elif isinstance(geom, objects.Sphere):
            size = [geom.radius_m, 0, 0]
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=size, pos=list(geom.pos_m), **common)
        else:  # a mesh (`objects.Geom` is the closed union of the five)
            mesh = f"object_mesh{i}"
            mj.add_mesh(name=mesh, file=str(object_mesh_path(geom.asset, folder)), scale=list(geom.scale))
            placed = dict(pos=list(geom.pos_m), quat=list(geom.quat_wxyz))
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh, **placed, **common)


def check_object_extent(m: mujoco.MjModel, cfg: SceneConfig) -> None:
    """Each mesh of the object as built lies where its profile says (`extent_min_m`,
    `extent_max_m`, within `MESH_EXTENT_TOLERANCE_M`): the core reads no mesh files, so a wrong
    file, scale or turn shows here. Raises ValueError naming the object file and the geom."""
    if cfg.object_profile is None:
        return
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    body = m.body("object").id
    origin, turn = d.xpos[body], d.xmat[body].reshape(3, 3)
    for i, geom in enumerate(objects.spec_of(cfg.object_profile).geoms):
        if not isinstance(geom, objects.Mesh):
            continue
        g = m.geom(f"object_geom{i}" if m.body_geomnum[body] > 1 else "object_geom").id
        mesh = m.geom_dataid[g]
        start, count = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        world = m.mesh_vert[start : start + count] @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
        local = (world - origin) @ turn
        built = (local.min(axis=0), local.max(axis=0))
        stated = (np.array(geom.extent_min_m), np.array(geom.extent_max_m))
        off = max(float(np.abs(b - s).max()) for b, s in zip(built, stated, strict=True))
        if off > MESH_EXTENT_TOLERANCE_M:
            raise ValueError(
                f"{object_profile_path(cfg.object)}: geoms[{i}] ({geom.asset}) is built spanning "
                f"{np.round(built[0], 4).tolist()}..{np.round(built[1], 4).tolist()} m, its "
                f"extent_min_m/extent_max_m say {list(geom.extent_min_m)}..{list(geom.extent_max_m)} "
                f"({1e3 * off:.1f} mm off, tolerance {1e3 * MESH_EXTENT_TOLERANCE_M:g} mm)"
            )


def _add_object(mj: mujoco.MjSpec, cfg: SceneConfig) -> None:
    body = mj.worldbody.add_body(name="object", pos=[0.5, 0.0, 0.1])
    body.add_freejoint(name="object_free")
    if cfg.object == PROCEDURAL_OBJECT:
        _add_shape(body, cfg.shape)
    else:
        add_profile_geoms(mj, body, cfg.object_profile, object_profile_path(cfg.object).parent)


def _add_obstacles(world: mujoco.MjsBody, cfg: SceneConfig) -> None:
    """The obstacles as solid boxes, in a body standing on the true table (as the bin does)."""
    if not cfg.obstacles:
        return
    body = world.add_body(name="obstacles", pos=[0.0, 0.0, cfg.table_height_error_m])
    for i, o in enumerate(cfg.obstacles):
        body.add_geom(
            name=f"obstacle{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(b - a) / 2 for a, b in zip(o.min_m, o.max_m, strict=True)],
            pos=[(a + b) / 2 for a, b in zip(o.min_m, o.max_m, strict=True)],
            rgba=[0.5, 0.5, 0.5, 1.0],
        )


def _add_bin(world: mujoco.MjsBody, cfg: SceneConfig) -> None:
    """The bin's floor and walls as the core's keep-out boxes describe them (nominal frame, table
    top at z = 0), in a body standing on the true top."""
    bin_xy = cfg.layout().bin_xy
    body = world.add_body(name="bin", pos=[bin_xy[0], bin_xy[1], cfg.table_height_error_m])
    t, r = cfg.spec.bin.wall_thickness_m, cfg.spec.bin.inner_half_m
    rgba = [0.2, 0.4, 0.85, 1.0]
    body.add_geom(  # the floor box, centred on the body (its corners span the walls' outer edges)
        name="bin_floor",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[r + t, r + t, t / 2],
        pos=[0, 0, t / 2],
        rgba=rgba,
    )
    for i, (lo, hi) in enumerate(cfg.bin_keepout_boxes()[:-1]):  # the walls; the floor is last
        body.add_geom(
            name=f"bin_wall{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(b - a) / 2 for a, b in zip(lo, hi, strict=True)],
            pos=[(a + b) / 2 - o for a, b, o in zip(lo, hi, (*bin_xy, 0.0), strict=True)],
            rgba=rgba,
        )


def _add_arm(spec: mujoco.MjSpec, arm) -> None:
    """The cell's arm where it stands, its joints driven by position servos with the cell's gains
    and torque limits, gravity compensated (as the real arm's controller does)."""
    base = spec.body("link0")
    base.pos = list(arm.base_xyz_m)
    base.quat = [np.cos(arm.base_yaw_rad / 2), 0.0, 0.0, np.sin(arm.base_yaw_rad / 2)]
    servo = arm.servo
    for i, (kp, limit) in enumerate(zip(servo.kp, servo.force_limit_nm, strict=True), start=1):
        joint = spec.joint(f"joint{i}")
        joint.actgravcomp = True
        servo_of_joint = spec.add_actuator(
            name=f"actuator{i}",
            target=f"joint{i}",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gaintype=mujoco.mjtGain.mjGAIN_FIXED,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            gainprm=[kp] + [0.0] * 9,
            biasprm=[0.0, -kp, -kp * servo.kv_per_kp] + [0.0] * 7,
            ctrlrange=list(joint.range),
            forcerange=[-limit, limit],
        )
        if not joint.range[0] < joint.range[1]:  # a continuous joint: no range to command within
            servo_of_joint.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for body in spec.bodies:
        if body.name.startswith("link") or body.name == "attachment":
            body.gravcomp = 1.0


def build_scene(gripper: GripperBuild, cfg: SceneConfig) -> mujoco.MjSpec:
    """The scene of `cfg`'s cell with `gripper` mounted."""
    spec = load_arm(cfg.spec.arm.model)
    spec.option.timestep = PHYSICS_TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    layout, cell = cfg.layout(), cfg.spec
    spec.visual.global_.offwidth = max(layout.front_size[1], layout.wrist_size[1], 640)
    spec.visual.global_.offheight = max(layout.front_size[0], layout.wrist_size[0], 480)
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
    table = cell.table
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(table.half_size_m),
        pos=[*table.center_xy_m, cfg.table_height_error_m - table.half_size_m[2]],
        rgba=[0.55, 0.45, 0.35, 1.0],
    )
    _add_arm(spec, cell.arm)
    mount_gripper(spec, gripper, cfg.spec.cameras.wrist, cfg.tcp_length_error_m, cfg.mount_compensation)
    _add_object(spec, cfg)
    _add_bin(world, cfg)
    _add_obstacles(world, cfg)
    front = cell.cameras.front
    pos = np.array(front.position_m)
    world.add_camera(
        name="front", pos=list(pos), xyaxes=_look_at(pos, np.array(front.target_m)), fovy=front.fovy_deg
    )
    return spec
