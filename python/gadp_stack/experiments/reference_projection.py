"""A re-creation of the reference code's safety projection, for benchmarks and ablations only.

The reference (yaoxt3/GADP) corrects only the z displacement of each step, greedily: for each
time step it builds a new scalar CasADi problem ``min (dz' - dz)^2 s.t. z_prev + dz' >= floor``
and solves it with IPOPT, then moves on with the corrected height. The closed form of that
problem is ``dz' = max(dz, floor - z_prev)``; building and solving it with IPOPT per step is
what makes the reference cost milliseconds per call.
"""

from __future__ import annotations

import casadi
import numpy as np

_IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}


def reference_project_z(start_z: float, dz: np.ndarray, floor_z: float) -> np.ndarray:
    """Greedy per-step projection of the z displacements ``dz`` from ``start_z``, one IPOPT
    problem per step, as the reference does. ``floor_z`` is the lowest allowed TCP height."""
    corrected = np.empty_like(np.asarray(dz, dtype=float))
    z = float(start_z)
    for t, step in enumerate(np.asarray(dz, dtype=float)):
        x = casadi.SX.sym("dz")
        solver = casadi.nlpsol(
            "projection", "ipopt", {"x": x, "f": (x - step) ** 2, "g": z + x}, _IPOPT_OPTIONS
        )
        solution = solver(x0=step, lbg=floor_z, ubg=casadi.inf)
        corrected[t] = float(solution["x"])
        z += corrected[t]
    return corrected
