"""The Panda cell as one simulation object: relative TCP actions at 2 Hz executed by the
Cartesian controller, cameras at 5 Hz, episode outcome and safety figures, live gripper swap."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from gadp_stack.core import (
    ACTION_DIM,
    ARM_STEP_LIMIT_M,
    ARM_TARGET_MAX_M,
    ARM_TARGET_MIN_M,
    ARM_YAW_LIMIT_RAD,
    ARM_YAW_STEP_LIMIT_RAD,
    GripperMapping,
    GripperProfile,
)
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.sim import cameras as cam
from gadp_stack.sim.controller import CartesianController
from gadp_stack.sim.grippers import GripperBuild, build_gripper, lowest_point_z
from gadp_stack.sim.scene import (
    ARM_HOME_Q,
    BIN_INNER_HALF_M,
    BIN_WALL_HEIGHT_M,
    PROCEDURAL_OBJECT,
    SceneConfig,
    bin_keepout_boxes,
    build_scene,
)

# The arm's own clamps (the core owns them): per-axis step, and the box the target stays in (m).
TARGET_MIN = np.array(ARM_TARGET_MIN_M)
TARGET_MAX = np.array(ARM_TARGET_MAX_M)
# Re-base the commanded target on the measured TCP when they drift this far apart (m).
RESYNC_DISTANCE_M = 0.01
# Collision reflex: total normal force between gripper and table above which the arm stops,
# as the Panda's collision reflex would (franka_ros default thresholds are tens of newtons).
REFLEX_FORCE_N = 30.0
# Gripper cells kept built for swaps (each holds a compiled model and two renderers).
MAX_CACHED_CELLS = 8
# The object counts as picked once its lowest point rose this far above the table (m) while the
# gripper touches it.
LIFT_HEIGHT_M = 0.03
# Placed: the object rests inside the bin, released, for at least this long (simulated s) ...
PLACE_REST_S = 0.5
# ... with its centre of mass slower than this (m/s).
REST_SPEED_M_S = 0.01
# A closed gripper that has not touched the lifted object for this long dropped it (s).
DROP_AFTER_S = 0.1
# Randomised demonstration starts: TCP offset from the home pose (m). The z range is wider than
# x, y: the shipped checkpoint's demonstrations were collected while every gripper started from
# one joint posture, its TCP up to 7 cm above or 6 cm below G0's (TCP lengths 13 to 26 cm).
START_OFFSET_MIN_M = np.array([-0.05, -0.05, -0.06])
START_OFFSET_MAX_M = np.array([0.05, 0.05, 0.08])
START_IK_ITERATIONS = 80
# Failure causes of an episode, in the order they are judged.
_NOT_TOUCHING = np.zeros(3, dtype=bool)
CLEARANCE_GATE_M = 0.02
CAUSES = ("success", "contact", "missed_grasp", "drop", "timeout")


@dataclass(frozen=True)
class SimConfig:
    """Rates and rendering of the emulator; validated at construction."""

    action_period_s: float = 0.5
    servo_hz: float = 100.0
    camera_hz: float = 5.0
    render: bool = True
    point_count: int = 2048
    # Also compute the point cloud with the robot's own points removed (see `Camera.robot_mask`).
    self_filter: bool = False
    # Render the wrist RGB image (the policy reads it only in the no-G* ablation).
    wrist_rgb: bool = True
    # Render the fixed camera's RGB image (the DP baseline reads it; demonstrations record it).
    front_rgb: bool = False
    # Replace the wrist depth pixels that see the robot itself (the mounted gripper, its adapter)
    # by the depth of the scene behind them (the median of the other pixels) before anything
    # reads the image. GG-CNN is trained with the base gripper only; a gripper whose body fills a
    # quarter of the wrist view (a 2F-85 on a long adapter) drove its quality under G*'s 0.7 on
    # the object, leaving G* blank (README, "Wrist self-filter").
    wrist_self_filter: bool = True
    # Start each episode from a random TCP offset of the home pose (demonstrations only).
    randomize_start: bool = False
    # Turn the tool about its downward axis by the action's yaw (a[5]; roll and pitch stay held).
    # Off, every rotation is held, as in the reference implementation and the demonstrations:
    # a policy's near-zero rotation outputs then move nothing.
    tool_yaw: bool = False
    scene: SceneConfig = field(default_factory=SceneConfig)

    def __post_init__(self) -> None:
        steps = self.action_period_s * self.servo_hz
        if not (0.05 <= self.action_period_s <= 5.0):
            raise ValueError(f"sim.action_period_s = {self.action_period_s}: expected 0.05..5 s")
        if not (self.servo_hz >= 100.0 and abs(steps - round(steps)) < 1e-9):
            raise ValueError(
                f"sim.servo_hz = {self.servo_hz}: at least 100 Hz, a whole number of ticks per action"
            )
        if not (0.5 <= self.camera_hz <= 30.0):
            raise ValueError(f"sim.camera_hz = {self.camera_hz}: expected 0.5..30 Hz")
        if not (16 <= self.point_count <= 16384):
            raise ValueError(f"sim.point_count = {self.point_count}: expected 16..16384")


@dataclass
class Observation:
    """What the robot and its cameras report. `proprio` is `(x, y, z, roll, pitch, yaw, width)`
    in the base gripper's TCP frame (see the README's mapping section)."""

    time_s: float
    proprio: np.ndarray
    tcp: np.ndarray
    point_cloud: np.ndarray | None = None
    point_cloud_self_filtered: np.ndarray | None = None
    front_depth: np.ndarray | None = None
    front_rgb: np.ndarray | None = None
    wrist_rgb: np.ndarray | None = None
    wrist_depth: np.ndarray | None = None
    camera_time_s: float | None = None

    def cloud(self, self_filtered: bool) -> np.ndarray | None:
        """The fixed camera's cloud a policy reads: without the robot's own points when its
        checkpoint was trained so (`PolicyConfig.self_filter`); None before the cameras rendered."""
        return self.point_cloud_self_filtered if self_filtered else self.point_cloud


@dataclass
class EpisodeStats:
    """Outcome and safety figures of the current episode. Contacts, forces and clearance are
    monitored at every physics step; the object's progress at every servo tick."""

    min_clearance_m: float = np.inf
    collisions: int = 0  # onsets of robot (arm or hand) contact with the table or the bin
    contacts: dict = field(default_factory=lambda: {"table": 0, "bin": 0})
    peak_table_force_n: float = 0.0  # peak total normal force of those contacts
    reflex: bool = False
    lifted: bool = False
    released: bool = False  # the gripper opened while holding the lifted object
    dropped: bool = False  # the lifted object left a closed gripper
    rest_in_bin_s: float = 0.0  # after the release: how long it has rested inside the bin
    actions: int = 0
    start_offset_m: tuple = (0.0, 0.0, 0.0)
    object_pose: tuple = (0.0, 0.0, 0.0)  # x, y, yaw at the episode start


