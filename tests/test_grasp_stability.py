"""Grasp-map stability (Table I): the divergence laws, and a small measurement end to end."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gadp_stack.cli import main
from gadp_stack.experiments.grasp_stability import (
    HISTOGRAM_BINS,
    Condition,
    histogram,
    kl_divergence,
    measure,
)
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.paths import GGCNN_WEIGHTS

BINS = len(HISTOGRAM_BINS) - 1
weights = arrays(np.float64, BINS, elements=st.floats(0.0, 1.0)).filter(lambda w: w.sum() > 1e-3)


@given(p=weights, q=weights)
def test_kl_is_zero_on_itself_and_never_negative(p, q):
    assert abs(kl_divergence(p, p)) < 1e-9
    assert kl_divergence(p, q) >= -1e-12


def test_the_histogram_keeps_only_values_above_the_floor():
    assert histogram(np.array([0.0, 0.2, 0.4])) is None
    h = histogram(np.array([0.1, 0.42, 0.97, 1.0]))
    assert h is not None and abs(h.sum() - 1.0) < 1e-12
    assert np.isclose(h[0], 1 / 3) and np.isclose(h[-1], 2 / 3)


@pytest.mark.slow
def test_a_small_measurement_compares_each_condition_with_the_first(tmp_path):
    conditions = (
        Condition("G0 block 20", "G0", "block", 0.20),
        Condition("G0 banana 12", "G0", "banana", 0.12),
    )
    results, maps = measure(GraspPredictor(GGCNN_WEIGHTS), conditions, poses=1)
    assert [r.name for r in results] == [c.name for c in conditions]
    assert results[0].kl_raw == 0.0 and results[0].kl_gstar == 0.0
    assert results[1].kl_raw > 0.0  # the banana's raw map differs from the block's
    for r in results:
        assert r.gstar_present_pct == 100.0 and r.kl_gstar == 0.0, r  # G* is one disk either way
        assert r.mean_disk_offset_px is not None and r.mean_disk_offset_px < 10.0, r  # on the object
        depth, quality, star = maps[r.name]
        assert depth.shape == quality.shape == star.shape and set(np.unique(star)) <= {0.0, 1.0}


def test_the_command_refuses_no_poses(capsys):
    assert main(["grasp-stability", "--poses", "0", "--json"]) == 2
    assert "--poses 0" in capsys.readouterr().err
