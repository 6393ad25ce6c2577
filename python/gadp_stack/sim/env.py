"""The Panda cell as one simulation object: relative TCP actions at 2 Hz executed by the
Cartesian controller, cameras at 5 Hz, episode outcome and safety figures, live gripper swap."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from gadp_stack.core import GripperMapping, GripperProfile
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.sim import cameras as cam
from gadp_stack.sim.controller import CartesianController
from gadp_stack.sim.grippers import GripperBuild, build_gripper, lowest_point_z
from gadp_stack.sim.scene import ARM_HOME_Q, BIN_INNER_HALF_M, BIN_WALL_HEIGHT_M, SceneConfig, build_scene

ACTION_DIM = 8  # dx, dy, dz, droll, dpitch, dyaw, open, close
# Largest TCP displacement one action may command per axis (m); larger ones are clamped.
MAX_ACTION_STEP_M = 0.05
# The commanded TCP target stays in this box (m).
TARGET_MIN = np.array([0.2, -0.45, 0.0])
TARGET_MAX = np.array([0.8, 0.45, 0.6])
# Re-base the commanded target on the measured TCP when they drift this far apart (m).
RESYNC_DISTANCE_M = 0.01
# Collision reflex: total normal force between gripper and table above which the arm stops,
# as the Panda's collision reflex would (franka_ros default thresholds are tens of newtons).
REFLEX_FORCE_N = 30.0
# Gripper cells kept built for swaps (each holds a compiled model and two renderers).
MAX_CACHED_CELLS = 8
# The object counts as picked once its lowest point rose this far above the table (m).
LIFT_HEIGHT_M = 0.03


@dataclass(frozen=True)
class SimConfig:
    """Rates and rendering of the emulator; validated at construction."""

    action_period_s: float = 0.5
    servo_hz: float = 100.0
    camera_hz: float = 5.0
    render: bool = True
    point_count: int = 2048
    scene: SceneConfig = field(default_factory=SceneConfig)

    def __post_init__(self) -> None:
        steps = self.action_period_s * self.servo_hz
        if not (0.05 <= self.action_period_s <= 5.0):
            raise ValueError(f"sim.action_period_s = {self.action_period_s}: expected 0.05..5 s")
        if not (self.servo_hz >= 100.0 and abs(steps - round(steps)) < 1e-9):
            raise ValueError(f"sim.servo_hz = {self.servo_hz}: at least 100 Hz, a whole number of ticks per action")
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
    front_depth: np.ndarray | None = None
    wrist_rgb: np.ndarray | None = None
    wrist_depth: np.ndarray | None = None
    camera_time_s: float | None = None


@dataclass
class EpisodeStats:
    """Outcome and safety figures of the current episode."""

    min_clearance_m: float = np.inf
    collisions: int = 0
    peak_table_force_n: float = 0.0
    reflex: bool = False
    lifted: bool = False
    actions: int = 0


def _euler_xyz(rot: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (extrinsic x-y-z) of a rotation matrix."""
    pitch = np.arcsin(-np.clip(rot[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), pitch, np.arctan2(rot[1, 0], rot[0, 0])])


