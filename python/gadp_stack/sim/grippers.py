"""Grippers built from their YAML profiles with MjSpec, one builder per profile `kind` in `BUILDERS`:

* `fin_ray` and `printed_fingertips`: the Franka hand (Menagerie mesh) with its fingers rebuilt
  as boxes from the profile: a beam from the finger joint down to a contact pad whose centre lies
  at `tcp_length_m` below the flange and whose lower edge is the fingertip. Each finger travels
  `min(0.04, max_width_m / 2)` (the hand's 4 cm stroke, or less when narrow pads meet before it
  is used up), so the jaw opens to `max_width_m` and closes to `max(0, max_width_m - 0.08)` (offset
  printed fingertips). Joint position 0 is the closed jaw, so the model's rest pose (`qpos0`, what
  `mj_resetData` restores) is always a valid one. Fin-ray pads get soft contact parameters.
* `robotiq_2f85`: Menagerie's 2F-85 on a cylindrical adapter whose length makes the TCP (the
  midpoint of its pads) `tcp_length_m` from the flange.

A new profile file makes a new gripper without code; `gadp sim check` measures the result.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from gadp_stack.core import GripperProfile
from gadp_stack.sim.assets import franka_hand_xml, robotiq_2f85_xml

# Franka hand geometry (Menagerie hand.xml): flange to finger joint, and finger stroke.
FRANKA_FINGER_JOINT_Z_M = 0.0584
FRANKA_STROKE_M = 0.04
# The hand housing (collision mesh `hand_c`) reaches this far below the finger joint: a pad must
# hang below it, or it would sit inside the hand.
FRANKA_HOUSING_BELOW_JOINT_M = 0.0076
# Finger actuator: a position servo on the finger tendon, force-limited so grasps can slip.
FRANKA_FINGER_KP_N_PER_M = 2000.0
FRANKA_FINGER_KV = 100.0
# Continuous grip force of the Franka hand is 70 N; we squeeze with 40 N on the tendon, a margin
# below it (each pad presses 9-10 N on the block: `sim.check.measure_squeeze`).
FRANKA_TENDON_FORCE_LIMIT_N = 40.0
FRANKA_CLOSE_OVERTRAVEL_M = 0.01
# Closed-end stop of offset fingertips (max_width_m > 0.08, whose pads never meet): a limit on the
# finger tendon as stiff as the finger coupling (the equality). The joints' default soft limits
# let the closing squeeze push them ~1.5 mm per finger past the stop, closing ~3 mm below
# max_width_m - 0.08. Its upper end lies out of reach: the joints' own limits hold the open jaw.
FRANKA_CLOSED_STOP_SOLREF = [0.004, 1.0]
FRANKA_CLOSED_STOP_SOLIMP = [0.95, 0.99, 0.001, 0.5, 2.0]
# 2F-85: stock actuator maps ctrl 0..255 to the tendon; its force limit sets the squeeze. The
# 2F-85 grips with 20 to 235 N (Robotiq datasheet); we squeeze near its least, the nearest it
# comes to the Franka fingers (`sim.check.measure_squeeze` on the block: 27 N per pad, theirs
# 9-10 N). A limit of 10 squeezed 87 N per pad, and the banana's round section slid out between
# the pads in transit (no G5 banana grasp held in the evaluations).
ROBOTIQ_CTRL_OPEN = 0.0
ROBOTIQ_CTRL_CLOSED = 255.0
ROBOTIQ_GRIP_FORCE_MIN_N = 20.0
ROBOTIQ_FORCE_LIMIT = 2.7
# 2F-85 TCP (midpoint of the pad centres, fully open) from its mount, measured in the compiled
# Menagerie model with `gadp sim check` (its `pinch` site lies 14 mm lower).
ROBOTIQ_TCP_FROM_MOUNT_M = 0.14173
ADAPTER_RADIUS_M = 0.035
PLA_DENSITY = 1240.0

PRINTED_CONTACT = {
    "solref": [0.004, 1.0],
    "solimp": [0.95, 0.99, 0.001, 0.5, 2.0],
    "friction": [0.9, 0.02, 0.001],
}
FIN_RAY_CONTACT = {
    "solref": [0.012, 1.0],
    "solimp": [0.9, 0.97, 0.002, 0.5, 2.0],
    "friction": [1.1, 0.02, 0.001],
}
PRINTED_RGBA = [0.3, 0.3, 0.32, 1.0]
FIN_RAY_RGBA = [0.95, 0.45, 0.1, 1.0]


# Largest error of the fingertips' reach below the TCP the emulator models (a pad a centimetre
# longer or shorter than measured; the shortest shipped pad, G1-G4's, is 1.7 cm).
FINGERTIP_REACH_ERROR_MAX_M = 0.01


class GripperBuildError(ValueError):
    """A valid profile that this simulator cannot build; names the profile, the field and its value.
    Pickles with its fields (a worker process's refusal reaches the user as itself)."""

    def __init__(self, profile: str, field: str, value: float | str, reason: str) -> None:
        self.profile, self.field, self.value, self.reason = profile, field, value, reason
        super().__init__(f"{profile}: field `{field}` = {value}: {reason}")

    def __reduce__(self):
        return type(self), (self.profile, self.field, self.value, self.reason)


@dataclass
class GripperBuild:
    """A gripper spec ready to attach at the flange, with what the simulator needs to drive it."""

    profile: GripperProfile
    spec: mujoco.MjSpec
    mount_offset_m: float
    actuator: str
    ctrl_open: float
    ctrl_close: float
    finger_bodies: tuple[str, ...]
    left_pads: tuple[str, ...]
    right_pads: tuple[str, ...]
    # Where the finger joints stand when the jaw is open: at their upper limit (Franka hand
    # slides) or at 0 (the 2F-85's linkage rests open).
    open_at_joint_upper: bool


def build_gripper(profile: GripperProfile, fingertip_reach_error_m: float = 0.0) -> GripperBuild:
    """The hand a profile describes. With `fingertip_reach_error_m` its fingertips truly reach that
    much lower below the TCP than the profile says (the pads longer, or shorter, at the tip end), a
    calibration error: the build keeps the nominal profile, which the arm and the projection use."""
    builder = BUILDERS.get(profile.kind)
    if builder is None:
        raise GripperBuildError(
            profile.name, "kind", profile.kind, f"this simulator builds the kinds {sorted(BUILDERS)}"
        )
    if not abs(fingertip_reach_error_m) <= FINGERTIP_REACH_ERROR_MAX_M:
        raise GripperBuildError(
            profile.name,
            "fingertip_reach_error_m",
            fingertip_reach_error_m,
            f"expected within +-{FINGERTIP_REACH_ERROR_MAX_M} m",
        )
    return builder(profile, fingertip_reach_error_m)


def _fin_ray(profile: GripperProfile, reach_error_m: float) -> GripperBuild:
    return _franka_fingers(profile, FIN_RAY_CONTACT, FIN_RAY_RGBA, reach_error_m)


def _printed_fingertips(profile: GripperProfile, reach_error_m: float) -> GripperBuild:
    return _franka_fingers(profile, PRINTED_CONTACT, PRINTED_RGBA, reach_error_m)


def _franka_finger_lengths(
    profile: GripperProfile, finger: dict, reach_error_m: float
) -> tuple[float, float]:
    """The fingertip end's distance down the finger and the pad's length, with the reach error;
    refused when the pad vanishes or would sit inside the hand's housing."""
    # A reach error moves the fingertip end and with it the pad's lower edge; the pad's top stays.
    tip_z = finger["length_m"] + reach_error_m  # fingertip end, finger frame (z down the finger)
    pad_len = finger["pad_length_m"] + reach_error_m
    if pad_len <= 0.0:
        raise GripperBuildError(
            profile.name,
            "fingertip_reach_error_m",
            reach_error_m,
            f"shortens the {finger['pad_length_m']} m pad to nothing",
        )
    if tip_z - pad_len < FRANKA_HOUSING_BELOW_JOINT_M:
        # The pad hangs from a beam that must clear the housing first (a zero-length beam would
        # also be a box MuJoCo refuses).
        raise GripperBuildError(
            profile.name,
            "finger.length_m",
            finger["length_m"],
            f"must be at least finger.pad_length_m + {FRANKA_HOUSING_BELOW_JOINT_M} m = "
            f"{finger['pad_length_m'] + FRANKA_HOUSING_BELOW_JOINT_M:.4f} m: a shorter finger puts "
            "its pad inside the Franka hand's housing",
        )
    return tip_z, pad_len


def _franka_fingers(
    profile: GripperProfile, contact: dict, rgba: list[float], reach_error_m: float
) -> GripperBuild:
    finger = json.loads(profile.to_json())["finger"]
    tip_z, pad_len = _franka_finger_lengths(profile, finger, reach_error_m)
    thick = finger["thickness_m"]
    half_w = finger["pad_width_m"] / 2.0
    beam_len = tip_z - pad_len
    # Travel of each finger: the hand's stroke, or less when the pads meet before it is used up
    # (narrow jaws). The joint is re-based so that 0 is the closed jaw and the rest pose (qpos0,
    # what mj_resetData restores) lies in the joint range. With the stock 0..0.04 coordinate, a
    # narrow jaw's rest pose sat below the joint range with the pads overlapping by 0.08 -
    # max_width_m; when that exceeds a pad's thickness the pads start crossed, their contacts push
    # them further through each other instead of apart, and the jaw stays shut (0 mm).
    stroke = min(FRANKA_STROKE_M, profile.max_width_m / 2.0)
    closed_offset = profile.max_width_m / 2.0 - stroke  # inner pad face off the axis, jaw closed
    spec = mujoco.MjSpec.from_file(str(franka_hand_xml()))
    pads = {}
    for side in ("left", "right"):
        body = spec.body(f"{side}_finger")
        for geom in list(body.geoms):
            spec.delete(geom)
        body.explicitinertial = False
        y = closed_offset + thick / 2.0
        body.add_geom(
            name=f"{side}_beam",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half_w, thick / 2.0, beam_len / 2.0],
            pos=[0.0, y, beam_len / 2.0],
            rgba=rgba,
            density=PLA_DENSITY,
            **contact,
        )
        body.add_geom(
            name=f"{side}_pad",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half_w, thick / 2.0, pad_len / 2.0],
            pos=[0.0, y, tip_z - pad_len / 2.0],
            rgba=rgba,
            density=PLA_DENSITY,
            condim=4,
            **contact,
        )
        pads[side] = (f"{side}_pad",)
        joint = body.joints[0]
        joint.range = [0.0, stroke]
    actuator = _franka_drive(spec, stroke, closed_offset)
    return GripperBuild(
        profile=profile,
        spec=spec,
        mount_offset_m=0.0,
        actuator=actuator.name,
        ctrl_open=stroke,
        ctrl_close=-FRANKA_CLOSE_OVERTRAVEL_M,
        finger_bodies=("left_finger", "right_finger"),
        left_pads=pads["left"],
        right_pads=pads["right"],
        open_at_joint_upper=True,
    )


