"""`gadp demo`: the gripper mapping and the safety projection on every shipped gripper.

The scene: a G0-trained policy, looking at the arm with G0's TCP 5 cm above the grasp height
(z = 0.02 m), plans four 1.25 cm steps down. Replayed on another gripper without the mapping,
that plan drives long fingers into the table; the projection corrects it, and the mapping
tells the policy where the real fingers are.
"""

from __future__ import annotations

import numpy as np
from rich.console import Console
from rich.table import Table

from gadp_stack.core import PROJECTION_MODES, GripperMapping, GripperProfile, Projector, SafetyConstraints
from gadp_stack.paths import BASE_GRIPPER, GRIPPER_DIR

GRASP_Z_M = 0.02
BASE_TCP_START_Z_M = GRASP_Z_M + 0.05
DESCENT_CHUNK = np.array([[0.0, 0.0, -0.0125]] * 4)


def run() -> None:
    console = Console()
    base = GripperProfile.load(BASE_GRIPPER)
    constraints = SafetyConstraints()
    table = Table(
        title=f"A G0 descent plan on every gripper (table z = {constraints.table_z} m, "
        f"eps_safe = {constraints.eps_safe} m)"
    )
    for column in (
        "gripper",
        "dh m",
        "alpha",
        "policy sees z' m",
        "lowest fingertip, plan m",
        "lowest fingertip, projected m",
        "status",
        "cost joint",
        "cost greedy",
        "cost independent",
    ):
        table.add_column(column, justify="right")
    for path in sorted(GRIPPER_DIR.glob("*.yaml")):
        profile = GripperProfile.load(path)
        mapping = GripperMapping(base, profile)
        # The arm reports G0's TCP frame; the mounted gripper's real TCP is at the mapped height.
        start = np.array([0.5, 0.0, mapping.map_height(BASE_TCP_START_Z_M)])

        def lowest_fingertip(deltas: np.ndarray, start=start, profile=profile) -> float:
            return float(start[2] + np.cumsum(deltas[:, 2]).min() - profile.fingertip_below_tcp_m)

        results = {
            mode: Projector(profile, constraints, mode=mode).project(start, DESCENT_CHUNK)
            for mode in PROJECTION_MODES
        }
        corrected, joint = results["joint"]
        table.add_row(
            profile.name,
            f"{mapping.height_offset_m:+.3f}",
            f"{mapping.width_scale:.3f}",
            f"{start[2]:.4f}",
            f"{lowest_fingertip(DESCENT_CHUNK):+.4f}",
            f"{lowest_fingertip(corrected):+.4f}",
            joint.status,
            *(f"{results[m][1].cost:.2e}" for m in PROJECTION_MODES),
        )
    console.print(table)
    console.print(
        "The projection keeps every fingertip >= eps_safe above the table; the joint optimum never costs "
        "more than the reference's greedy clamp, and the paper's literal eq. 7 over-corrects."
    )
