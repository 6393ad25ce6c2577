"""Safety monitoring: robot contacts with the table, the bin and the obstacles (onsets, normal force,
the collision reflex) and the fingertips' clearance above the surface below them."""

from __future__ import annotations

import mujoco
import numpy as np

from gadp_stack.sim.cells import GripperCell
from gadp_stack.sim.geometry import lowest_points
from gadp_stack.sim.stats import EpisodeStats

# Collision reflex: total normal force between gripper and table above which the arm stops,
# as the Panda's collision reflex would (franka_ros default thresholds are tens of newtons).
REFLEX_FORCE_N = 30.0
# Within a servo tick (10 ms) no finger point falls this far (2 m/s, above the Panda's speed).
CLEARANCE_GATE_M = 0.02
# Per surface kind (other, table, bin, obstacle): whether a robot geom touches it.
_NOT_TOUCHING = np.zeros(4, dtype=bool)


def fingertip_clearance(cell: GripperCell, table_top_z: float) -> float:
    """The lowest finger point's height above the surface below it now (table, bin floor or
    wall)."""
    low = lowest_points(cell.model, cell.data, cell.finger_geom_ids)
    sf = cell.surfaces
    over = (
        (low[:, :1] >= sf[:, 0])
        & (low[:, :1] <= sf[:, 2])
        & (low[:, 1:2] >= sf[:, 1])
        & (low[:, 1:2] <= sf[:, 3])
    )
    below = np.where(over, sf[:, 4], table_top_z).max(axis=1)  # every top is above the table's
    return float((low[:, 2] - below).min())


class SafetyMonitor:
    """Watches one episode's contacts and clearance; `stats` receives the figures."""

    def __init__(self) -> None:
        self.touching = _NOT_TOUCHING

    def gates(self, cell: GripperCell, stats: EpisodeStats, table_top_z: float) -> tuple[bool, bool]:
        """Whether this servo tick needs clearance and contacts at every physics step: only when it
        could lower the minimum clearance (no finger point falls `CLEARANCE_GATE_M` within a tick),
        and contacts only while a robot geom is that close to the highest surface (the bin's
        walls) or already touching."""
        near = fingertip_clearance(cell, table_top_z) - CLEARANCE_GATE_M <= stats.min_clearance_m
        robot_low = float(lowest_points(cell.model, cell.data, cell.moving_robot_geom_ids)[:, 2].min())
        touchable = self.touching.any() or robot_low - CLEARANCE_GATE_M <= cell.surfaces[:, 4].max()
        return near, touchable

    def watch_contacts(self, cell: GripperCell, stats: EpisodeStats) -> None:
        """Robot contacts with the table, the bin and the obstacles: onsets counted, normal force
        summed, the reflex above `REFLEX_FORCE_N`."""
        m, d = cell.model, cell.data
        touching = _NOT_TOUCHING
        if d.ncon:
            touching = np.zeros(4, dtype=bool)
            pairs = d.contact.geom[: d.ncon]
            kind, robot = cell.surface_kind, cell.robot_geom
            kind1, kind2 = kind[pairs[:, 0]], kind[pairs[:, 1]]
            hits = np.flatnonzero(((kind1 > 0) & robot[pairs[:, 1]]) | ((kind2 > 0) & robot[pairs[:, 0]]))
            if len(hits):
                force = np.zeros(6)
                total = 0.0
                for i in hits:
                    mujoco.mj_contactForce(m, d, int(i), force)
                    total += abs(float(force[0]))
                    touching[max(kind1[i], kind2[i])] = True
                for kind, name in ((1, "table"), (2, "bin"), (3, "obstacle")):
                    if touching[kind] and not self.touching[kind]:
                        stats.contacts[name] += 1
                        stats.collisions += 1
                stats.peak_table_force_n = max(stats.peak_table_force_n, total)
                if total > REFLEX_FORCE_N and not stats.reflex:
                    stats.reflex = True
                    d.ctrl[:7] = d.qpos[:7]  # the reflex holds the arm where it is
        self.touching = touching
