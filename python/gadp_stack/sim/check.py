"""`gadp sim check`: build a gripper from its profile, measure it in the compiled model, and
compare with the profile. This is how a user calibrates a new gripper."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from gadp_stack.core import GripperProfile
from gadp_stack.sim.env import ACTION_DIM, PandaSim, SimConfig
from gadp_stack.sim.grippers import lowest_point_z
from gadp_stack.sim.scene import SceneConfig

# The gripper is measured in free space: the object and the bin go to the table's far edges, out
# of reach of any finger the profile limits accept (10 cm thick fingertips on a 0.40 m TCP touch
# the default bin's wall at the home pose, and that contact would skew the measurement).
CALIBRATION_SCENE = SceneConfig(object_xy=(0.45, -0.55), bin_xy=(0.45, 0.55))
# Closing time for the closed-jaw measurement: two action periods, the jaw settles in one.
CLOSE_ACTIONS = 2


@dataclass(frozen=True)
class Measurement:
    """One measured quantity beside the profile's value (metres)."""

    quantity: str
    profile_m: float
    measured_m: float

    @property
    def error_m(self) -> float:
        return self.measured_m - self.profile_m


def calibration_sim(profile: GripperProfile) -> PandaSim:
    """The cell a gripper is measured in: no rendering, nothing within the fingers' reach."""
    return PandaSim(profile, SimConfig(render=False, scene=CALIBRATION_SCENE))


def measure(profile: GripperProfile) -> list[Measurement]:
    """TCP length (flange to the midpoint of the pad centres, along the tool axis), jaw opening
    (between the pads' inner faces, fully open) and fingertip clearance (TCP to the lowest finger
    point), with the arm at home and the gripper open and settled."""
    sim = calibration_sim(profile)
    m, d = sim.model, sim.data
    flange = d.site_xpos[sim.flange_site]
    axis = d.site_xmat[sim.flange_site].reshape(3, 3)[:, 2]
    pads = [g for side in sim.pads for g in side]
    tcp = np.mean([d.geom_xpos[g] for g in pads], axis=0)
    lowest = min(lowest_point_z(m, d, g) for g in sim.finger_geoms)
    return [
        Measurement("tcp_length_m", profile.tcp_length_m, float(np.dot(tcp - flange, axis))),
        Measurement("max_width_m", profile.max_width_m, sim.jaw_width()),
        Measurement("fingertip_below_tcp_m", profile.fingertip_below_tcp_m, float(tcp[2] - lowest)),
    ]


def measure_closed(profile: GripperProfile) -> Measurement:
    """Jaw opening (between the pads' inner faces) after closing on nothing, beside min_width_m."""
    sim = calibration_sim(profile)
    close = np.zeros(ACTION_DIM)
    close[7] = 1.0  # the close command; no motion
    for _ in range(CLOSE_ACTIONS):
        sim.step(close)
    return Measurement("min_width_m", profile.min_width_m, sim.jaw_width())


def tolerance_m(profile: GripperProfile) -> float:
    return float(json.loads(profile.to_json())["calibration"]["tolerance_m"])


def mismatches(profile: GripperProfile, measurements: list[Measurement]) -> list[Measurement]:
    """The measurements that differ from the profile by more than its calibration tolerance."""
    tolerance = tolerance_m(profile)
    return [m for m in measurements if abs(m.error_m) > tolerance]
