"""The wrist camera's self-filter: the robot's own pixels become the scene behind them, so GG-CNN
(trained with the base gripper only) judges the object, not an unfamiliar gripper body."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gadp_stack.core import GripperProfile
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.grasp.gstar import GStarConfig
from gadp_stack.paths import GGCNN_WEIGHTS, GRIPPER_DIR, REPO_ROOT
from gadp_stack.seeds import EVALUATION_SEEDS
from gadp_stack.sim.cameras import fill_robot_pixels
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig

LONG_2F85 = REPO_ROOT / "tests" / "fixtures" / "grippers" / "extra-2f85-long.yaml"
SEEDS = range(EVALUATION_SEEDS.start, EVALUATION_SEEDS.start + 4)


@given(
    depth=arrays(np.float32, (6, 8), elements=st.floats(0.0625, 3.0, width=32)),
    robot=arrays(np.bool_, (6, 8)),
)
def test_filled_pixels_take_the_median_of_the_others_and_the_others_stay(depth, robot):
    filled = fill_robot_pixels(depth, robot)
    np.testing.assert_array_equal(filled[~robot], depth[~robot])
    if robot.any() and not robot.all():
        assert np.all(filled[robot] == np.median(depth[~robot]))
    else:
        np.testing.assert_array_equal(filled, depth)


def _passing_pixels(profile: GripperProfile, wrist_self_filter: bool) -> tuple[float, float]:
    """Mean GG-CNN pixels at or above G*'s threshold over the seeds at the home pose, and the
    nearest wrist depth seen."""
    grasp = GraspPredictor(GGCNN_WEIGHTS)
    config = SimConfig(wrist_self_filter=wrist_self_filter, scene=SceneConfig(randomize_object=True))
    sim = PandaSim(profile, config)
    try:
        counts, nearest = [], np.inf
        for seed in SEEDS:
            sim.reset(seed)
            depth = sim.observe().wrist_depth
            counts.append(int((grasp.quality(depth) >= GStarConfig().threshold).sum()))
            nearest = min(nearest, float(depth.min()))
        return float(np.mean(counts)), nearest
    finally:
        sim.close()


@pytest.mark.slow
def test_a_long_2f85_body_in_the_wrist_view_hides_the_block_from_ggcnn_unless_filtered():
    base, _ = _passing_pixels(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), wrist_self_filter=False)
    raw, raw_nearest = _passing_pixels(GripperProfile.load(LONG_2F85), wrist_self_filter=False)
    filtered, filtered_nearest = _passing_pixels(GripperProfile.load(LONG_2F85), wrist_self_filter=True)
    # The hand's body sits a few cm from the lens; the table is about 0.48 m below it at home.
    assert raw_nearest < 0.1 and filtered_nearest > 0.3
    assert raw < 0.5 * base, (raw, base)
    assert filtered > 0.7 * base, (filtered, base)
