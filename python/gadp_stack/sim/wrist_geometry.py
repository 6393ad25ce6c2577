"""The wrist camera's geometry relative to the mounted jaw, as the jaw alignment reads it."""

from __future__ import annotations

import numpy as np

from gadp_stack.cell import WristCameraGeometry
from gadp_stack.sim.cells import GripperCell
from gadp_stack.sim.geometry import pad_centres


def jaw_direction_in_wrist_image(cell: GripperCell) -> float:
    """The angle of the jaw's closing axis (pad to pad) in the wrist camera's x-y plane (rad,
    mod pi). The camera is fixed to the hand, so this is a constant of the mount."""
    left, right = pad_centres(cell.data, cell.pads)
    axis = cell.data.cam_xmat[cell.cameras["wrist"].cam_id].reshape(3, 3).T @ (right - left)
    return float(np.arctan2(axis[1], axis[0]))


def fingertip_depth_in_wrist_camera(cell: GripperCell) -> float:
    """How far along the wrist camera's optical axis the fingertips lie as the profile says
    (the TCP's depth plus `fingertip_below_tcp_m`; m): a constant of the mount while the tool
    points down, as the camera looks along the tool."""
    d, cam_id = cell.data, cell.cameras["wrist"].cam_id
    rot = d.cam_xmat[cam_id].reshape(3, 3)
    tcp = (d.site_xpos[cell.tcp_site] - d.cam_xpos[cam_id]) @ rot
    return float(-tcp[2] + cell.gripper.profile.fingertip_below_tcp_m)  # the camera looks along its -z


def wrist_camera_geometry(cell: GripperCell) -> WristCameraGeometry:
    return WristCameraGeometry(
        jaw_direction_rad=jaw_direction_in_wrist_image(cell),
        fingertip_depth_m=fingertip_depth_in_wrist_camera(cell),
        fovy_deg=cell.cameras["wrist"].fovy,
    )
