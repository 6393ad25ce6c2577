"""The gripper mapping (paper eq. 5) through the Python API."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gadp_stack.core import GripperMapping


def test_worked_examples_from_the_readme(profiles):
    g1 = GripperMapping(profiles["G0"], profiles["G1"])
    g4 = GripperMapping(profiles["G0"], profiles["G4"])
    assert g1.height_offset_m == pytest.approx(-0.035)
    assert g4.height_offset_m == pytest.approx(0.040)
    # G0's TCP frame reads 0.07 m: G1's real fingers are 3.5 cm lower, G4's 4 cm higher.
    assert g1.map_height(0.07) == pytest.approx(0.035)
    assert g4.map_height(0.07) == pytest.approx(0.11)
    assert g1.map_width(0.115) == pytest.approx(0.08), "fully open G1 reads as fully open G0"


def test_proprio_rows_map_height_and_width_only(profiles):
    m = GripperMapping(profiles["G0"], profiles["G3"])
    rows = np.array([[0.1, 0.2, 0.3, 0.0, np.pi, 0.0, 0.05], [0.0, 0.0, 0.1, 0.1, 0.2, 0.3, 0.1]])
    out = m.map_proprio(rows)
    assert out.dtype == np.float64 and out.shape == rows.shape
    expected = rows.copy()
    expected[:, 2] += m.height_offset_m
    expected[:, 6] *= m.width_scale
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rows[:, 2], [0.3, 0.1]), "input not modified"


def test_wrong_proprio_width_is_refused(profiles):
    m = GripperMapping(profiles["G0"], profiles["G1"])
    with pytest.raises(ValueError, match=r"\(N, 7\)"):
        m.map_proprio(np.zeros((3, 6)))


@given(
    arrays(np.float64, st.tuples(st.integers(1, 8), st.just(7)), elements=st.floats(-2, 2)),
    st.sampled_from(["G1", "G2", "G3", "G4", "G5"]),
)
def test_unmap_inverts_map(profiles, rows, name):
    m = GripperMapping(profiles["G0"], profiles[name])
    np.testing.assert_allclose(m.unmap_proprio(m.map_proprio(rows)), rows, atol=1e-12)
