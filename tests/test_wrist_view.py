"""The wrist view re-projected to a camera moved along its optical axis (`shifted_depth`): the
laws of a pinhole camera, and agreement with the emulator's camera actually moved there."""

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gadp_stack.core import GripperProfile
from gadp_stack.paths import REPO_ROOT
from gadp_stack.policy.wrist_view import shifted_depth
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.sim.sensing import wrist_depth

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "grippers"


@settings(max_examples=50, deadline=None)
@given(st.floats(0.2, 0.8), st.floats(-0.1, 0.1))
def test_a_plane_facing_the_camera_comes_nearer_by_the_shift(z, shift):
    depth = np.full((24, 32), z, dtype=np.float32)
    assert np.allclose(shifted_depth(depth, shift), z - shift, atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.3, 0.5), st.floats(0.02, 0.1))
def test_a_nearer_camera_sees_an_object_larger_by_the_depth_ratio(z_top, shift):
    """A square at depth `z_top` over a floor: its apparent half-width grows by z / (z - shift)."""
    h = w = 201
    depth = np.full((h, w), 0.9, dtype=np.float32)
    half = 20
    depth[100 - half : 100 + half + 1, 100 - half : 100 + half + 1] = z_top
    moved = shifted_depth(depth, shift)
    row = moved[100]
    seen = np.flatnonzero(np.isclose(row, z_top - shift, atol=1e-5))
    expected = half * z_top / (z_top - shift)
    assert abs((seen.max() - seen.min()) / 2 - expected) <= 1.0  # within a pixel


def test_no_shift_is_the_image_itself_and_a_non_finite_shift_is_refused():
    depth = np.random.default_rng(0).uniform(0.3, 0.6, (12, 16)).astype(np.float32)
    assert shifted_depth(depth, 0.0) is depth
    with pytest.raises(ValueError, match="not finite"):
        shifted_depth(depth, float("nan"))


@pytest.mark.slow
@pytest.mark.parametrize(
    "fixture, forward",
    [("extra-long-narrow.yaml", True), ("extra-short-wide.yaml", False)],
    ids=["26cm-forward", "13cm-backward"],
)
def test_the_reprojection_matches_the_wrist_camera_moved_to_the_base_grippers_offset(fixture, forward):
    """A 26 cm gripper's wrist view re-projected by -dh (the camera moved forward, down the tool)
    and a 13 cm gripper's (moved back, up it) equal the view of the emulator's wrist camera moved
    -dh along its axis, where it would sit above G0's TCP: under 1 mm at the median, under 5 mm on
    90 % of pixels (at depth steps the warp picks neighbouring pixels; moved back, the border it
    sees past is filled with the border's depth)."""
    sim = PandaSim(
        GripperProfile.load(f"{FIXTURES}/{fixture}"), SimConfig(scene=SceneConfig(randomize_object=True))
    )
    try:
        sim.reset(100005)
        wrist = sim.cameras["wrist"]
        shift = -sim.cell.mapping.height_offset_m
        # G0's TCP is 20 cm long: the camera sits 6 cm higher above a 26 cm gripper's TCP, 7 cm lower
        # above a 13 cm one's.
        assert shift == pytest.approx(0.06 if forward else -0.07, abs=0.005)
        reprojected = shifted_depth(wrist_depth(sim.cell, wrist, sim.config.wrist_self_filter), shift)
        camera = sim.model.camera("wrist").id
        sim.model.cam_pos[camera][2] += shift  # the mount's z points down the tool
        mujoco.mj_forward(sim.model, sim.data)
        moved = wrist_depth(sim.cell, wrist, sim.config.wrist_self_filter)
        error = np.abs(reprojected - moved)
        assert np.median(error) < 1e-3
        assert np.mean(error < 5e-3) > 0.9
    finally:
        sim.close()