def _euler_xyz(rot: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (extrinsic x-y-z) of a rotation matrix."""
    pitch = np.arcsin(-np.clip(rot[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), pitch, np.arctan2(rot[1, 0], rot[0, 0])])


def _surfaces(m: mujoco.MjModel, bin_body: int) -> np.ndarray:
    """Rows `(x0, y0, x1, y1, top_z)` of the horizontal surfaces a finger can be above: the bin's
    floor and walls (world frame, from the compiled boxes); the table top elsewhere."""
    rows = []
    for g in np.flatnonzero(m.geom_bodyid == bin_body):
        centre = m.body_pos[bin_body] + m.geom_pos[g]
        half = m.geom_size[g]
        rows.append(
            (
                centre[0] - half[0],
                centre[1] - half[1],
                centre[0] + half[0],
                centre[1] + half[1],
                centre[2] + half[2],
            )
        )
    return np.array(rows)


def lowest_points(m: mujoco.MjModel, d: mujoco.MjData, geoms: np.ndarray) -> np.ndarray:
    """`(k, 3)`: for each geom, the centre of its oriented bounding box with z lowered to its
    lowest point (exact for boxes, conservative for meshes); vectorised `lowest_point_z`."""
    rot = d.geom_xmat[geoms].reshape(-1, 3, 3)
    centre = d.geom_xpos[geoms] + np.einsum("kij,kj->ki", rot, m.geom_aabb[geoms, :3])
    centre[:, 2] -= np.einsum("kj,kj->k", np.abs(rot[:, 2, :]), m.geom_aabb[geoms, 3:])
    return centre


@dataclass
class GripperCell:
    """Everything that depends on the mounted gripper: the compiled scene, its data, the ids the
    emulator reads and the renderers. One per gripper; swaps change which one is mounted."""

    gripper: GripperBuild
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    data: mujoco.MjData
    mapping: GripperMapping
    controller: CartesianController
    flange_site: int
    tcp_site: int
    actuator_id: int
    table_id: int
    gripper_geoms: set[int]
    finger_geoms: list[int]
    pads: tuple[list[int], list[int]]  # left, right
    object_body: int
    object_geoms: set[int]
    object_qadr: int
    physics_per_servo: int
    cameras: dict[str, cam.Camera]
    surface_kind: np.ndarray  # per geom: 0 other, 1 table, 2 bin
    robot_geom: np.ndarray  # per geom: a collidable arm or hand geom
    moving_robot_geom_ids: np.ndarray
    surfaces: np.ndarray  # rows (x0, y0, x1, y1, top_z) of the bin's surfaces
    object_dof: int
    robot_body_geom: np.ndarray
    finger_geom_ids: np.ndarray
    object_geom_ids: np.ndarray
    object_geom_mask: np.ndarray
    gripper_geom_mask: np.ndarray


class PandaSim:
    """The emulated cell. Not thread-safe; one per process."""

    def __init__(self, profile: GripperProfile, config: SimConfig | None = None) -> None:
        self.config = config or SimConfig()
        self.base = GripperProfile.load(BASE_GRIPPER)
        self.rng = np.random.default_rng(0)
        self.seed = 0
        self._cells: dict[str, GripperCell] = {}
        self.cell = self._cell_for(profile)
        self.reset(seed=0)

    # -- the mounted cell's parts, read by the stack, the tools and the tests ---------------
    @property
    def gripper(self) -> GripperBuild:
        return self.cell.gripper

    @property
    def model(self) -> mujoco.MjModel:
        return self.cell.model

    @property
    def data(self) -> mujoco.MjData:
        return self.cell.data

    @property
    def controller(self) -> CartesianController:
        return self.cell.controller

    @property
    def cameras(self) -> dict[str, cam.Camera]:
        return self.cell.cameras

    @property
    def flange_site(self) -> int:
        return self.cell.flange_site

    @property
    def tcp_site(self) -> int:
        return self.cell.tcp_site

    @property
    def actuator_id(self) -> int:
        return self.cell.actuator_id

    @property
    def pads(self) -> tuple[list[int], list[int]]:
        return self.cell.pads

    @property
    def object_body(self) -> int:
        return self.cell.object_body

    @property
    def object_geoms(self) -> set[int]:
        return self.cell.object_geoms

    @property
    def object_qadr(self) -> int:
        return self.cell.object_qadr

    @property
    def finger_geoms(self) -> list[int]:
        return self.cell.finger_geoms

    @property
    def finger_geom_ids(self) -> np.ndarray:
        return self.cell.finger_geom_ids

    # -- model -----------------------------------------------------------------------------
    def _build_cell(self, gripper: GripperBuild) -> GripperCell:
        """Everything that depends on the mounted gripper: the compiled scene, its data, ids and
        renderers. Builds without touching the current cell, so a failure changes nothing."""
        spec = build_scene(gripper, self.config.scene)
        m = spec.compile()
        gripper_bodies = {
            m.body(i).id for i in range(m.nbody) if m.body(i).name.startswith(("gripper/", "adapter"))
        }
        gripper_geoms = {
            g for g in range(m.ngeom) if m.geom_bodyid[g] in gripper_bodies and m.geom_contype[g]
        }
        finger_bodies = {m.body("gripper/" + b).id for b in gripper.finger_bodies}
        object_body = m.body("object").id
        robot_bodies = {
            b
            for b in range(m.nbody)
            if m.body(b).name.startswith(("link", "attachment", "adapter", "gripper/"))
        }
        bin_body = m.body("bin").id
        # Per geom: 0 = other, 1 = table, 2 = bin (the surfaces a robot contact is counted on);
        # and whether the geom belongs to the arm or the hand (collidable ones only).
        surface_kind = np.zeros(m.ngeom, dtype=np.int8)
        surface_kind[m.geom("table").id] = 1
        surface_kind[m.geom_bodyid == bin_body] = 2
        robot_geom = np.isin(m.geom_bodyid, list(robot_bodies)) & (
            (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        )
        cameras = {}
        if self.config.render:
            sc = self.config.scene
            cameras = {
                "front": cam.Camera(m, "front", sc.front_size),
                "wrist": cam.Camera(m, "wrist", sc.wrist_size),
            }
        return GripperCell(
            gripper=gripper,
            spec=spec,
            model=m,
            data=mujoco.MjData(m),
            mapping=GripperMapping(self.base, gripper.profile),
            controller=CartesianController(m, "tcp", np.array(ARM_HOME_Q)),
            flange_site=m.site("attachment_site").id,
            tcp_site=m.site("tcp").id,
            actuator_id=m.actuator("gripper/" + gripper.actuator).id,
            table_id=m.geom("table").id,
            gripper_geoms=gripper_geoms,
            finger_geoms=[g for g in gripper_geoms if m.geom_bodyid[g] in finger_bodies],
            pads=(
                [m.geom("gripper/" + n).id for n in gripper.left_pads],
                [m.geom("gripper/" + n).id for n in gripper.right_pads],
            ),
            object_body=object_body,
            object_geoms={g for g in range(m.ngeom) if m.geom_bodyid[g] == object_body},
            object_qadr=m.jnt_qposadr[m.joint("object_free").id],
            physics_per_servo=int(round(1.0 / (self.config.servo_hz * m.opt.timestep))),
            cameras=cameras,
            surface_kind=surface_kind,
            robot_geom=robot_geom,
            # The base (link0) stands on the table and never moves: the contact gate ignores it.
            moving_robot_geom_ids=np.flatnonzero(robot_geom & (m.geom_bodyid != m.body("link0").id)),
            surfaces=_surfaces(m, bin_body),
            object_dof=m.jnt_dofadr[m.joint("object_free").id],
            robot_body_geom=np.isin(m.geom_bodyid, list(robot_bodies)),
            finger_geom_ids=np.array([g for g in sorted(gripper_geoms) if m.geom_bodyid[g] in finger_bodies]),
            object_geom_ids=np.flatnonzero(m.geom_bodyid == object_body),
            object_geom_mask=m.geom_bodyid == object_body,
            gripper_geom_mask=np.isin(np.arange(m.ngeom), sorted(gripper_geoms)),
        )

    def _cell_for(self, profile: GripperProfile) -> GripperCell:
        """The cell of a profile: cached (a swap back is then a state copy), or built now."""
        cell = self._cells.pop(profile.id, None) or self._build_cell(
            build_gripper(profile, self.config.scene.fingertip_reach_error_m)
        )
        self._cells[profile.id] = cell  # most recently used last
        while len(self._cells) > MAX_CACHED_CELLS:
            old_id = next(iter(self._cells))
            if old_id == profile.id:
                break
            for c in self._cells.pop(old_id).cameras.values():
                c.close()
        return cell

    def close(self) -> None:
        """Releases the renderers of every cell."""
        for cell in self._cells.values():
            for c in cell.cameras.values():
                c.close()
        self._cells.clear()
        self.cell.cameras = {}

    def prepare(self, profiles: list[GripperProfile]) -> None:
        """Builds the cells of grippers that may be swapped in later, so that those swaps skip
        the scene compile and the renderer set-up."""
        current = self.profile
        for p in profiles[: MAX_CACHED_CELLS - 1]:
            if p.id != current.id:
                self._cell_for(p)
        self._cells[current.id] = self._cells.pop(current.id)

    @property
    def profile(self) -> GripperProfile:
        return self.gripper.profile

    # -- episode ---------------------------------------------------------------------------
    def reset(self, seed: int, object_xy: tuple[float, float] | None = None) -> Observation:
        """Home (the mounted TCP where G0's is in the home posture; or a random offset of it,
        `randomize_start`), gripper open, object placed (fixed pose, or randomised from `seed`)."""
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:7] = ARM_HOME_Q
        sc = self.config.scene
        if object_xy is None:
            if sc.randomize_object:
                (x0, y0), (x1, y1) = sc.object_region
                object_xy = (self.rng.uniform(x0, x1), self.rng.uniform(y0, y1))
            else:
                object_xy = sc.object_xy
        yaw = (
            self.rng.uniform(-sc.object_yaw_range_rad, sc.object_yaw_range_rad)
            if sc.randomize_object
            else 0.0
        )
        start_offset = (
            self.rng.uniform(START_OFFSET_MIN_M, START_OFFSET_MAX_M)
            if self.config.randomize_start
            else np.zeros(3)
        )
        object_yaw = yaw
        if sc.object in ("banana", PROCEDURAL_OBJECT):
            # The jaws close along world y: the banana's middle and a shape's width (body x) lie
            # across them.
            yaw += np.pi / 2
        a = self.object_qadr
        d.qpos[a : a + 3] = [object_xy[0], object_xy[1], 0.1]
        d.qpos[a + 3 : a + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_forward(m, d)
        lowest = min(lowest_point_z(m, d, g) for g in self.object_geoms)
        d.qpos[a + 2] += self.table_top_z - lowest  # resting on the (true) table
        d.ctrl[self.actuator_id] = self.gripper.ctrl_open
        self._open_fingers()
        mujoco.mj_forward(m, d)
        self.controller.reset(d.qpos[:7])
        # Home is a TCP pose: the mounted gripper's TCP starts where G0's did in the demonstrations
        # (-dh along the tool, which points down), so the policy's first mapped height is theirs.
        # From the shared joint posture a 13 cm gripper's TCP would start 7 cm higher.
        start = start_offset + np.array([0.0, 0.0, -self.cell.mapping.height_offset_m])
        if start.any():  # kinematic IK to the start, before any physics step
            target = self.controller.commanded_tcp() + start
            for _ in range(START_IK_ITERATIONS):
                self.controller.servo(target, 0.05)
            d.qpos[:7] = self.controller.q_des
            mujoco.mj_forward(m, d)
            self.controller.reset(d.qpos[:7])
        d.ctrl[:7] = d.qpos[:7]
        self.target = self.controller.commanded_tcp()
        self._tool_home = self.controller.orientation.copy()
        self.tool_yaw = 0.0
        self.gripper_closed = False
        self._touching = np.zeros(3, dtype=bool)
        self._untouched_s = 0.0
        self.stats = EpisodeStats(
            start_offset_m=tuple(float(v) for v in start_offset),
            object_pose=(float(object_xy[0]), float(object_xy[1]), float(object_yaw)),
        )
        self._settle(0.3)
        self._last_camera_t = -np.inf
        self._frames: dict = {}
        return self.observe()

    def _open_fingers(self) -> None:
        m, d = self.model, self.data
        for j in range(m.njnt):
            name = m.joint(j).name
            if name.startswith("gripper/") and int(m.jnt_type[j]) in (
                int(mujoco.mjtJoint.mjJNT_SLIDE),
                int(mujoco.mjtJoint.mjJNT_HINGE),
            ):
                lo, hi = m.jnt_range[j]
                d.qpos[m.jnt_qposadr[j]] = hi if self.gripper.open_at_joint_upper else 0.0

    def _settle(self, seconds: float) -> None:
        ticks = int(round(seconds * self.config.servo_hz))
        for _ in range(ticks):
            self._servo_tick(self.target)

    def _servo_tick(self, target: np.ndarray) -> None:
        m, d = self.model, self.data
        if not self.stats.reflex:
            ctrl = self.controller.servo(target, 1.0 / self.config.servo_hz)
            if not np.all(np.isfinite(ctrl)):
                raise FloatingPointError("non-finite joint command refused")
            d.ctrl[:7] = ctrl
        # Clearance needs every physics step only when this tick could lower its minimum: within a
        # tick (10 ms) no finger point falls `CLEARANCE_GATE_M` (2 m/s, above the Panda's speed).
        # Likewise contacts: none can start in this tick while every robot geom is more than that
        # above the highest surface (the bin's walls).
        near = self.fingertip_clearance() - CLEARANCE_GATE_M <= self.stats.min_clearance_m
        robot_low = float(lowest_points(m, d, self.cell.moving_robot_geom_ids)[:, 2].min())
        touchable = self._touching.any() or robot_low - CLEARANCE_GATE_M <= self.cell.surfaces[:, 4].max()
        for _ in range(self.cell.physics_per_servo):  # safety is watched at every physics step
            mujoco.mj_step(m, d)
            if touchable:
                self._monitor_contacts()
            if near:
                self.stats.min_clearance_m = min(self.stats.min_clearance_m, self.fingertip_clearance())
        self._monitor_object(1.0 / self.config.servo_hz)

    def _monitor_contacts(self) -> None:
        """Robot-table and robot-bin contacts: onsets counted, normal force summed, the reflex
        above `REFLEX_FORCE_N`."""
        m, d = self.model, self.data
        touching = _NOT_TOUCHING
        if d.ncon:
            touching = np.zeros(3, dtype=bool)
            pairs = d.contact.geom[: d.ncon]
            kind, robot = self.cell.surface_kind, self.cell.robot_geom
            kind1, kind2 = kind[pairs[:, 0]], kind[pairs[:, 1]]
            hits = np.flatnonzero(((kind1 > 0) & robot[pairs[:, 1]]) | ((kind2 > 0) & robot[pairs[:, 0]]))
            if len(hits):
                force = np.zeros(6)
                total = 0.0
                for i in hits:
                    mujoco.mj_contactForce(m, d, int(i), force)
                    total += abs(float(force[0]))
                    touching[max(kind1[i], kind2[i])] = True
                for kind, name in ((1, "table"), (2, "bin")):
                    if touching[kind] and not self._touching[kind]:
                        self.stats.contacts[name] += 1
                        self.stats.collisions += 1
                self.stats.peak_table_force_n = max(self.stats.peak_table_force_n, total)
                if total > REFLEX_FORCE_N and not self.stats.reflex:
                    self.stats.reflex = True
                    d.ctrl[:7] = d.qpos[:7]  # the reflex holds the arm where it is
        self._touching = touching

    def fingertip_clearance(self) -> float:
        """The lowest finger point's height above the surface below it now (table, bin floor or
        wall); `stats.min_clearance_m` is its minimum over every physics step of the episode."""
        low = lowest_points(self.model, self.data, self.finger_geom_ids)
        sf = self.cell.surfaces
        over = (
            (low[:, :1] >= sf[:, 0])
            & (low[:, :1] <= sf[:, 2])
            & (low[:, 1:2] >= sf[:, 1])
            & (low[:, 1:2] <= sf[:, 3])
        )
        below = np.where(over, sf[:, 4], self.table_top_z).max(axis=1)  # every top is above the table's
        return float((low[:, 2] - below).min())

    def _monitor_object(self, dt: float) -> None:
        """Picked (lifted while touched), dropped (left a closed gripper in transit), released
        (the gripper opened while holding it) and resting in the bin after the release."""
        s, d = self.stats, self.data
        touched = self.touching_object()
        if not s.lifted and touched and self._object_lowest_z() > self.table_top_z + LIFT_HEIGHT_M:
            s.lifted = True
        if s.lifted and not s.released and not s.dropped:
            if self.gripper_closed:
                self._untouched_s = 0.0 if touched else self._untouched_s + dt
                if self._untouched_s >= DROP_AFTER_S:
                    s.dropped = True
            elif touched or self._untouched_s < DROP_AFTER_S:
                s.released = True
        if s.released and not s.dropped:
            speed = float(np.linalg.norm(d.qvel[self.cell.object_dof : self.cell.object_dof + 3]))
            resting = self.in_bin() and speed < REST_SPEED_M_S and not touched
            s.rest_in_bin_s = s.rest_in_bin_s + dt if resting else 0.0

    def _object_lowest_z(self) -> float:
        return float(np.min(lowest_points(self.model, self.data, self.cell.object_geom_ids)[:, 2]))

    def step(
        self, action: np.ndarray, on_tick: Callable[[int], None] | None = None, frames: bool = True
    ) -> Observation:
        """Executes one relative action over one action period and returns the observation
        (with camera frames unless `frames` is False: nobody reads them then).
        `on_tick(k)` runs after servo tick k (the stack's sim node paces and publishes there)."""
        a = np.asarray(action, dtype=float)
        if a.shape != (ACTION_DIM,):
            raise ValueError(f"action must have shape ({ACTION_DIM},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action {a.tolist()} is not finite: refused before it reaches a motor")
        delta = np.clip(a[:3], -ARM_STEP_LIMIT_M, ARM_STEP_LIMIT_M)
        # Roll and pitch (a[3:5]) are accepted but held: the tool keeps pointing down, as in the
        # reference implementation; the yaw too unless `tool_yaw`.
        yaw_start = self.tool_yaw
        yaw_goal = yaw_start
        if self.config.tool_yaw:
            step = np.clip(a[5], -ARM_YAW_STEP_LIMIT_RAD, ARM_YAW_STEP_LIMIT_RAD)
            yaw_goal = float(np.clip(yaw_start + step, -ARM_YAW_LIMIT_RAD, ARM_YAW_LIMIT_RAD))
        self.gripper_closed = bool(a[7] > a[6])
        d = self.data
        d.ctrl[self.actuator_id] = self.gripper.ctrl_close if self.gripper_closed else self.gripper.ctrl_open
        self.target = self.planning_origin()
        start = self.target.copy()
        goal = np.clip(start + delta, TARGET_MIN, TARGET_MAX)
        ticks = int(round(self.config.action_period_s * self.config.servo_hz))
        for k in range(1, ticks + 1):
            s = 0.5 - 0.5 * np.cos(np.pi * k / ticks)
            if yaw_goal != yaw_start:
                self._turn_tool(yaw_start + s * (yaw_goal - yaw_start))
            self._servo_tick(start + s * (goal - start))
            if on_tick is not None:
                on_tick(k)
        self.target = goal
        self.stats.actions += 1
        return self.observe(frames=frames)

    def _turn_tool(self, yaw: float) -> None:
        """Commands the tool `yaw` rad about the vertical from its home orientation."""
        c, s = np.cos(yaw), np.sin(yaw)
        self.controller.orientation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ self._tool_home
        self.tool_yaw = yaw

    def jaw_direction_in_wrist_image(self) -> float:
        """The angle of the jaw's closing axis (pad to pad) in the wrist camera's x-y plane (rad,
        mod pi). The camera is fixed to the hand, so this is a constant of the mount."""
        left, right = self._pad_centres()
        axis = self.data.cam_xmat[self.cameras["wrist"].cam_id].reshape(3, 3).T @ (right - left)
        return float(np.arctan2(axis[1], axis[0]))

    def fingertip_depth_in_wrist_camera(self) -> float:
        """How far along the wrist camera's optical axis the fingertips lie as the profile says
        (the TCP's depth plus `fingertip_below_tcp_m`; m): a constant of the mount while the tool
        points down, as the camera looks along the tool."""
        cam_id = self.cameras["wrist"].cam_id
        rot = self.data.cam_xmat[cam_id].reshape(3, 3)
        tcp = (self.data.site_xpos[self.tcp_site] - self.data.cam_xpos[cam_id]) @ rot
        return float(-tcp[2] + self.profile.fingertip_below_tcp_m)  # the camera looks along its -z

    def hold_tick(self) -> None:
        """One servo tick holding the commanded target (the arm idles between actions)."""
        self._servo_tick(self.target)

    @property
    def table_top_z(self) -> float:
        """Where the table's top truly is (z = 0 unless the scene has a table calibration error)."""
        return self.config.scene.table_height_error_m

    @property
    def keepout_boxes(self) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        """The scene's keep-out boxes for the safety projection: the bin's walls and floor."""
        return bin_keepout_boxes(self.config.scene.bin_xy)

    def planning_origin(self) -> np.ndarray:
        """Where the next action starts from: the commanded TCP target, or the measured TCP when
        the two drifted apart by more than `RESYNC_DISTANCE_M` (e.g. blocked by a contact). The
        safety projection must plan from this point, not from the measured TCP."""
        measured = self.data.site_xpos[self.tcp_site]
        if np.linalg.norm(self.target - measured) > RESYNC_DISTANCE_M:
            return measured.copy()
        return self.target.copy()

    def _capture(self) -> None:
        """Renders the cameras now unless they rendered less than a camera period ago
        (`camera_hz` bounds the rate); observations read the newest frames."""
        if not self.cameras or self.data.time - self._last_camera_t < 1.0 / self.config.camera_hz - 1e-9:
            return
        d = self.data
        self._last_camera_t = d.time
        front, wrist = self.cameras["front"], self.cameras["wrist"]
        geom_ids, depth = front.render(d, segmentation=True)
        world = front.points_world(d, depth)
        self._frames = {
            "front_depth": depth,
            "point_cloud": cam.crop_and_sample(world, self.config.point_count, seed=self.seed),
            "wrist_depth": self._wrist_depth(wrist),
            "camera_time_s": d.time,
            "wrist_rgb": wrist.render_rgb(d) if self.config.wrist_rgb else None,
            "front_rgb": front.render_rgb(d) if self.config.front_rgb else None,
        }
        if self.config.self_filter:
            keep = ~front.robot_mask(geom_ids, self.cell.robot_body_geom).reshape(-1)
            self._frames["point_cloud_self_filtered"] = cam.crop_and_sample(
                world[keep], self.config.point_count, seed=self.seed
            )

    def _wrist_depth(self, wrist: cam.Camera) -> np.ndarray:
        """The wrist depth image, self-filtered when `wrist_self_filter` (one render pass either
        way: the depth pass already draws segment colours)."""
        if not self.config.wrist_self_filter:
            return wrist.render_depth(self.data)
        geom_ids, depth = wrist.render(self.data, segmentation=True)
        return cam.fill_robot_pixels(depth, wrist.robot_mask(geom_ids, self.cell.robot_body_geom))

    def _pad_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """The left and the right pad's centres (world frame)."""
        d = self.data
        return tuple(np.mean([d.geom_xpos[g] for g in side], axis=0) for side in self.pads)

    def jaw_width(self) -> float:
        d = self.data
        left, right = self._pad_centres()
        axis = (right - left) / max(np.linalg.norm(right - left), 1e-9)
        extent = sum(
            np.abs(d.geom_xmat[g].reshape(3, 3).T @ axis) @ self.model.geom_size[g]
            for g in (self.pads[0][0], self.pads[1][0])
        )
        return float(max(0.0, np.dot(right - left, axis) - extent))

    def observe(self, frames: bool = True) -> Observation:
        """Proprio now; with `frames`, the cameras render first (at most at `camera_hz`)."""
        if frames:
            self._capture()
        d = self.data
        flange = d.site_xpos[self.flange_site]
        rot = d.site_xmat[self.flange_site].reshape(3, 3)
        base_frame_tcp = flange + rot[:, 2] * self.base.tcp_length_m
        proprio = np.concatenate([base_frame_tcp, _euler_xyz(rot), [self.jaw_width()]])
        return Observation(
            time_s=float(d.time),
            proprio=proprio,
            tcp=d.site_xpos[self.tcp_site].copy(),
            **(self._frames if frames else {}),
        )

    def object_pose(self) -> tuple[np.ndarray, float]:
        """Object position and yaw (privileged: for the scripted expert and the outcome)."""
        d = self.data
        q = d.xquat[self.object_body]
        yaw = 2.0 * np.arctan2(q[3], q[0])
        return d.xpos[self.object_body].copy(), float(yaw)

    def in_bin(self) -> bool:
        pos = self.data.xpos[self.object_body]
        bx, by = self.config.scene.bin_xy
        inside = abs(pos[0] - bx) < BIN_INNER_HALF_M and abs(pos[1] - by) < BIN_INNER_HALF_M
        return bool(inside and pos[2] < self.table_top_z + BIN_WALL_HEIGHT_M)

    def touching_object(self) -> bool:
        d = self.data
        if not d.ncon:
            return False
        pairs = d.contact.geom[: d.ncon]
        obj, grip = self.cell.object_geom_mask, self.cell.gripper_geom_mask
        return bool(np.any((obj[pairs[:, 0]] & grip[pairs[:, 1]]) | (obj[pairs[:, 1]] & grip[pairs[:, 0]])))

    def success(self) -> bool:
        """The paper's success: picked from the table and placed in the box. Placed means the
        gripper opened while holding it and it then rested inside the bin for `PLACE_REST_S`;
        a drop in transit or a reflex stop fails the episode wherever the object lands."""
        s = self.stats
        return bool(
            s.lifted and s.released and not s.dropped and not s.reflex and s.rest_in_bin_s >= PLACE_REST_S
        )

    def cause(self) -> str:
        """Why the episode stands where it does: one of `CAUSES` (judged in that order)."""
        s = self.stats
        if self.success():
            return "success"
        if s.reflex or s.collisions:
            return "contact"
        if not s.lifted:
            return "missed_grasp"
        if s.dropped or (s.released and not self.in_bin()):
            return "drop"
        return "timeout"

    def outcome(self) -> dict:
        s = self.stats
        return {
            "gripper": self.profile.name,
            "profile_id": self.profile.id,
            "object": self.config.scene.object,
            "seed": self.seed,
            "success": self.success(),
            "cause": self.cause(),
            "collisions": s.collisions,
            "contacts": dict(s.contacts),
            "reflex": s.reflex,
            "peak_table_force_n": float(s.peak_table_force_n),
            "min_clearance_m": float(s.min_clearance_m),
            "lifted": s.lifted,
            "released": s.released,
            "dropped": s.dropped,
            "actions": s.actions,
            "sim_time_s": float(self.data.time),
            "object_pose": list(s.object_pose),
            "start_offset_m": list(s.start_offset_m),
        }

    # -- hot swap --------------------------------------------------------------------------
    def swap_gripper(self, profile: GripperProfile) -> None:
        """Replaces the mounted gripper in place: the arm, object and time keep their state.
        The new cell is built (or taken from the cache) first; if that fails nothing changes."""
        cell = self._cell_for(profile)
        arm_q, arm_v = self.data.qpos[:7].copy(), self.data.qvel[:7].copy()
        a = self.object_qadr
        obj_q = self.data.qpos[a : a + 7].copy()
        obj_v = self.data.qvel[self.model.jnt_dofadr[self.model.joint("object_free").id] :][:6].copy()
        t, q_des, stats, closed = (
            self.data.time,
            self.controller.q_des.copy(),
            self.stats,
            self.gripper_closed,
        )
        self.cell = cell
        build = self.gripper
        mujoco.mj_resetData(self.model, self.data)  # a cached cell's data holds its last use
        m, d = self.model, self.data
        d.time = t
        d.qpos[:7], d.qvel[:7] = arm_q, arm_v
        a = self.object_qadr
        d.qpos[a : a + 7] = obj_q
        d.qvel[m.jnt_dofadr[m.joint("object_free").id] :][:6] = obj_v
        if not closed:  # a closed gripper's new fingers start at rest and its actuator closes them
            self._open_fingers()
        self.gripper_closed = closed
        d.ctrl[self.actuator_id] = build.ctrl_close if closed else build.ctrl_open
        mujoco.mj_forward(m, d)
        self.controller.reset(d.qpos[:7])
        self.controller.q_des = q_des
        if self.config.tool_yaw:  # the new hand keeps the commanded yaw, not the measured one
            self._turn_tool(self.tool_yaw)
        d.ctrl[:7] = q_des
        # The TCP moved by the length change: re-base the target on the new gripper's TCP.
        self.target = self.controller.commanded_tcp()
        self.stats = stats
        self._last_camera_t = -np.inf  # the next observation renders the new gripper
