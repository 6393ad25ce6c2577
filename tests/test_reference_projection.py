"""The IPOPT re-creation of the reference projection agrees with the Rust greedy mode."""

import numpy as np
import pytest

from gadp_stack.core import Projector, SafetyConstraints
from gadp_stack.experiments.reference_projection import reference_project_z


def test_reference_reproduces_the_facts_example():
    # eps 0.01 above a floor at 0, start at 0.02, dz = [-0.02, -0.02] -> dz' = (-0.01, 0.0).
    out = reference_project_z(0.02, np.array([-0.02, -0.02]), floor_z=0.01)
    np.testing.assert_allclose(out, [-0.01, 0.0], atol=1e-6)


def test_reference_matches_the_rust_greedy_clamp(profiles):
    g = profiles["G0"]
    c = SafetyConstraints()
    floor = c.table_z + c.eps_safe + g.fingertip_below_tcp_m
    rng = np.random.default_rng(3)
    projector = Projector(g, c, mode="greedy")
    for _ in range(5):
        deltas = np.column_stack([np.zeros((4, 2)), rng.uniform(-0.04, 0.01, size=4)])
        start = np.array([0.0, 0.0, floor + 0.03])
        rust, _ = projector.project(start, deltas)
        ipopt = reference_project_z(start[2], deltas[:, 2], floor)
        # IPOPT's interior point stops within its tolerance of the bound.
        assert np.max(np.abs(rust[:, 2] - ipopt)) < 1e-4
        assert rust[:, 2] == pytest.approx(ipopt, abs=1e-4)