def _franka_drive(spec: mujoco.MjSpec, stroke: float, closed_offset: float) -> mujoco.MjsActuator:
    """Tunes the hand's actuator to the stroke; a narrow jaw's pads stop at the closed jaw."""
    if closed_offset > 0.0:
        tendon = spec.tendons[0]  # `split`: the mean of the two finger joints
        tendon.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        tendon.range = [0.0, 2.0 * stroke]
        tendon.solref_limit = FRANKA_CLOSED_STOP_SOLREF
        tendon.solimp_limit = FRANKA_CLOSED_STOP_SOLIMP
    actuator = spec.actuators[0]
    actuator.gainprm[0] = FRANKA_FINGER_KP_N_PER_M
    actuator.biasprm[0:3] = [0.0, -FRANKA_FINGER_KP_N_PER_M, -FRANKA_FINGER_KV]
    actuator.ctrlrange = [-FRANKA_CLOSE_OVERTRAVEL_M, stroke]
    actuator.forcerange = [-FRANKA_TENDON_FORCE_LIMIT_N, FRANKA_TENDON_FORCE_LIMIT_N]
    return actuator


def _robotiq(profile: GripperProfile, reach_error_m: float) -> GripperBuild:
    spec = mujoco.MjSpec.from_file(str(robotiq_2f85_xml()))
    # The fingertip half of each pad (pad_box1 in the Menagerie model, z along the finger towards
    # the tip, 18.75 mm long) grows at its tip end by the reach error (within +-10 mm it stays a box).
    for side in ("left", "right"):
        tip = spec.geom(f"{side}_pad1")
        tip.size = [tip.size[0], tip.size[1], tip.size[2] + reach_error_m / 2.0]
        tip.pos = [tip.pos[0], tip.pos[1], tip.pos[2] + reach_error_m / 2.0]
    actuator = spec.actuators[0]
    actuator.forcerange = [-ROBOTIQ_FORCE_LIMIT, ROBOTIQ_FORCE_LIMIT]
    offset = profile.tcp_length_m - ROBOTIQ_TCP_FROM_MOUNT_M
    if offset < 0:
        raise GripperBuildError(
            profile.name,
            "tcp_length_m",
            profile.tcp_length_m,
            f"shorter than the 2F-85 itself ({ROBOTIQ_TCP_FROM_MOUNT_M:.4f} m)",
        )
    fingers = tuple(
        f"{side}_{part}"
        for side in ("left", "right")
        for part in ("driver", "coupler", "spring_link", "follower", "pad")
    )
    return GripperBuild(
        profile=profile,
        spec=spec,
        mount_offset_m=offset,
        actuator=actuator.name,
        ctrl_open=ROBOTIQ_CTRL_OPEN,
        ctrl_close=ROBOTIQ_CTRL_CLOSED,
        finger_bodies=fingers,
        left_pads=("left_pad1", "left_pad2"),
        right_pads=("right_pad1", "right_pad2"),
        open_at_joint_upper=False,
    )


# Keyed by `GripperProfile.kind` (the core's `GripperKind` names): a new kind is a variant there, a
# builder and one line here.
BUILDERS: dict[str, Callable[[GripperProfile, float], GripperBuild]] = {
    "fin_ray": _fin_ray,
    "printed_fingertips": _printed_fingertips,
    "robotiq_2f85": _robotiq,
}


def lowest_point_z(model: mujoco.MjModel, data: mujoco.MjData, geom_id: int) -> float:
    """World z of the lowest point of a geom's oriented bounding box (exact for boxes,
    conservative for meshes)."""
    center_local = model.geom_aabb[geom_id, :3]
    half = model.geom_aabb[geom_id, 3:]
    rot = data.geom_xmat[geom_id].reshape(3, 3)
    center = data.geom_xpos[geom_id] + rot @ center_local
    return float(center[2] - np.abs(rot[2, :]) @ half)
