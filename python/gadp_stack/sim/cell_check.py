"""`gadp sim check --cell`: a cell profile's numbers against the cell the emulator builds from it,
as `gadp sim check` measures a gripper against its profile. With the base gripper G0 mounted:
the home TCP the posture gives, whether the arm reaches every corner of the object region and the
bin from home (kinematic IK, the emulator's own controller), whether the fixed camera sees them,
whether the wrist camera sees the table, and the built model's servo gains and table top. With
`target_box`, also whether it reaches the corners of the controller's target box (a cell whose
arm must track wherever a command may go)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gadp_stack.core import (
    CELL_CHECK_ANGLE_TOLERANCE_RAD,
    CELL_CHECK_TOLERANCE_M,
    CellProfile,
    GripperProfile,
)
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig

# Heights the reach is checked at (TCP of G0, table top at 0): at a grasp of a 5 cm block, and
# where the expert carries an object over the bin (`ExpertConfig.carry_z_m`).
GRASP_TCP_Z_M = 0.03
CARRY_TCP_Z_M = 0.15
# Kinematic IK from home: the emulator's controller, stepped until the TCP settles on the target.
REACH_IK_STEPS = 600
REACH_IK_DT_S = 0.05
# The wrist camera at home must see the table within this depth along its optical axis (m).
WRIST_VIEW_MAX_DEPTH_M = 1.0
# How far the IK may settle from a corner of the target box (m): past this the clamp lets a command
# go where the arm does not follow it (the wrist near a singularity, the servos losing the tool).
TARGET_BOX_REACH_TOLERANCE_M = 0.01


@dataclass(frozen=True)
class CellMeasurement:
    """One check: what the profile states (or the check demands), what the built cell gives."""

    quantity: str
    expected: str
    measured: str
    ok: bool


def _reach(sim: PandaSim, target: np.ndarray) -> float:
    """How far from `target` the emulator's IK leaves the TCP, starting from home (m)."""
    c, m, d = sim.controller, sim.model, sim.data
    c.reset(np.array(sim.config.scene.spec.arm.home_joints_rad))
    for _ in range(REACH_IK_STEPS):
        c.servo(target, REACH_IK_DT_S)
    reached = c.commanded_tcp()
    c.reset(d.qpos[:7])
    mujoco.mj_kinematics(m, d)
    return float(np.linalg.norm(reached - target))


def _in_front_image(sim: PandaSim, point: np.ndarray) -> bool:
    """Whether the fixed camera's image holds `point` (a pinhole of the built camera)."""
    m, d = sim.model, sim.data
    cam = m.camera("front").id
    rel = d.cam_xmat[cam].reshape(3, 3).T @ (point - d.cam_xpos[cam])  # camera frame, looking along -z
    if rel[2] >= 0:
        return False
    h, w = sim.config.scene.layout().front_size
    f = 0.5 * h / np.tan(np.deg2rad(m.cam_fovy[cam]) / 2)
    u, v = w / 2 + f * rel[0] / -rel[2], h / 2 - f * rel[1] / -rel[2]
    return bool(0 <= u < w and 0 <= v < h)


def _wrist_sees_table(sim: PandaSim) -> float:
    """Depth along the wrist camera's axis to the table at home (m); inf when it sees something
    else first (the arm's own links in its way) or nothing."""
    m, d = sim.model, sim.data
    cam = m.camera("wrist").id
    axis = -d.cam_xmat[cam].reshape(3, 3)[:, 2]
    geom = np.zeros(1, dtype=np.int32)
    depth = mujoco.mj_ray(m, d, d.cam_xpos[cam], axis, None, 1, -1, geom)
    return float(depth) if depth >= 0 and geom[0] == m.geom("table").id else float("inf")


