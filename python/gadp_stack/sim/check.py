"""`gadp sim check`: build a gripper from its profile, measure it in the compiled model, and
compare with the profile. This is how a user calibrates a new gripper."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gadp_stack.core import GripperProfile
from gadp_stack.sim.env import PandaSim, SimConfig
from gadp_stack.sim.grippers import lowest_point_z


@dataclass(frozen=True)
class Measurement:
    """One measured quantity beside the profile's value (metres)."""

    quantity: str
    profile_m: float
    measured_m: float

    @property
    def error_m(self) -> float:
        return self.measured_m - self.profile_m


def measure(profile: GripperProfile) -> list[Measurement]:
    """TCP length (flange to the midpoint of the pad centres, along the tool axis), jaw opening
    (between the pads' inner faces, fully open) and fingertip clearance (TCP to the lowest finger
    point), with the arm at home and the gripper open and settled."""
    sim = PandaSim(profile, SimConfig(render=False))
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
