"""The safety projection through the Python API: shapes, dtypes, errors, safety, modes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gadp_stack.cell_profile import default_cell, spec_of
from gadp_stack.core import (
    ProjectionError,
    Projector,
    SafetyConstraints,
    project_chunk,
)

TABLE = SafetyConstraints()


def safe_height(profile, c=TABLE):
    return c.table_z + c.eps_safe + profile.fingertip_below_tcp_m


def test_facts_example_joint_beats_greedy(profiles):
    g0 = profiles["G0"]
    start = np.array([0.5, 0.0, safe_height(g0) + 0.01])
    deltas = np.array([[0.0, 0.0, -0.02], [0.0, 0.0, -0.02]])
    joint, rj = project_chunk(start, deltas, g0, TABLE)
    greedy, rg = project_chunk(start, deltas, g0, TABLE, mode="greedy")
    np.testing.assert_allclose(rj.correction[:, 2], [0.015, 0.015], atol=1e-12)
    np.testing.assert_allclose(rg.correction[:, 2], [0.01, 0.02], atol=1e-12)
    assert rj.cost == pytest.approx(4.5e-4) and rg.cost == pytest.approx(5e-4)
    assert (rj.status, rg.status) == ("solved", "solved")


def test_arrays_in_and_out_are_float64_t_by_3(profiles):
    out, result = project_chunk([0, 0, 0.1], [[0, 0, -0.05]] * 5, profiles["G1"], TABLE)
    for a in (out, result.correction):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (5, 3)
    assert isinstance(result.iterations, int) and result.iterations >= 1


@pytest.mark.parametrize(
    "start, deltas, match",
    [
        ([0, 0, np.nan], [[0, 0, 0]], r"start_tcp\[2\]"),
        ([0, 0, 0.2], [[0, np.inf, 0]], r"deltas\[0\]\[1\]"),
        ([0, 0, 0.2], [[0, 0]], r"shape \(N, 3\)"),
        ([0, 0, 0.2], [0, 0, 0], r"shape \(N, 3\)"),
        ([0, 0], [[0, 0, 0]], r"start_tcp.*shape \(3,\)"),
        ([0, 0, 0.2], np.zeros((0, 3)), "1 to 1024"),
    ],
)
def test_malformed_input_raises_projection_error(profiles, start, deltas, match):
    with pytest.raises(ProjectionError, match=match):
        project_chunk(start, deltas, profiles["G0"], TABLE)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"eps_safe": -1.0}, "eps_safe"),
        ({"workspace_min": (0, 0, 1), "workspace_max": (1, 1, 0.5)}, "workspace_max"),
        ({"max_step_m": 0.0}, "max_step_m"),
        ({"keepout_boxes": [((0, 0, 0), (0.1, 0.1, -0.1))]}, r"keepout_boxes\[0\]\.max"),
        ({"planes": [((0, 0, 0), 0.0)]}, r"planes\[0\]\.normal"),
        ({"tracking_margin_m": -1e-4}, "tracking_margin_m"),
        ({"tracking_margin_m": 0.05}, "tracking_margin_m"),
        ({"tracking_margin_m": float("nan")}, "tracking_margin_m"),
    ],
)
def test_invalid_constraints_raise_naming_the_field(kwargs, field):
    with pytest.raises(ProjectionError, match=field):
        SafetyConstraints(**kwargs)


def test_unknown_mode_and_solver_are_refused(profiles):
    with pytest.raises(ProjectionError, match="joint, greedy, independent"):
        Projector(profiles["G0"], TABLE, mode="fast")
    with pytest.raises(ProjectionError, match="auto, chain, clarabel"):
        Projector(profiles["G0"], TABLE, solver="ipopt")


def test_scalar_and_per_axis_step_bounds_and_json_round_trip():
    c = SafetyConstraints(max_step_m=0.02, keepout_boxes=[((0, 0, 0), (0.1, 0.1, 0.1))])
    assert c.max_step_m == (0.02, 0.02, 0.02)
    again = SafetyConstraints.from_json(c.to_json())
    assert again.to_json() == c.to_json()
    with pytest.raises(ProjectionError, match="eps_safe"):
        SafetyConstraints.from_json('{"eps_safe": 5.0}')
    with pytest.raises(ProjectionError, match="unknown field"):
        SafetyConstraints.from_json('{"table_height": 0.0}')


def test_infeasible_start_returns_the_hold_fallback(profiles):
    g = profiles["G0"]
    c = SafetyConstraints(max_step_m=0.005)
    start = np.array([0, 0, safe_height(g, c) - 0.05])
    out, result = project_chunk(start, [[0, 0, -0.01]] * 3, g, c)
    assert result.status == "infeasible" and result.is_hold
    np.testing.assert_array_equal(out, np.zeros((3, 3)))


def test_reused_projector_is_bit_identical_to_a_fresh_one(profiles):
    rng = np.random.default_rng(7)
    g = profiles["G5"]
    c = SafetyConstraints(workspace_min=(-0.3, -0.3, 0), workspace_max=(0.3, 0.3, 0.4), max_step_m=0.04)
    projector = Projector(g, c)
    for _ in range(20):
        deltas = rng.uniform(-0.04, 0.02, size=(8, 3))
        start = np.array([0.0, 0.0, 0.05])
        a, _ = projector.project(start, deltas)
        b, _ = project_chunk(start, deltas, g, c)
        assert a.tobytes() == b.tobytes()


chunks = arrays(np.float64, st.tuples(st.integers(1, 16), st.just(3)), elements=st.floats(-0.05, 0.03))


@settings(max_examples=200, deadline=None)
@given(
    chunks,
    st.floats(0.0, 0.3),
    st.sampled_from(["G0", "G1", "G4", "G5"]),
    st.sampled_from(["joint", "greedy", "independent"]),
)
def test_every_output_keeps_the_fingertips_above_the_table(profiles, deltas, height, name, mode):
    g = profiles[name]
    start = np.array([0.1, -0.1, safe_height(g) + height])
    out, result = Projector(g, TABLE, mode=mode).project(start, deltas)
    lowest = start[2] + np.cumsum(out[:, 2]) - g.fingertip_below_tcp_m
    assert np.all(lowest >= TABLE.table_z + TABLE.eps_safe - 1e-9)
    assert np.all(np.isfinite(out))
    if mode == "joint":
        _, greedy = Projector(g, TABLE, mode="greedy").project(start, deltas)
        assert result.cost <= greedy.cost + 1e-15


def test_the_arm_set_carries_the_arms_tracking_margin():
    cell = default_cell()
    c = SafetyConstraints.for_arm(cell, 0.0, 0.01, [])
    assert c.tracking_margin_m == spec_of(cell).arm.limits.tracking_margin_m > 0
    assert SafetyConstraints().tracking_margin_m == 0.0


@settings(max_examples=100, deadline=None)
@given(chunks, st.floats(0.0, 0.3), st.floats(0.0, 0.01), st.sampled_from(["G0", "G1", "G4", "G5"]))
def test_the_tracking_margin_lifts_the_fingertip_floor_by_itself(profiles, deltas, height, margin, name):
    """The projection keeps the commanded fingertips eps_safe plus the margin above the table."""
    g = profiles[name]
    c = SafetyConstraints(tracking_margin_m=margin)
    start = np.array([0.1, -0.1, safe_height(g) + margin + height])
    out, result = Projector(g, c).project(start, deltas)
    lowest = start[2] + np.cumsum(out[:, 2]) - g.fingertip_below_tcp_m
    assert result.status != "infeasible"
    assert np.all(lowest >= c.table_z + c.eps_safe + margin - 1e-9)