def _target_box_reach(sim: PandaSim, limits, shown) -> list[CellMeasurement]:
    """How near the IK from home comes to each corner of the controller's target box."""
    lo, hi = limits.target_min_m, limits.target_max_m
    corners = [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    rows = []
    for corner in corners:
        miss = _reach(sim, corner)
        rows.append(
            CellMeasurement(
                f"reach target box corner {shown(corner)}",
                f"<= {TARGET_BOX_REACH_TOLERANCE_M * 1e3:.1f} mm",
                f"{miss * 1e3:.2f} mm",
                miss <= TARGET_BOX_REACH_TOLERANCE_M,
            )
        )
    return rows


def check_cell(cell: CellProfile, target_box: bool = False) -> list[CellMeasurement]:
    sim = PandaSim(GripperProfile.load(BASE_GRIPPER), SimConfig(render=False, scene=SceneConfig(cell=cell)))
    spec, m, d = sim.config.scene.spec, sim.model, sim.data
    tol = CELL_CHECK_TOLERANCE_M
    out = []
    mujoco.mj_resetData(m, d)
    d.qpos[:7] = spec.arm.home_joints_rad
    mujoco.mj_forward(m, d)
    home = d.site_xpos[sim.cell.tcp_site].copy()
    stated = np.zeros(9)
    mujoco.mju_quat2Mat(stated, np.array(spec.arm.home_tool_quat_wxyz))
    built = d.site_xmat[sim.cell.flange_site].reshape(3, 3)
    turn = float(np.arccos(np.clip((np.trace(stated.reshape(3, 3).T @ built) - 1) / 2, -1.0, 1.0)))
    error = float(np.linalg.norm(home - spec.arm.home_tcp_m))
    shown = lambda v: "[" + ", ".join(f"{x:.4f}" for x in v) + "]"  # noqa: E731
    out.append(CellMeasurement("arm.home_tcp_m (G0)", shown(spec.arm.home_tcp_m), shown(home), error <= tol))
    angle_tol = CELL_CHECK_ANGLE_TOLERANCE_RAD
    out.append(
        CellMeasurement(
            "arm.home_tool_quat_wxyz (turn from it)",
            f"<= {angle_tol} rad",
            f"{turn:.5f} rad",
            turn <= angle_tol,
        )
    )
    q, limited, ranges = np.array(spec.arm.home_joints_rad), m.jnt_limited[:7], m.jnt_range[:7]
    outside = [i + 1 for i in range(len(q)) if limited[i] and not ranges[i, 0] <= q[i] <= ranges[i, 1]]
    out.append(
        CellMeasurement(
            "arm.home_joints_rad inside the model's joint ranges",
            "every limited joint",
            "all inside" if not outside else f"outside: joints {outside}",
            not outside,
        )
    )
    (x0, y0), (x1, y1) = spec.objects.region_min_xy_m, spec.objects.region_max_xy_m
    corners = [np.array([x, y, GRASP_TCP_Z_M]) for x in (x0, x1) for y in (y0, y1)]
    over_bin = np.array([*spec.bin.center_xy_m, CARRY_TCP_Z_M])
    for name, target in [*(("object region corner", c) for c in corners), ("over the bin", over_bin)]:
        miss = _reach(sim, target)
        out.append(
            CellMeasurement(
                f"reach {name} {shown(target)}", f"<= {tol * 1e3:.1f} mm", f"{miss * 1e3:.2f} mm", miss <= tol
            )
        )
        seen = _in_front_image(sim, np.array([target[0], target[1], 0.0]))
        out.append(
            CellMeasurement(
                f"front camera sees {name} {shown(target[:2])}", "in the image", "yes" if seen else "no", seen
            )
        )
    if target_box:
        out += _target_box_reach(sim, spec.arm.limits, shown)
    depth = _wrist_sees_table(sim)
    out.append(
        CellMeasurement(
            "wrist camera sees the table at home",
            f"<= {WRIST_VIEW_MAX_DEPTH_M} m",
            f"{depth:.3f} m",
            depth <= WRIST_VIEW_MAX_DEPTH_M,
        )
    )
    gains = [
        float(m.actuator_gainprm[m.actuator(f"actuator{i}").id, 0])
        for i in range(1, len(spec.arm.servo.kp) + 1)
    ]
    out.append(
        CellMeasurement(
            "arm.servo.kp (built)", str(list(spec.arm.servo.kp)), str(gains), gains == list(spec.arm.servo.kp)
        )
    )
    table = m.geom("table").id
    top = float(m.geom_pos[table][2] + m.geom_size[table][2])
    out.append(CellMeasurement("table top z (built)", "0.0000", f"{top:.4f}", abs(top) <= tol))
    sim.close()
    return out
