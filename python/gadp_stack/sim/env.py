"""The Panda cell as one simulation object: relative TCP actions at 2 Hz executed by the
Cartesian controller, cameras at 5 Hz, episode outcome and safety figures, live gripper swap.
`PandaSim` implements the cell interface (`gadp_stack.cell.Cell`); its parts live beside it:
the cells and their cache (`cells`), motion (`motion`), safety (`safety`), task grading
(`task`), sensing (`sensing`), the wrist camera's geometry (`wrist_geometry`), the swap's state
transfer (`swap`)."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from gadp_stack.cell import (
    CellConstraints,
    CellFeatures,
    EpisodeOutcome,
    EpisodeProgress,
    Observation,
    WristCameraGeometry,
)
from gadp_stack.core import GripperProfile
from gadp_stack.object_profile import spec_of as object_spec_of
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.sim import cameras as cam
from gadp_stack.sim import motion, task
from gadp_stack.sim.cells import CellCache, GripperCell
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.controller import CartesianController
from gadp_stack.sim.geometry import jaw_width, lowest_z, mesh_lowest_z
from gadp_stack.sim.grippers import GripperBuild, lowest_point_z
from gadp_stack.sim.motion import START_OFFSET_MAX_M, START_OFFSET_MIN_M
from gadp_stack.sim.safety import SafetyMonitor, fingertip_clearance
from gadp_stack.sim.scene import PROCEDURAL_OBJECT
from gadp_stack.sim.sensing import FrameCapture, proprio
from gadp_stack.sim.stats import EpisodeStats
from gadp_stack.sim.swap import transfer_state
from gadp_stack.sim.wrist_geometry import wrist_camera_geometry


class PandaSim:
    """The emulated cell. Not thread-safe; one per process."""

    def __init__(self, profile: GripperProfile, config: SimConfig | None = None) -> None:
        self.config = config or SimConfig()
        self.base = GripperProfile.load(BASE_GRIPPER)
        self.rng = np.random.default_rng(0)
        self.seed = 0
        self._cells = CellCache(self.config, self.base)
        self.cell = self._cells.cell_for(profile)
        self._frames = FrameCapture(self.config)
        self.reset(seed=0)

    # -- the mounted cell's parts, read by the tools, the data collection and the tests ------
    @property
    def gripper(self) -> GripperBuild:
        return self.cell.gripper

    @property
    def profile(self) -> GripperProfile:
        return self.gripper.profile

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
    def object_body(self) -> int:
        return self.cell.object_body

    # -- the cells ---------------------------------------------------------------------------
    def close(self) -> None:
        """Releases the renderers of every cell."""
        self._cells.close()
        self.cell.cameras = {}

    def prepare(self, profiles: list[GripperProfile]) -> None:
        """Builds the cells of grippers that may be swapped in later, so that those swaps skip
        the scene compile and the renderer set-up."""
        self._cells.prepare(profiles, self.profile)

    # -- the cell interface's fixed parts ----------------------------------------------------
    @property
    def features(self) -> CellFeatures:
        return CellFeatures(
            self_filtered_cloud=self.config.self_filter,
            tool_yaw=self.config.tool_yaw,
            mount_compensation=self.config.scene.mount_compensation,
        )

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def table_top_z(self) -> float:
        """Where the table's top truly is (z = 0 unless the scene has a table calibration error)."""
        return self.config.scene.table_height_error_m

    @property
    def keepout_boxes(self) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        """The scene's keep-out boxes for the safety projection: the bin's walls and floor, then the
        cell's own (`safety.keepout_boxes`), then the scene's obstacles."""
        scene = self.config.scene
        own = [(b.min, b.max) for b in scene.spec.safety.keepout_boxes]
        return [*scene.bin_keepout_boxes(), *own, *(o.box for o in scene.obstacles)]

    def constraints(self) -> CellConstraints:
        return CellConstraints(keepout_boxes=tuple(self.keepout_boxes), cell=self.config.scene.cell)

    def wrist_camera_geometry(self) -> WristCameraGeometry:
        return wrist_camera_geometry(self.cell)

    @property
    def turns_mount_back(self) -> bool:
        """Whether the arm holds the mounted TCP as G0's was held (a bent mount, compensated)."""
        return self.config.scene.mount_compensation and not self.profile.is_straight

    # -- episode ---------------------------------------------------------------------------
    def reset(self, seed: int, object_xy: tuple[float, float] | None = None) -> Observation:
        """Home (the mounted TCP where G0's is in the home posture; or a random offset of it,
        `randomize_start`), gripper open, object placed (fixed pose, or randomised from `seed`)."""
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:7] = self.config.scene.spec.arm.home_joints_rad
        object_xy, object_yaw, start_offset = self._draw_start(object_xy)
        self._place_object(object_xy, object_yaw)
        d.ctrl[self.cell.actuator_id] = self.gripper.ctrl_open
        motion.open_fingers(m, d, self.gripper)
        mujoco.mj_forward(m, d)
        self.controller.reset(d.qpos[:7])
        # Set before the start IK, so that a start it refuses is recorded as this episode's.
        self.stats = EpisodeStats(
            start_offset_m=tuple(float(v) for v in start_offset),
            object_pose=(float(object_xy[0]), float(object_xy[1]), float(object_yaw)),
        )
        if self.turns_mount_back:
            # A bent mount turned back: the mounted TCP frame held as G0's (the flange's at home),
            # starting where G0's TCP was.
            flange = d.site_xpos[self.cell.flange_site]
            home = d.site_xmat[self.cell.flange_site].reshape(3, 3).copy()
            g0_tcp = flange + home[:, 2] * self.base.tcp_length_m
            start = g0_tcp + start_offset - self.controller.commanded_tcp()
            clock = np.radians(self.profile.mount_clock_deg)
            hand = (
                f"{self.profile.name} (mount clock_deg {self.profile.mount_clock_deg:g}, tilt_deg "
                f"{self.profile.mount_tilt_deg:g}, offset_m {list(self.profile.mount_offset_m)})"
            )
            motion.ik_to_pose(self.controller, m, d, start, home, clock, hand)
        else:
            # Home is a TCP pose: the mounted gripper's TCP starts where G0's did in the
            # demonstrations (-dh along the tool, which points down), so the policy's first mapped
            # height is theirs. From the shared joint posture a 13 cm gripper's TCP would start 7 cm
            # higher.
            start = start_offset + np.array([0.0, 0.0, -self.cell.mapping.height_offset_m])
            if start.any():  # kinematic IK to the start, before any physics step
                motion.ik_to_offset(self.controller, m, d, start)
        d.ctrl[:7] = d.qpos[:7]
        self.target = self.controller.commanded_tcp()
        self._tool_home = self.controller.orientation.copy()
        self.tool_yaw = 0.0
        self.gripper_closed = False
        self._safety = SafetyMonitor()
        self._task = task.PickAndPlace()
        if (
            self.config.scene.obstacles
        ):  # counted only where there are obstacles, so records without keep their keys
            self.stats.contacts["obstacle"] = 0
        self._settle(0.3)
        self._frames = FrameCapture(self.config)
        return self.observe()

    def _draw_start(
        self, object_xy: tuple[float, float] | None
    ) -> tuple[tuple[float, float], float, np.ndarray]:
        """The object's position and yaw and the TCP's start offset, drawn from the episode's
        generator in a fixed order (the seeds' poses depend on it)."""
        sc, layout = self.config.scene, self.config.scene.layout()
        if object_xy is None:
            if sc.randomize_object:
                (x0, y0), (x1, y1) = layout.object_region
                object_xy = (self.rng.uniform(x0, x1), self.rng.uniform(y0, y1))
            else:
                object_xy = layout.object_xy
        yaw = (
            self.rng.uniform(-layout.object_yaw_range_rad, layout.object_yaw_range_rad)
            if sc.randomize_object
            else 0.0
        )
        start_offset = (
            self.rng.uniform(START_OFFSET_MIN_M, START_OFFSET_MAX_M)
            if self.config.randomize_start
            else np.zeros(3)
        )
        return object_xy, yaw, start_offset

    def _place_object(self, object_xy: tuple[float, float], yaw: float) -> None:
        """The object at `object_xy`, turned `yaw`, resting on the (true) table."""
        scene = self.config.scene
        if scene.object == PROCEDURAL_OBJECT:
            yaw += np.pi / 2  # the jaws close along world y: a shape's width (body x) lies across them
        else:
            yaw += object_spec_of(scene.object_profile).placement_yaw_rad
        m, d, a = self.model, self.data, self.cell.object_qadr
        d.qpos[a : a + 3] = [object_xy[0], object_xy[1], 0.1]
        d.qpos[a + 3 : a + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        mujoco.mj_forward(m, d)
        # Per geom, not `geometry.lowest_z`: its vectorised sums differ from these in the last bit
        # for about one placement in twelve, and every recorded episode was placed this way.
        lowest = min(
            mesh_lowest_z(m, d, g)
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
            else lowest_point_z(m, d, g)
            for g in self.cell.object_geoms
        )
        d.qpos[a + 2] += self.table_top_z - lowest

    def _settle(self, seconds: float) -> None:
        ticks = int(round(seconds * self.config.servo_hz))
        for _ in range(ticks):
            self._servo_tick(self.target)

    def _servo_tick(self, target: np.ndarray) -> None:
        m, d, cell = self.model, self.data, self.cell
        if not self.stats.reflex:
            d.ctrl[:7] = motion.servo_command(self.controller, target, 1.0 / self.config.servo_hz)
        near, touchable = self._safety.gates(cell, self.stats, self.table_top_z)
        for _ in range(cell.physics_per_servo):  # safety is watched at every physics step
            mujoco.mj_step(m, d)
            if touchable:
                self._safety.watch_contacts(cell, self.stats)
            if near:
                self.stats.min_clearance_m = min(self.stats.min_clearance_m, self.fingertip_clearance())
        self._task.grade_tick(self.stats, self, 1.0 / self.config.servo_hz)

    def step(
        self, action: np.ndarray, on_tick: Callable[[int], None] | None = None, frames: bool = True
    ) -> Observation:
        """Executes one relative action over one action period and returns the observation
        (with camera frames unless `frames` is False: nobody reads them then).
        `on_tick(k)` runs after servo tick k (the stack's sim node paces and publishes there)."""
        a = motion.checked_action(action)
        yaw_start = self.tool_yaw
        limits = self.config.scene.spec.arm.limits
        yaw_goal = motion.yaw_goal(a, yaw_start, self.config.tool_yaw, limits)
        self.gripper_closed = bool(a[7] > a[6])
        g = self.gripper
        self.data.ctrl[self.cell.actuator_id] = g.ctrl_close if self.gripper_closed else g.ctrl_open
        self.target = self.planning_origin()
        start = self.target.copy()
        goal = motion.tcp_goal(start, a, limits)
        ticks = int(round(self.config.action_period_s * self.config.servo_hz))
        for k in range(1, ticks + 1):
            s = motion.smooth_fraction(k, ticks)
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
        self.controller.orientation = motion.tool_orientation(yaw, self._tool_home)
        self.tool_yaw = yaw

    def hold_tick(self) -> None:
        """One servo tick holding the commanded target (the arm idles between actions)."""
        self._servo_tick(self.target)

    def planning_origin(self) -> np.ndarray:
        """Where the next action starts from: the commanded TCP target, or the measured TCP when
        the two drifted apart by more than `motion.RESYNC_DISTANCE_M` (e.g. blocked by a contact).
        The safety projection must plan from this point, not from the measured TCP."""
        return motion.planning_origin(self.target, self.data.site_xpos[self.cell.tcp_site])

    # -- sensing -----------------------------------------------------------------------------
    def observe(self, frames: bool = True) -> Observation:
        """Proprio now; with `frames`, the cameras render first (at most at `camera_hz`)."""
        if frames:
            self._frames.capture(self.cell, self.seed)
        d = self.data
        return Observation(
            time_s=float(d.time),
            proprio=proprio(self.cell, self.base.tcp_length_m),
            tcp=d.site_xpos[self.cell.tcp_site].copy(),
            **(self._frames.frames if frames else {}),
        )

    def render_front_rgb(self) -> np.ndarray:
        return self.cameras["front"].render_rgb(self.data)

    def jaw_width(self) -> float:
        return jaw_width(self.model, self.data, self.cell.pads)

    def fingertip_clearance(self) -> float:
        """The lowest finger point's height above the surface below it now (table, bin floor or
        wall); `stats.min_clearance_m` is its minimum over every physics step of the episode."""
        return fingertip_clearance(self.cell, self.table_top_z)

    # -- the task's privileged view (`task.TaskScene`) -----------------------------------------
    def object_pose(self) -> tuple[np.ndarray, float]:
        """Object position and yaw (privileged: for the scripted expert and the outcome)."""
        d = self.data
        q = d.xquat[self.object_body]
        yaw = 2.0 * np.arctan2(q[3], q[0])
        return d.xpos[self.object_body].copy(), float(yaw)

    def tcp_z(self) -> float:
        return float(self.data.site_xpos[self.cell.tcp_site][2])

    def object_lowest_z(self) -> float:
        return lowest_z(self.model, self.data, self.cell.object_geom_ids)

    def object_speed(self) -> float:
        dof = self.cell.object_dof
        return float(np.linalg.norm(self.data.qvel[dof : dof + 3]))

    def in_bin(self) -> bool:
        return task.in_bin(self.data.xpos[self.object_body], self.config.scene, self.table_top_z)

    def touching_object(self) -> bool:
        d = self.data
        if not d.ncon:
            return False
        pairs = d.contact.geom[: d.ncon]
        obj, grip = self.cell.object_geom_mask, self.cell.gripper_geom_mask
        return bool(np.any((obj[pairs[:, 0]] & grip[pairs[:, 1]]) | (obj[pairs[:, 1]] & grip[pairs[:, 0]])))

    # -- grading -----------------------------------------------------------------------------
    def success(self) -> bool:
        return task.success(self.stats)

    def cause(self) -> str:
        return task.cause(self.stats, self.in_bin())

    def progress(self) -> EpisodeProgress:
        s = self.stats
        return EpisodeProgress(actions=s.actions, success=self.success(), reflex=s.reflex)

    def outcome(self) -> EpisodeOutcome:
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
            "grasp_height_m": s.grasp_height_m,
            "actions": s.actions,
            "sim_time_s": float(self.data.time),
            "object_pose": list(s.object_pose),
            "start_offset_m": list(s.start_offset_m),
        }

    # -- hot swap --------------------------------------------------------------------------
    def swap_gripper(self, profile: GripperProfile) -> None:
        """Replaces the mounted gripper in place: the arm, object and time keep their state.
        The new cell is built (or taken from the cache) first; if that fails nothing changes."""
        cell: GripperCell = self._cells.cell_for(profile)
        transfer_state(self.cell, cell, self.gripper_closed)
        old_turned_back = self.turns_mount_back
        self.cell = cell
        if self.turns_mount_back:  # the arm turns the new hand back, pulled to its turned home
            clock = np.radians(profile.mount_clock_deg)
            self.controller.home_q = motion.turned_home(self.controller, self._tool_home, clock)
        # The new hand keeps the commanded yaw, not the measured one; a bent mount on either side
        # of the swap keeps the mounted TCP frame held as G0's.
        if self.config.tool_yaw or old_turned_back or self.turns_mount_back:
            self._turn_tool(self.tool_yaw)
        self.data.ctrl[:7] = self.controller.q_des
        # The TCP moved by the length change: re-base the target on the new gripper's TCP.
        self.target = self.controller.commanded_tcp()
        self._frames.last_t = -np.inf  # the next observation renders the new gripper
