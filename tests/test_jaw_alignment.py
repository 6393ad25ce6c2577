"""The jaw alignment's geometry (`policy/jaw_alignment.py`): the narrowest yaw of a square is a face's
normal, a tie does not turn the tool, the object's top comes out of a depth image at its size, and
the tool stops turning once the top nears the fingertips."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gadp_stack.policy.jaw_alignment import (
    CANDIDATE_TURNS,
    MAX_ALIGNMENT_RAD,
    TURN_CLEARANCE_M,
    JawAlignment,
    half_turn,
    narrowest_turn,
    top_points,
)

GRID_RAD = 2 * MAX_ALIGNMENT_RAD / (CANDIDATE_TURNS - 1)
# Half a grid step, and the turns whose widths tie with the narrowest (`WIDTH_TIE_M` = 0.5 mm on a
# 5 cm square whose width grows by 5 cm per rad): what the search may miss by.
SEARCH_TOLERANCE_RAD = 2 * GRID_RAD
FOVY_DEG = 70.0


def square(side_m: float, yaw: float, n: int = 41) -> np.ndarray:
    """Points filling a square turned `yaw` about its centre, as `(x, y, z)`."""
    s = np.linspace(-side_m / 2, side_m / 2, n)
    x, y = (a.ravel() for a in np.meshgrid(s, s))
    c, s_ = np.cos(yaw), np.sin(yaw)
    return np.stack([c * x - s_ * y, s_ * x + c * y, np.full_like(x, 0.2)], axis=1)


@given(st.floats(-10.0, 10.0))
def test_half_turn_names_the_same_direction_in_one_half_turn(angle):
    wrapped = half_turn(angle)
    assert -np.pi / 2 <= wrapped < np.pi / 2
    assert np.isclose(np.cos(2 * wrapped), np.cos(2 * angle)) and np.isclose(
        np.sin(2 * wrapped), np.sin(2 * angle)
    )


@given(st.floats(-0.3, 0.3), st.floats(-np.pi, np.pi), st.floats(-0.3, 0.3))
def test_a_square_is_narrowest_across_the_jaw_when_the_jaw_lies_along_a_faces_normal(yaw, jaw, tool_yaw):
    """Seen with the tool at `tool_yaw` and the jaw at `jaw` in the image, a square turned `yaw`
    from the jaw's home direction is narrowest once the tool has turned to `yaw`."""
    points = square(0.05, jaw - tool_yaw + yaw)
    assert narrowest_turn(points, jaw, tool_yaw) == pytest.approx(yaw, abs=SEARCH_TOLERANCE_RAD)


def test_a_round_object_gives_no_reason_to_turn():
    angle = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    disc = np.stack([0.025 * np.cos(angle), 0.025 * np.sin(angle), np.full_like(angle, 0.2)], axis=1)
    for tool_yaw in (0.0, 0.2, -0.3):
        assert narrowest_turn(disc, 1.0, tool_yaw) == pytest.approx(tool_yaw, abs=GRID_RAD)


def block_view(top_depth: float = 0.25, yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A wrist depth image of a 5 cm square top, turned `yaw` in the image, `top_depth` from the
    camera over a table 0.4 m away, and a quality map high on the top's middle."""
    h, w = 120, 160
    f = 0.5 * h / np.tan(np.deg2rad(FOVY_DEG) / 2)
    v, u = np.indices((h, w))
    x, y = (u + 0.5 - w / 2) * top_depth / f - 0.01, -(v + 0.5 - h / 2) * top_depth / f
    c, s = np.cos(yaw), np.sin(yaw)
    along, across = c * x + s * y, -s * x + c * y  # the square's own axes
    on_top = (np.abs(along) <= 0.025) & (np.abs(across) <= 0.025)
    depth = np.where(on_top, top_depth, 0.4).astype(np.float32)
    quality = np.where(on_top & (np.abs(along) <= 0.015) & (np.abs(across) <= 0.015), 0.9, 0.1)
    return depth, quality.astype(np.float32)


def test_the_top_comes_out_of_the_depth_image_at_its_size_and_depth():
    depth, quality = block_view()
    points = top_points(depth, quality, FOVY_DEG)
    assert np.all(points[:, 2] == pytest.approx(0.25))
    assert np.ptp(points[:, 0]) == pytest.approx(0.05, abs=0.005)
    assert np.ptp(points[:, 1]) == pytest.approx(0.05, abs=0.005)
    assert top_points(depth, np.zeros_like(quality), FOVY_DEG) is None  # G* blank: nothing to align to


def test_the_tool_turns_until_the_top_nears_the_fingertips_and_then_no_more():
    """The jaw lies along the image's y axis; the top, seen with the tool turned 0.1 rad, is turned
    another 0.2 rad from it: the tool is to turn to 0.3 rad."""
    depth, quality = block_view(top_depth=0.25, yaw=0.2)
    alignment = JawAlignment(
        jaw_in_image=np.pi / 2, fingertip_depth_m=0.15, fovy_deg=FOVY_DEG, home_yaw=-np.pi
    )
    alignment.observe(depth, quality, tool_yaw=0.1)
    assert alignment.target_yaw == pytest.approx(0.3, abs=SEARCH_TOLERANCE_RAD)
    assert alignment.yaw_step(0.1) == pytest.approx(0.2, abs=SEARCH_TOLERANCE_RAD)
    alignment.observe(*block_view(yaw=-0.3)[:1], np.zeros_like(quality), tool_yaw=0.3)  # blank G*
    assert alignment.target_yaw == pytest.approx(0.3, abs=SEARCH_TOLERANCE_RAD) and not alignment.settled
    near, near_quality = block_view(top_depth=0.15 + TURN_CLEARANCE_M - 0.001, yaw=-0.2)
    alignment.observe(near, near_quality, tool_yaw=0.25)
    assert alignment.settled and alignment.yaw_step(0.25) == 0.0
    alignment.observe(depth, quality, tool_yaw=0.25)  # settled for good
    assert alignment.settled and alignment.target_yaw == pytest.approx(0.3, abs=SEARCH_TOLERANCE_RAD)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_mount_constants_are_refused(bad):
    with pytest.raises(ValueError, match="not all finite"):
        JawAlignment(jaw_in_image=bad, fingertip_depth_m=0.15, fovy_deg=FOVY_DEG, home_yaw=0.0)
    with pytest.raises(ValueError, match="not all finite"):
        JawAlignment(jaw_in_image=0.0, fingertip_depth_m=bad, fovy_deg=FOVY_DEG, home_yaw=0.0)
