"""`gadp sim check --object`: an object profile in a cell, as `--cell` checks a cell. The object
builds (its meshes where the profile says, `scene.check_object_extent`); it comes to rest where it
is put at the corners and the centre of the cell's object region; its footprint fits the bin at any
yaw; and which shipped grippers' jaws open wide enough to take it at every yaw the cell places it
at (a gripper whose jaw cannot is left out of that object's evaluation, with this reason)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from gadp_stack import object_profile as objects
from gadp_stack.cell_profile import spec_of as cell_spec_of
from gadp_stack.core import CellProfile, GripperProfile, ObjectProfile
from gadp_stack.object_profile import spec_of
from gadp_stack.paths import BASE_GRIPPER, GRIPPER_DIR, object_profile_path
from gadp_stack.sim.cell_check import CellMeasurement
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.geometry import exact_lowest_z
from gadp_stack.sim.scene import SceneConfig, add_profile_geoms

# An object put down has come to rest within this of the table (m) ...
REST_HEIGHT_TOLERANCE_M = 0.002
# ... moving slower than this (m/s) ...
REST_SPEED_M_S = 0.01
# ... this near where it was put (m): a ball that rolls away is not where the camera saw it.
REST_DRIFT_M = 0.01


# The band of the object a jaw closes on (m, across the jaw's travel): the pads' width, 2 cm on the
# shipped grippers (G0's `finger.pad_width_m`), centred on the object.
JAW_BAND_HALF_WIDTH_M = 0.01
# Yaws tried across the cell's range, and the spacing of the points that fill each primitive (and
# cover each mesh's surface) (m): the section's width is read from them.
JAW_YAW_SAMPLES = 31
GRID_SPACING_M = 0.0025


def _grid(half: np.ndarray) -> np.ndarray:
    """Points filling the box `[-half, half]`, `GRID_SPACING_M` apart or closer, corners included."""
    axes = [np.linspace(-h, h, int(np.ceil(2 * h / GRID_SPACING_M)) + 1) for h in half]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def _mesh_surface_points(obj: ObjectProfile, folder: Path) -> dict[int, np.ndarray]:
    """Per mesh geom (by index), points covering its built surface, `GRID_SPACING_M` apart or
    closer, in the body frame: the object alone is compiled for them."""
    mj = mujoco.MjSpec()
    add_profile_geoms(mj, mj.worldbody.add_body(name="object"), obj, folder)
    m = mj.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    out = {}
    for i, geom in enumerate(spec_of(obj).geoms):
        if not isinstance(geom, objects.Mesh):
            continue
        g = i if m.ngeom > 1 else 0
        mesh = m.geom_dataid[g]
        verts = m.mesh_vert[m.mesh_vertadr[mesh] : m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
        verts = verts @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
        faces = m.mesh_face[m.mesh_faceadr[mesh] : m.mesh_faceadr[mesh] + m.mesh_facenum[mesh]]
        points = [verts]
        for a, b, c in verts[faces]:
            n = int(np.ceil(max(np.linalg.norm(b - a), np.linalg.norm(c - a)) / GRID_SPACING_M))
            u, v = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
            inside = u + v <= 1.0
            points.append(a + u[inside, None] * (b - a) + v[inside, None] * (c - a))
        out[i] = np.concatenate(points)
    return out


def _geom_points(geom) -> np.ndarray:
    """Points filling one primitive geom of an object profile, in the body frame."""
    if isinstance(geom, objects.Box):
        turn = np.zeros(9)
        mujoco.mju_quat2Mat(turn, np.array(geom.quat_wxyz))
        return _grid(np.array(geom.half_size_m)) @ turn.reshape(3, 3).T + geom.pos_m
    if isinstance(geom, objects.Sphere):
        cube = _grid(np.full(3, geom.radius_m))
        return cube[np.linalg.norm(cube, axis=1) <= geom.radius_m] + geom.pos_m
    if isinstance(geom, objects.Cylinder):
        r = geom.radius_m
        block = _grid(np.array([r, r, geom.half_height_m]))
        return block[np.hypot(block[:, 0], block[:, 1]) <= r] + geom.pos_m
    a, b, r = np.array(geom.from_m), np.array(geom.to_m), geom.radius_m  # a capsule
    cube = _grid(np.full(3, r))
    ball = cube[np.linalg.norm(cube, axis=1) <= r]
    steps = int(np.ceil(np.linalg.norm(b - a) / GRID_SPACING_M)) + 1
    along = a + np.linspace(0.0, 1.0, steps)[:, None] * (b - a)
    return (along[:, None, :] + ball[None]).reshape(-1, 3)


def widest_section_m(obj: ObjectProfile, folder: Path, yaw_range_rad: float) -> float:
    """The widest the object lies across the jaw at any yaw the cell places it at. The jaw closes
    along world y over a band as wide as its pads, centred on the object: the width is that
    section's, so a long object turned is as wide as its slice (a bottle lying across the jaw), a
    round one as wide as it is. Mesh files resolve against `folder`, the object file's."""
    spec = spec_of(obj)
    meshes = _mesh_surface_points(obj, folder) if any(isinstance(g, objects.Mesh) for g in spec.geoms) else {}
    points = np.concatenate([meshes[i] if i in meshes else _geom_points(g) for i, g in enumerate(spec.geoms)])
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    widest = 0.0
    for yaw in spec.placement_yaw_rad + np.linspace(-yaw_range_rad, yaw_range_rad, JAW_YAW_SAMPLES):
        c, s = np.cos(yaw), np.sin(yaw)
        x = (points[:, 0] - centre[0]) * c - (points[:, 1] - centre[1]) * s  # along the jaw's travel
        y = (points[:, 0] - centre[0]) * s + (points[:, 1] - centre[1]) * c  # across: the jaw axis
        band = y[np.abs(x) <= JAW_BAND_HALF_WIDTH_M]
        if band.size:
            widest = max(widest, float(band.max() - band.min()))
    return widest


