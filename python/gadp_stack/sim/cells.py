"""The compiled cell of each gripper (scene, data, the ids the emulator reads, renderers), built
once and cached, so that a swap back to a gripper is a state copy."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gadp_stack.core import GripperMapping, GripperProfile
from gadp_stack.sim import cameras as cam
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.controller import CartesianController
from gadp_stack.sim.geometry import horizontal_surfaces
from gadp_stack.sim.grippers import GripperBuild, build_gripper
from gadp_stack.sim.scene import build_scene, check_object_extent

# Gripper cells kept built for swaps (each holds a compiled model and two renderers).
MAX_CACHED_CELLS = 8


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
    surface_kind: np.ndarray  # per geom: 0 other, 1 table, 2 bin, 3 obstacle
    robot_geom: np.ndarray  # per geom: a collidable arm or hand geom
    moving_robot_geom_ids: np.ndarray
    surfaces: np.ndarray  # rows (x0, y0, x1, y1, top_z) of the bin's and the obstacles' surfaces
    object_dof: int
    robot_body_geom: np.ndarray
    finger_geom_ids: np.ndarray
    object_geom_ids: np.ndarray
    object_geom_mask: np.ndarray
    gripper_geom_mask: np.ndarray


def _robot_geoms(m: mujoco.MjModel, gripper: GripperBuild) -> dict:
    """Which geoms belong to the gripper, its fingers, the robot and the surfaces it may touch."""
    gripper_bodies = {
        m.body(i).id for i in range(m.nbody) if m.body(i).name.startswith(("gripper/", "adapter"))
    }
    gripper_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] in gripper_bodies and m.geom_contype[g]}
    finger_bodies = {m.body("gripper/" + b).id for b in gripper.finger_bodies}
    robot_bodies = {
        b for b in range(m.nbody) if m.body(b).name.startswith(("link", "attachment", "adapter", "gripper/"))
    }
    bin_body = m.body("bin").id
    # Per geom: 0 = other, 1 = table, 2 = bin, 3 = obstacle (the surfaces a robot contact is counted on);
    # and whether the geom belongs to the arm or the hand (collidable ones only).
    surface_kind = np.zeros(m.ngeom, dtype=np.int8)
    surface_kind[m.geom("table").id] = 1
    surface_kind[m.geom_bodyid == bin_body] = 2
    surface_bodies = [bin_body]
    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "obstacles") >= 0:
        surface_bodies.append(m.body("obstacles").id)
        surface_kind[m.geom_bodyid == surface_bodies[-1]] = 3
    robot_geom = np.isin(m.geom_bodyid, list(robot_bodies)) & (
        (m.geom_contype != 0) | (m.geom_conaffinity != 0)
    )
    return {
        "gripper_geoms": gripper_geoms,
        "finger_geoms": [g for g in gripper_geoms if m.geom_bodyid[g] in finger_bodies],
        "surface_kind": surface_kind,
        "robot_geom": robot_geom,
        # The base (link0) stands on the table and never moves: the contact gate ignores it.
        "moving_robot_geom_ids": np.flatnonzero(robot_geom & (m.geom_bodyid != m.body("link0").id)),
        "surfaces": horizontal_surfaces(m, surface_bodies),
        "robot_body_geom": np.isin(m.geom_bodyid, list(robot_bodies)),
        "finger_geom_ids": np.array([g for g in sorted(gripper_geoms) if m.geom_bodyid[g] in finger_bodies]),
        "gripper_geom_mask": np.isin(np.arange(m.ngeom), sorted(gripper_geoms)),
    }


def build_cell(gripper: GripperBuild, config: SimConfig, base: GripperProfile) -> GripperCell:
    """The cell of one gripper. Builds without touching any other cell, so a failure changes
    nothing."""
    spec = build_scene(gripper, config.scene)
    m = spec.compile()
    check_object_extent(m, config.scene)
    object_body = m.body("object").id
    cameras = {}
    if config.render:
        layout = config.scene.layout()
        cameras = {
            "front": cam.Camera(m, "front", layout.front_size),
            "wrist": cam.Camera(m, "wrist", layout.wrist_size),
        }
    return GripperCell(
        gripper=gripper,
        spec=spec,
        model=m,
        data=mujoco.MjData(m),
        mapping=GripperMapping(base, gripper.profile, config.scene.mount_compensation),
        controller=CartesianController(m, "tcp", config.scene.spec.arm),
        flange_site=m.site("attachment_site").id,
        tcp_site=m.site("tcp").id,
        actuator_id=m.actuator("gripper/" + gripper.actuator).id,
        table_id=m.geom("table").id,
        pads=(
            [m.geom("gripper/" + n).id for n in gripper.left_pads],
            [m.geom("gripper/" + n).id for n in gripper.right_pads],
        ),
        object_body=object_body,
        object_geoms={g for g in range(m.ngeom) if m.geom_bodyid[g] == object_body},
        object_qadr=m.jnt_qposadr[m.joint("object_free").id],
        physics_per_servo=int(round(1.0 / (config.servo_hz * m.opt.timestep))),
        cameras=cameras,
        object_dof=m.jnt_dofadr[m.joint("object_free").id],
        object_geom_ids=np.flatnonzero(m.geom_bodyid == object_body),
        object_geom_mask=m.geom_bodyid == object_body,
        **_robot_geoms(m, gripper),
    )


class CellCache:
    """The built cells, most recently used last; at most `MAX_CACHED_CELLS`."""

    def __init__(self, config: SimConfig, base: GripperProfile) -> None:
        self.config = config
        self.base = base
        self.cells: dict[str, GripperCell] = {}

    def cell_for(self, profile: GripperProfile) -> GripperCell:
        """The cell of a profile: cached (a swap back is then a state copy), or built now."""
        cell = self.cells.pop(profile.id, None) or build_cell(
            build_gripper(profile, self.config.scene.fingertip_reach_error_m), self.config, self.base
        )
        self.cells[profile.id] = cell  # most recently used last
        while len(self.cells) > MAX_CACHED_CELLS:
            old_id = next(iter(self.cells))
            if old_id == profile.id:
                break
            for c in self.cells.pop(old_id).cameras.values():
                c.close()
        return cell

    def prepare(self, profiles: list[GripperProfile], current: GripperProfile) -> None:
        """Builds the cells of grippers that may be swapped in later, keeping `current`'s the most
        recently used."""
        for p in profiles[: MAX_CACHED_CELLS - 1]:
            if p.id != current.id:
                self.cell_for(p)
        self.cells[current.id] = self.cells.pop(current.id)

    def close(self) -> None:
        """Releases the renderers of every cell."""
        for cell in self.cells.values():
            for c in cell.cameras.values():
                c.close()
        self.cells.clear()
