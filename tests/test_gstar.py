"""G* post-processing on synthetic quality maps."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gadp_stack.grasp.gstar import GStarConfig, gstar


def blob(size, center, radius, value=0.9):
    v, u = np.indices((size, size))
    q = np.full((size, size), 0.2, dtype=np.float32)
    q[(v - center[0]) ** 2 + (u - center[1]) ** 2 <= radius**2] = value
    return q


def test_paper_sized_map_gives_a_30_px_disk_at_the_centroid():
    out = gstar(blob(400, (150, 250), 25))
    assert out.dtype == np.float32 and set(np.unique(out)) == {0.0, 1.0}
    v, u = np.nonzero(out)
    assert abs(v.mean() - 150) < 0.5 and abs(u.mean() - 250) < 0.5
    assert abs(out.sum() - np.pi * 30**2) / (np.pi * 30**2) < 0.02


def test_pixels_below_the_threshold_do_not_count():
    q = blob(400, (100, 100), 25, value=0.69)
    assert gstar(q).sum() == 0
    q[300:340, 300:340] = 0.71  # 1600 passing pixels elsewhere decide the centroid alone
    v, u = np.nonzero(gstar(q))
    assert abs(v.mean() - 319.5) < 0.5 and abs(u.mean() - 319.5) < 0.5


def test_too_few_pixels_give_a_blank_map():
    q = np.zeros((400, 400), dtype=np.float32)
    q[:20, :35] = 1.0  # 700 pixels: not more than 700
    assert gstar(q).sum() == 0
    q[20, 0] = 1.0
    assert gstar(q).sum() > 0


def test_radius_and_count_scale_with_the_map():
    small = gstar(blob(100, (50, 50), 8))
    assert abs(small.sum() - np.pi * 7.5**2) / (np.pi * 7.5**2) < 0.1


@given(st.integers(40, 120), st.integers(10, 90), st.integers(10, 90))
def test_the_disk_is_centred_on_the_passing_pixels(size, cv, cu):
    cv, cu = cv * size // 100, cu * size // 100
    out = gstar(blob(size, (cv, cu), max(3, size // 8)))
    if out.sum():
        v, u = np.nonzero(out)
        inside = v >= 0
        assert abs(v[inside].mean() - cv) < 2.5 + size * 0.1 and abs(u.mean() - cu) < 2.5 + size * 0.1


@pytest.mark.parametrize("bad", [np.zeros((4,)), np.full((8, 8), np.nan)])
def test_malformed_maps_are_refused(bad):
    with pytest.raises(ValueError):
        gstar(bad)


def test_config_is_validated():
    with pytest.raises(ValueError, match="threshold"):
        GStarConfig(threshold=1.5)
