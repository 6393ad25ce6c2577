"""Geometry read from the compiled model and its state: lowest points, surfaces, orientations."""

from __future__ import annotations

import mujoco
import numpy as np


def euler_xyz(rot: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (extrinsic x-y-z) of a rotation matrix."""
    pitch = np.arcsin(-np.clip(rot[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), pitch, np.arctan2(rot[1, 0], rot[0, 0])])


def lowest_points(m: mujoco.MjModel, d: mujoco.MjData, geoms: np.ndarray) -> np.ndarray:
    """`(k, 3)`: for each geom, the centre of its oriented bounding box with z lowered to its
    lowest point (exact for boxes, conservative for meshes); vectorised `lowest_point_z`."""
    rot = d.geom_xmat[geoms].reshape(-1, 3, 3)
    centre = d.geom_xpos[geoms] + np.einsum("kij,kj->ki", rot, m.geom_aabb[geoms, :3])
    centre[:, 2] -= np.einsum("kj,kj->k", np.abs(rot[:, 2, :]), m.geom_aabb[geoms, 3:])
    return centre


def lowest_z(m: mujoco.MjModel, d: mujoco.MjData, geoms: np.ndarray) -> float:
    """World z of the lowest point of `geoms`: a mesh's lowest vertex (its convex hull, which MuJoCo
    collides with, is as low), any other geom's oriented bounding box (exact for boxes, spheres and
    upright or lying cylinders and capsules)."""
    is_mesh = m.geom_type[geoms] == mujoco.mjtGeom.mjGEOM_MESH
    others = geoms[~is_mesh]
    low = float(lowest_points(m, d, others)[:, 2].min()) if len(others) else np.inf
    return min([low, *(mesh_lowest_z(m, d, g) for g in geoms[is_mesh])])


def exact_lowest_z(m: mujoco.MjModel, d: mujoco.MjData, geoms: np.ndarray) -> float:
    """World z of the lowest point of `geoms`, exact for every geom type an object profile builds
    (the bounding box of a turned sphere, cylinder or capsule lies below it)."""
    low = np.inf
    for g in geoms:
        rot, z, size = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g][2], m.geom_size[g]
        kind = m.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            low = min(low, mesh_lowest_z(m, d, g))
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            low = min(low, z - size[0])
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:  # the lower end of its axis, less the radius
            low = min(low, z - abs(rot[2, 2]) * size[1] - size[0])
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:  # the lower rim: the axis end, then the disk
            tilt = abs(rot[2, 2])
            low = min(low, z - tilt * size[1] - size[0] * np.sqrt(max(0.0, 1.0 - tilt**2)))
        else:  # a box: its corners are its bounding box's
            low = min(low, z - float(np.abs(rot[2]) @ size[:3]))
    return float(low)


def mesh_lowest_z(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> float:
    """World z of a mesh geom's lowest vertex."""
    start, count = m.mesh_vertadr[m.geom_dataid[g]], m.mesh_vertnum[m.geom_dataid[g]]
    rot = d.geom_xmat[g].reshape(3, 3)
    return float((m.mesh_vert[start : start + count] @ rot[2]).min() + d.geom_xpos[g][2])


def geom_points(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> np.ndarray:
    """`(k, 3)` world points whose convex hull holds geom `g`: a mesh's vertices (its convex hull is
    what MuJoCo collides with), any other geom's oriented bounding box corners (exact for boxes)."""
    rot = d.geom_xmat[g].reshape(3, 3)
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
        start, count = m.mesh_vertadr[m.geom_dataid[g]], m.mesh_vertnum[m.geom_dataid[g]]
        return m.mesh_vert[start : start + count] @ rot.T + d.geom_xpos[g]
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    return d.geom_xpos[g] + (m.geom_aabb[g, :3] + signs * m.geom_aabb[g, 3:]) @ rot.T


def horizontal_surfaces(m: mujoco.MjModel, bodies: list[int]) -> np.ndarray:
    """Rows `(x0, y0, x1, y1, top_z)` of the horizontal surfaces a finger can be above: the boxes
    of `bodies`, the bin's floor and walls and the obstacles (world frame, from the compiled
    boxes); the table top elsewhere."""
    rows = []
    for g in np.flatnonzero(np.isin(m.geom_bodyid, bodies)):
        centre = m.body_pos[m.geom_bodyid[g]] + m.geom_pos[g]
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


def pad_centres(d: mujoco.MjData, pads: tuple[list[int], list[int]]) -> tuple[np.ndarray, np.ndarray]:
    """The left and the right pad's centres (world frame)."""
    return tuple(np.mean([d.geom_xpos[g] for g in side], axis=0) for side in pads)


def jaw_width(m: mujoco.MjModel, d: mujoco.MjData, pads: tuple[list[int], list[int]]) -> float:
    """The opening between the pads' inner faces, along the pad-to-pad axis (m)."""
    left, right = pad_centres(d, pads)
    axis = (right - left) / max(np.linalg.norm(right - left), 1e-9)
    extent = sum(
        np.abs(d.geom_xmat[g].reshape(3, 3).T @ axis) @ m.geom_size[g] for g in (pads[0][0], pads[1][0])
    )
    return float(max(0.0, np.dot(right - left, axis) - extent))
