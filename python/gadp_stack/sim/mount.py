"""The hand on the arm's flange: straight, or through the bracket a profile's `mount` describes
(clocked about the flange axis, tilted, moved off it), with the TCP site the arm controls and
the wrist camera."""

from __future__ import annotations

import mujoco

from gadp_stack.cell_profile import WristCamera
from gadp_stack.sim.grippers import ADAPTER_RADIUS_M, GripperBuild

# The plate a bent mount's bracket is drawn as (visual only: the hand's own geoms collide).
MOUNT_PLATE_HALF_THICKNESS_M = 0.004
MOUNT_PLATE_MASS_KG = 0.083  # that plate in aluminium (2700 kg/m3)


def mount_gripper(
    spec: mujoco.MjSpec,
    gripper: GripperBuild,
    wrist: WristCamera,
    tcp_length_error_m: float,
    compensated: bool,
) -> None:
    """The TCP site, the wrist camera and the hand (on an adapter where the profile needs one) on
    the arm's flange, through the profile's mount when the hand does not sit straight."""
    flange = spec.body("attachment")
    profile = gripper.profile
    # The hand frame: the flange's own, or a bracket turned and moved as the profile's mount says.
    hand_frame = flange
    if not profile.is_straight:
        pos, quat = profile.hand_in_flange()
        hand_frame = flange.add_body(name="adapter_mount", pos=list(pos), quat=list(quat))
        hand_frame.add_geom(
            name="adapter_mount_plate",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[ADAPTER_RADIUS_M, MOUNT_PLATE_HALF_THICKNESS_M, 0],
            rgba=[0.2, 0.2, 0.22, 1.0],
            mass=MOUNT_PLATE_MASS_KG,
            contype=0,
            conaffinity=0,
        )
        hand_frame.gravcomp = 1.0
    # The hand is built to the profile (the truth); the TCP the arm controls sits the calibration
    # error above the true one. With the mount compensated the arm controls the mounted TCP in
    # the hand's frame; without (the paper's mapping alone), the point the profile's length puts
    # on the flange axis, as if the hand sat straight.
    believed_tcp_m = profile.tcp_length_m - tcp_length_error_m
    controlled = hand_frame if compensated else flange
    controlled.add_site(name="tcp", pos=[0.0, 0.0, believed_tcp_m], size=[0.004, 0, 0], group=4)
    # The wrist camera rides on the hand's bracket (its view of the jaw is the same on any mount).
    hand_frame.add_camera(
        name="wrist", pos=list(wrist.position_m), quat=list(wrist.quat_wxyz), fovy=wrist.fovy_deg
    )
    if gripper.mount_offset_m > 0:
        adapter = hand_frame.add_body(name="adapter")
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
    elif hand_frame is flange:
        site = spec.site("attachment_site")
    else:
        site = hand_frame.add_site(name="hand_site")
    spec.attach(gripper.spec, prefix="gripper/", site=site)
    for body in spec.bodies:
        if body.name.startswith("gripper/"):
            body.gravcomp = 1.0
