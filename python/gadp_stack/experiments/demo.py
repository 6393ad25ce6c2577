"""`gadp demo`: the gripper mapping and the safety projection on every shipped gripper.

The scene: a G0-trained policy, looking at the arm with G0's TCP 5 cm above the grasp height
(z = 0.02 m), plans four 1.25 cm steps down. Replayed on another gripper without the mapping,
that plan drives long fingers into the table; the projection corrects it, and the mapping
tells the policy where the real fingers are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rich.table import Table

from gadp_stack import terminal
from gadp_stack.core import PROJECTION_MODES, GripperMapping, GripperProfile, Projector, SafetyConstraints
from gadp_stack.paths import BASE_GRIPPER, GRIPPER_DIR

GRASP_Z_M = 0.02
BASE_TCP_START_Z_M = GRASP_Z_M + 0.05
DESCENT_CHUNK = np.array([[0.0, 0.0, -0.0125]] * 4)
CLOSING_NOTE = (
    "The projection keeps every fingertip >= eps_safe above the table; the joint optimum never costs "
    "more than the reference's greedy clamp, and the paper's literal eq. 7 over-corrects."
)


@dataclass(frozen=True)
class GripperResult:
    """The G0 descent plan replayed on one gripper (lengths in metres)."""

    gripper: str
    height_offset_m: float
    width_scale: float
    policy_sees_z_m: float
    lowest_fingertip_plan_m: float
    lowest_fingertip_projected_m: float
    status: str
    cost_by_mode: dict[str, float]


@dataclass(frozen=True)
class DemoReport:
    table_z_m: float
    eps_safe_m: float
    grippers: list[GripperResult]


def compute() -> DemoReport:
    base = GripperProfile.load(BASE_GRIPPER)
    constraints = SafetyConstraints()
    results = []
    for path in sorted(GRIPPER_DIR.glob("*.yaml")):
        profile = GripperProfile.load(path)
        mapping = GripperMapping(base, profile)
        # The arm reports G0's TCP frame; the mounted gripper's real TCP is at the mapped height.
        start = np.array([0.5, 0.0, mapping.map_height(BASE_TCP_START_Z_M)])

        def lowest_fingertip(deltas: np.ndarray, start=start, profile=profile) -> float:
            return float(start[2] + np.cumsum(deltas[:, 2]).min() - profile.fingertip_below_tcp_m)

        projected = {
            mode: Projector(profile, constraints, mode=mode).project(start, DESCENT_CHUNK)
            for mode in PROJECTION_MODES
        }
        corrected, joint = projected["joint"]
        results.append(
            GripperResult(
                gripper=profile.name,
                height_offset_m=float(mapping.height_offset_m),
                width_scale=float(mapping.width_scale),
                policy_sees_z_m=float(start[2]),
                lowest_fingertip_plan_m=lowest_fingertip(DESCENT_CHUNK),
                lowest_fingertip_projected_m=lowest_fingertip(corrected),
                status=joint.status,
                cost_by_mode={m: float(projected[m][1].cost) for m in PROJECTION_MODES},
            )
        )
    return DemoReport(float(constraints.table_z), float(constraints.eps_safe), results)


def tables(report: DemoReport) -> list[Table]:
    """The plan per gripper (lengths in mm), then what each projection mode's correction costs."""
    plan = terminal.table(
        f"A G0 descent plan on every gripper (table z = {1e3 * report.table_z_m:g} mm, "
        f"eps_safe = {1e3 * report.eps_safe_m:g} mm)",
        [
            "gripper",
            terminal.number("dh mm"),
            terminal.number("alpha"),
            terminal.number("seen z' mm"),
            terminal.number("lowest tip plan mm"),
            terminal.number("lowest tip projected mm"),
            "status",
        ],
    )
    costs = terminal.table(
        "Cost of the correction per projection mode",
        ["gripper", *(terminal.number(m) for m in PROJECTION_MODES)],
    )
    for r in report.grippers:
        plan.add_row(
            r.gripper,
            f"{1e3 * r.height_offset_m:+.1f}",
            f"{r.width_scale:.3f}",
            f"{1e3 * r.policy_sees_z_m:.1f}",
            f"{1e3 * r.lowest_fingertip_plan_m:+.1f}",
            f"{1e3 * r.lowest_fingertip_projected_m:+.1f}",
            r.status,
        )
        costs.add_row(r.gripper, *(f"{r.cost_by_mode[m]:.2e}" for m in PROJECTION_MODES))
    return [plan, costs]


def run(as_json: bool = False) -> None:
    report = compute()
    if as_json:
        terminal.print_json(report)
        return
    console = terminal.console()
    for t in tables(report):
        console.print(t)
    console.print(CLOSING_NOTE)