def _fits_bin(obj: ObjectProfile, cell: CellProfile) -> CellMeasurement:
    lo, hi = (np.array(c) for c in obj.extent_m())
    diagonal = float(np.hypot(hi[0] - lo[0], hi[1] - lo[1]))
    inside = 2 * cell_spec_of(cell).bin.inner_half_m
    return CellMeasurement(
        "footprint fits the bin at any yaw (its diagonal)",
        f"<= {inside * 1e3:.0f} mm (inside width)",
        f"{diagonal * 1e3:.1f} mm",
        diagonal <= inside,
    )


def _rests(sim: PandaSim, xy: tuple[float, float]) -> CellMeasurement:
    sim.reset(0, object_xy=xy)
    pos, _ = sim.object_pose()
    height = exact_lowest_z(sim.model, sim.data, sim.cell.object_geom_ids) - sim.table_top_z
    speed, drift = sim.object_speed(), float(np.hypot(pos[0] - xy[0], pos[1] - xy[1]))
    ok = abs(height) <= REST_HEIGHT_TOLERANCE_M and speed <= REST_SPEED_M_S and drift <= REST_DRIFT_M
    return CellMeasurement(
        f"rests where put at [{xy[0]:.3f}, {xy[1]:.3f}]",
        f"on the table, < {REST_SPEED_M_S} m/s, <= {REST_DRIFT_M * 1e3:.0f} mm away",
        f"{height * 1e3:+.1f} mm, {speed:.3f} m/s, {drift * 1e3:.1f} mm",
        ok,
    )


@dataclass(frozen=True)
class JawFit:
    """Whether one gripper's jaw can take the object at the cell's yaws: it opens wider than the
    object's widest section across it and closes narrower (a jaw that cannot open around the object,
    or whose fingers stop short of it, never grips it). No margin is asked beyond the section: a
    60 mm jaw took the block (58.1 mm at the worst yaw) 16 times in 20 (results section 04)."""

    gripper: str
    fits: bool
    section_mm: float  # the widest section across the jaw at the cell's yaws
    opens_mm: float
    closes_mm: float

    @property
    def reason(self) -> str:
        """Why the jaw cannot take it (empty when it can)."""
        if self.opens_mm <= self.section_mm:
            return (
                f"the jaw opens {self.opens_mm:g} mm; the object is {self.section_mm:g} mm across it at the "
                "cell's worst yaw"
            )
        if self.closes_mm >= self.section_mm:
            return (
                f"the jaw closes to {self.closes_mm:g} mm; the object is at most {self.section_mm:g} mm "
                "across it at the cell's yaws"
            )
        return ""


@dataclass(frozen=True)
class ObjectCheck:
    """The object's checks in a cell (all must pass) and the grippers whose jaws take it."""

    object: str
    cell: str
    checks: list[CellMeasurement]
    jaws: list[JawFit]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)


def jaw_fit(obj: ObjectProfile, folder: Path, gripper: GripperProfile, cell: CellProfile) -> JawFit:
    """Whether `gripper`'s jaw can take the object (its file in `folder`) at `cell`'s yaws."""
    section = widest_section_m(obj, folder, cell_spec_of(cell).objects.yaw_range_rad)
    opens, closes = gripper.max_width_m, gripper.min_width_m
    mm = lambda v: round(1e3 * v, 1)  # noqa: E731
    return JawFit(gripper.name, closes < section < opens, mm(section), mm(opens), mm(closes))


def jaw_fits(obj: ObjectProfile, folder: Path, cell: CellProfile) -> list[JawFit]:
    """`jaw_fit` for every shipped gripper."""
    shipped = sorted(GRIPPER_DIR.glob("G*.yaml"))
    return [jaw_fit(obj, folder, GripperProfile.load(p), cell) for p in shipped]


def check_object(obj: ObjectProfile, given: str, cell: CellProfile) -> ObjectCheck:
    """Every check of the object in `cell`, G0 mounted; a build the emulator refuses is one failed
    check naming why."""
    jaws = jaw_fits(obj, object_profile_path(given).parent, cell)
    try:
        scene = SceneConfig(given, cell=cell)
        sim = PandaSim(GripperProfile.load(BASE_GRIPPER), SimConfig(render=False, scene=scene))
    except ValueError as e:
        return ObjectCheck(
            obj.name, cell.name, [CellMeasurement("builds", "as its profile says", str(e), False)], jaws
        )
    checks = [CellMeasurement("builds", "as its profile says", "yes", True)]
    (x0, y0), (x1, y1) = scene.layout().object_region
    for xy in ((x0, y0), (x0, y1), (x1, y0), (x1, y1), ((x0 + x1) / 2, (y0 + y1) / 2)):
        checks.append(_rests(sim, xy))
    sim.close()
    checks.append(_fits_bin(obj, cell))
    taken = [j.gripper for j in jaws if j.fits]
    checks.append(
        CellMeasurement(
            "a shipped gripper's jaw takes it",
            "at least one (5 mm a side at the worst yaw)",
            ", ".join(taken) or "none",
            bool(taken),
        )
    )
    return ObjectCheck(obj.name, cell.name, checks, jaws)