class PandaSim:
    """The emulated cell. Not thread-safe; one per process."""

    def __init__(self, profile: GripperProfile, config: SimConfig | None = None) -> None:
        self.config = config or SimConfig()
        self.base = GripperProfile.load(BASE_GRIPPER)
        self.rng = np.random.default_rng(0)
        self.cameras: dict[str, cam.Camera] = {}
        self.seed = 0
        self._cells: dict[str, dict] = {}
        self.__dict__.update(self._cell_for(profile))
        self.reset(seed=0)

    # -- model -----------------------------------------------------------------------------
    def _build_cell(self, gripper: GripperBuild) -> dict:
        """Everything that depends on the mounted gripper: the compiled scene, its data, ids and
        renderers. Builds without touching the current cell, so a failure changes nothing."""
        spec = build_scene(gripper, self.config.scene)
        m = spec.compile()
        gripper_bodies = {m.body(i).id for i in range(m.nbody) if m.body(i).name.startswith(("gripper/", "adapter"))}
        gripper_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] in gripper_bodies and m.geom_contype[g]}
        finger_bodies = {m.body("gripper/" + b).id for b in gripper.finger_bodies}
        object_body = m.body("object").id
        cameras = {}
        if self.config.render:
            sc = self.config.scene
            cameras = {"front": cam.Camera(m, "front", sc.front_size), "wrist": cam.Camera(m, "wrist", sc.wrist_size)}
        return dict(
            gripper=gripper, spec=spec, model=m, data=mujoco.MjData(m), mapping=GripperMapping(self.base, gripper.profile),
            controller=CartesianController(m, "tcp", np.array(ARM_HOME_Q)), flange_site=m.site("attachment_site").id,
            tcp_site=m.site("tcp").id, actuator_id=m.actuator("gripper/" + gripper.actuator).id, table_id=m.geom("table").id,
            gripper_geoms=gripper_geoms, finger_geoms=[g for g in gripper_geoms if m.geom_bodyid[g] in finger_bodies],
            pads=([m.geom("gripper/" + n).id for n in gripper.left_pads], [m.geom("gripper/" + n).id for n in gripper.right_pads]),
            object_body=object_body, object_geoms={g for g in range(m.ngeom) if m.geom_bodyid[g] == object_body},
            object_qadr=m.jnt_qposadr[m.joint("object_free").id],
            physics_per_servo=int(round(1.0 / (self.config.servo_hz * m.opt.timestep))), cameras=cameras,
        )

    def _cell_for(self, profile: GripperProfile) -> dict:
        """The cell of a profile: cached (a swap back is then a state copy), or built now."""
        cell = self._cells.pop(profile.id, None) or self._build_cell(build_gripper(profile))
        self._cells[profile.id] = cell  # most recently used last
        while len(self._cells) > MAX_CACHED_CELLS:
            old_id = next(iter(self._cells))
            if old_id == profile.id:
                break
            for c in self._cells.pop(old_id)["cameras"].values():
                c.close()
        return cell

    def close(self) -> None:
        """Releases the renderers of every cell."""
        for cell in self._cells.values():
            for c in cell["cameras"].values():
                c.close()
        self._cells.clear()
        self.cameras = {}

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
        """Home posture, gripper open, object placed (fixed pose, or randomised from `seed`)."""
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
        yaw = self.rng.uniform(-sc.object_yaw_range_rad, sc.object_yaw_range_rad) if sc.randomize_object else 0.0
        if sc.object == "banana":
            yaw += np.pi / 2  # its middle runs along x, across the jaws
        a = self.object_qadr
        d.qpos[a : a + 3] = [object_xy[0], object_xy[1], 0.1]
        d.qpos[a + 3 : a + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_forward(m, d)
        lowest = min(lowest_point_z(m, d, g) for g in self.object_geoms)
        d.qpos[a + 2] -= lowest  # resting on the table
        d.ctrl[self.actuator_id] = self.gripper.ctrl_open
        self._open_fingers()
        mujoco.mj_forward(m, d)
        self.controller.reset(d.qpos[:7])
        d.ctrl[:7] = d.qpos[:7]
        self.target = self.controller.commanded_tcp()
        self.gripper_closed = False
        self._touching = False
        self.stats = EpisodeStats()
        self._object_start_z = float(d.xpos[self.object_body][2])
        self._settle(0.3)
        self._last_camera_t = -np.inf
        self._frames: dict = {}
        self._capture()
        return self.observe()

    def _open_fingers(self) -> None:
        m, d = self.model, self.data
        for j in range(m.njnt):
            name = m.joint(j).name
            if name.startswith("gripper/") and m.jnt_type[j] in (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE):
                lo, hi = m.jnt_range[j]
                d.qpos[m.jnt_qposadr[j]] = hi if self.profile.kind != "robotiq_2f85" else 0.0

    def _settle(self, seconds: float) -> None:
        ticks = int(round(seconds * self.config.servo_hz))
        for _ in range(ticks):
            self._servo_tick(self.target)

    def _servo_tick(self, target: np.ndarray) -> None:
        m, d = self.model, self.data
        dt = 1.0 / self.config.servo_hz
        if not self.stats.reflex:
            ctrl = self.controller.servo(target, dt)
            if not np.all(np.isfinite(ctrl)):
                raise FloatingPointError("non-finite joint command refused")
            d.ctrl[:7] = ctrl
        mujoco.mj_step(m, d, nstep=self.physics_per_servo)
        self._monitor()

    def _monitor(self) -> None:
        m, d = self.model, self.data
        force = np.zeros(6)
        table_force = 0.0
        touching = False
        for i in range(d.ncon):
            c = d.contact[i]
            pair = {c.geom1, c.geom2}
            if self.table_id in pair and (pair - {self.table_id}) <= self.gripper_geoms:
                mujoco.mj_contactForce(m, d, i, force)
                table_force += abs(force[0])
                touching = True
        if touching and not self._touching:
            self.stats.collisions += 1
        self._touching = touching
        self.stats.peak_table_force_n = max(self.stats.peak_table_force_n, table_force)
        if table_force > REFLEX_FORCE_N and not self.stats.reflex:
            self.stats.reflex = True
            d.ctrl[:7] = d.qpos[:7]  # the reflex holds the arm where it is
        clearance = min(lowest_point_z(m, d, g) for g in self.finger_geoms)
        self.stats.min_clearance_m = min(self.stats.min_clearance_m, clearance)
        if min(lowest_point_z(m, d, g) for g in self.object_geoms) > LIFT_HEIGHT_M:
            self.stats.lifted = True

    def step(self, action: np.ndarray, on_tick: Callable[[int], None] | None = None) -> Observation:
        """Executes one relative action over one action period and returns the observation.
        `on_tick(k)` runs after servo tick k (the stack's sim node paces and publishes there)."""
        a = np.asarray(action, dtype=float)
        if a.shape != (ACTION_DIM,):
            raise ValueError(f"action must have shape ({ACTION_DIM},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action {a.tolist()} is not finite: refused before it reaches a motor")
        delta = np.clip(a[:3], -MAX_ACTION_STEP_M, MAX_ACTION_STEP_M)
        # Rotations (a[3:6]) are accepted but held: the tool keeps its downward orientation, as
        # in the reference implementation.
        self.gripper_closed = bool(a[7] > a[6])
        d = self.data
        d.ctrl[self.actuator_id] = self.gripper.ctrl_close if self.gripper_closed else self.gripper.ctrl_open
        self.target = self.planning_origin()
        start = self.target.copy()
        goal = np.clip(start + delta, TARGET_MIN, TARGET_MAX)
        ticks = int(round(self.config.action_period_s * self.config.servo_hz))
        for k in range(1, ticks + 1):
            s = 0.5 - 0.5 * np.cos(np.pi * k / ticks)
            self._servo_tick(start + s * (goal - start))
            self._capture()
            if on_tick is not None:
                on_tick(k)
        self.target = goal
        self.stats.actions += 1
        return self.observe()

    def hold_tick(self) -> None:
        """One servo tick holding the commanded target (the arm idles between actions)."""
        self._servo_tick(self.target)
        self._capture()

    def planning_origin(self) -> np.ndarray:
        """Where the next action starts from: the commanded TCP target, or the measured TCP when
        the two drifted apart by more than `RESYNC_DISTANCE_M` (e.g. blocked by a contact). The
        safety projection must plan from this point, not from the measured TCP."""
        measured = self.data.site_xpos[self.tcp_site]
        if np.linalg.norm(self.target - measured) > RESYNC_DISTANCE_M:
            return measured.copy()
        return self.target.copy()

    def _capture(self) -> None:
        """Renders the cameras when a camera period has elapsed (5 Hz by default)."""
        if not self.cameras or self.data.time - self._last_camera_t < 1.0 / self.config.camera_hz - 1e-9:
            return
        d = self.data
        self._last_camera_t = d.time
        front, wrist = self.cameras["front"], self.cameras["wrist"]
        depth = front.render_depth(d)
        points = cam.crop_and_sample(front.points_world(d, depth), self.config.point_count, seed=self.seed)
        self._frames = {
            "front_depth": depth, "point_cloud": points, "wrist_rgb": wrist.render_rgb(d),
            "wrist_depth": wrist.render_depth(d), "camera_time_s": d.time,
        }

    def jaw_width(self) -> float:
        d = self.data
        left = np.mean([d.geom_xpos[g] for g in self.pads[0]], axis=0)
        right = np.mean([d.geom_xpos[g] for g in self.pads[1]], axis=0)
        axis = (right - left) / max(np.linalg.norm(right - left), 1e-9)
        extent = sum(np.abs(d.geom_xmat[g].reshape(3, 3).T @ axis) @ self.model.geom_size[g] for g in (self.pads[0][0], self.pads[1][0]))
        return float(max(0.0, np.dot(right - left, axis) - extent))

    def observe(self) -> Observation:
        d = self.data
        flange = d.site_xpos[self.flange_site]
        rot = d.site_xmat[self.flange_site].reshape(3, 3)
        base_frame_tcp = flange + rot[:, 2] * self.base.tcp_length_m
        proprio = np.concatenate([base_frame_tcp, _euler_xyz(rot), [self.jaw_width()]])
        return Observation(time_s=float(d.time), proprio=proprio, tcp=d.site_xpos[self.tcp_site].copy(), **self._frames)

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
        return bool(inside and pos[2] < BIN_WALL_HEIGHT_M)

    def touching_object(self) -> bool:
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if (c.geom1 in self.object_geoms and c.geom2 in self.gripper_geoms) or (c.geom2 in self.object_geoms and c.geom1 in self.gripper_geoms):
                return True
        return False

    def success(self) -> bool:
        """The paper's success: picked from the table and placed in the box (released, no reflex)."""
        return bool(self.stats.lifted and self.in_bin() and not self.touching_object() and not self.stats.reflex)

    def outcome(self) -> dict:
        s = self.stats
        return {
            "gripper": self.profile.name, "object": self.config.scene.object, "seed": self.seed, "success": self.success(),
            "collisions": s.collisions, "reflex": s.reflex, "peak_table_force_n": s.peak_table_force_n,
            "min_clearance_m": s.min_clearance_m, "actions": s.actions,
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
        t, q_des, stats, closed = self.data.time, self.controller.q_des.copy(), self.stats, self.gripper_closed
        self.__dict__.update(cell)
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
        d.ctrl[:7] = q_des
        # The TCP moved by the length change: re-base the target on the new gripper's TCP.
        self.target = self.controller.commanded_tcp()
        self.stats = stats
        self._last_camera_t = -np.inf
        self._capture()
