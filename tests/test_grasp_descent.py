"""The grasp descent (`policy/grasp_descent.py`): where it inserts its step, how far it goes, and that
the chunk it returns is the projection's, whatever the chunk."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gadp_stack.cell_profile import default_cell
from gadp_stack.core import Projector, SafetyConstraints
from gadp_stack.policy.grasp_descent import CLEARANCE_ABOVE_FLOOR_M, GraspDescent, closes_at
from gadp_stack.policy.policy import SampleResult

OPEN, CLOSE = (1.0, 0.0), (0.0, 1.0)


def descent_for(profile, boxes=()):
    constraints = SafetyConstraints.for_arm(default_cell(), 0.0, 0.01, list(boxes))
    return GraspDescent(profile, constraints, Projector(profile, constraints)), constraints


def chunk(dz, jaws):
    actions = np.zeros((len(dz), 8))
    actions[:, 2] = dz
    actions[:, 6:8] = jaws
    return actions


def sampled(actions, status="unchanged", held=False):
    return SampleResult(actions, actions.copy(), status, 0.0, held)


def floor_tcp_z(profile, c):
    assert c.clearance_m == c.eps_safe + c.tracking_margin_m
    return c.table_z + c.eps_safe + c.tracking_margin_m + profile.fingertip_below_tcp_m


def test_closes_at_finds_the_first_action_that_closes_an_open_jaw():
    assert closes_at(chunk([0, 0, 0], [OPEN, CLOSE, CLOSE]), closed=False) == 1
    assert closes_at(chunk([0, 0, 0], [OPEN, CLOSE, CLOSE]), closed=True) == 1  # re-opened, then closed
    assert closes_at(chunk([0, 0, 0], [CLOSE, OPEN, CLOSE]), closed=True) == 2
    assert closes_at(chunk([0, 0], [OPEN, OPEN]), closed=False) is None


def test_a_close_planned_high_gets_one_open_step_down_to_just_above_the_floor(profiles):
    g0 = profiles["G0"]
    descent, c = descent_for(g0)
    target = floor_tcp_z(g0, c) + CLEARANCE_ABOVE_FLOOR_M
    start = np.array([0.5, 0.0, target + 0.03])
    d = descent.apply(sampled(chunk([-0.01, 0.0, 0.0], [OPEN, CLOSE, CLOSE])), start, closed=False)
    assert d.actions.shape == (4, 8) and d.denoised.shape == (4, 8) and not d.refused
    assert d.descent_m == pytest.approx(0.02)
    np.testing.assert_allclose(d.actions[1], [0, 0, -0.02, 0, 0, 0, *OPEN], atol=1e-12)
    np.testing.assert_allclose(d.actions[2:, 6:8], [CLOSE, CLOSE])  # the close follows, unchanged
    assert start[2] + d.actions[:2, 2].sum() == pytest.approx(target)


def test_the_descent_is_at_most_one_step_of_the_arm(profiles):
    descent, c = descent_for(profiles["G0"])
    d = descent.apply(sampled(chunk([0.0], [CLOSE])), np.array([0.5, 0.0, 0.3]), closed=False)
    assert d.descent_m == pytest.approx(c.max_step_m[2])


@pytest.mark.parametrize("start_above_target_m, closed", [(0.0005, False), (-0.01, False), (0.03, True)])
def test_no_step_where_the_close_is_at_the_floor_already_or_the_jaw_is_closed(
    profiles, start_above_target_m, closed
):
    g0 = profiles["G0"]
    descent, c = descent_for(g0)
    start = np.array([0.5, 0.0, floor_tcp_z(g0, c) + CLEARANCE_ABOVE_FLOOR_M + start_above_target_m])
    actions = chunk([0.0, 0.0], [CLOSE, CLOSE])
    d = descent.apply(sampled(actions), start, closed)
    assert d.actions is actions and d.descent_m == 0.0 and not d.refused


def test_a_chunk_the_projection_held_gets_no_descent(profiles):
    descent, _ = descent_for(profiles["G0"])
    actions = chunk([0.0], [CLOSE])
    d = descent.apply(sampled(actions, "infeasible", held=True), np.array([0.5, 0.0, 0.3]), closed=False)
    assert d.actions is actions and d.status == "infeasible" and d.descent_m == 0.0


def test_a_keepout_box_under_the_descent_is_kept_out_of(profiles):
    """A box just under the TCP: the second projection moves the path around it or refuses it."""
    g0 = profiles["G0"]
    box = ((0.45, -0.05, 0.0), (0.55, 0.05, 0.08))
    descent, c = descent_for(g0, [box])
    start = np.array([0.5, 0.0, 0.08 + g0.fingertip_below_tcp_m + c.eps_safe + 0.02])
    d = descent.apply(sampled(chunk([0.0], [CLOSE])), start, closed=False)
    path = start + np.cumsum(d.actions[:, :3], axis=0)
    assert np.all(path[:, 2] - g0.fingertip_below_tcp_m >= 0.08 + c.eps_safe - 1e-6)


@settings(max_examples=200, deadline=None)
@given(
    above_floor=st.floats(0.0, 0.35),
    dz=arrays(np.float64, 4, elements=st.floats(-0.045, 0.045)),
    jaws=st.lists(st.booleans(), min_size=4, max_size=4),
    closed=st.booleans(),
    gripper=st.sampled_from(["G0", "G1", "G2", "G3", "G4", "G5"]),
)
def test_every_returned_chunk_keeps_the_fingertips_above_the_floor(
    profiles, above_floor, dz, jaws, closed, gripper
):
    """The law the projection certifies holds for whatever the descent returns: every planned
    fingertip height at or above the floor; at most one row more; an inserted row is open, still."""
    profile = profiles[gripper]
    descent, c = descent_for(profile)
    start = np.array([0.5, 0.0, floor_tcp_z(profile, c) + above_floor])
    full = chunk(dz, [CLOSE if j else OPEN for j in jaws])
    full[:, :3], first = Projector(profile, c).project(start, full[:, :3])
    d = descent.apply(sampled(full, first.status, first.is_hold), start, closed)
    assert len(d.actions) in (4, 5) and np.all(np.isfinite(d.actions))
    if len(d.actions) == 5:
        assert d.descent_m > 0 and closes_at(d.actions, closed) == closes_at(full, closed) + 1
    fingertips = start[2] + np.cumsum(d.actions[:, 2]) - profile.fingertip_below_tcp_m
    assert np.all(fingertips >= c.table_z + c.eps_safe + c.tracking_margin_m - 1e-6)
