"""The jaw alignment's geometry (`policy/jaw_alignment.py`): the narrowest yaw of a square is a face's
normal, a tie does not turn the tool, the object's top comes out of a depth image at its size and
where the camera sees it, and the tool stops turning once the top nears the fingertips or the jaw
closes."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gadp_stack.policy.jaw_alignment import (
    CANDIDATE_TURNS,
    MAX_ALIGNMENT_RAD,
    TURN_CLEARANCE_M,
    JawAlignment,
    narrowest_turn,
    top_points,
)

GRID_RAD = 2 * MAX_ALIGNMENT_RAD / (CANDIDATE_TURNS - 1)
# Half a grid step, and the turns whose widths tie with the narrowest (`WIDTH_TIE_M` = 0.5 mm on a
# 5 cm square whose width grows by 5 cm per rad): what the search may miss by.
SEARCH_TOLERANCE_RAD = 2 * GRID_RAD
FOVY_DEG = 70.0
FINGERTIP_DEPTH_M = 0.1
# Where the alignment reads the top (18 cm from the camera: 2.1 mm pixels); a pixel across the 5 cm
# square's edge is 0.04 rad of turn.
TOP_DEPTH_M = 0.18
PIXEL_TOLERANCE_RAD = 0.04


def square(side_m: float, yaw: float, n: int = 41) -> np.ndarray:
    """Points filling a square turned `yaw` about its centre, as `(x, y, z)`."""
    s = np.linspace(-side_m / 2, side_m / 2, n)
    x, y = (a.ravel() for a in np.meshgrid(s, s))
    c, s_ = np.cos(yaw), np.sin(yaw)
    return np.stack([c * x - s_ * y, s_ * x + c * y, np.full_like(x, 0.2)], axis=1)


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


def block_view(
    top_depth: float = 0.25, yaw: float = 0.0, centre_px: tuple[int, int] = (60, 84)
) -> tuple[np.ndarray, np.ndarray]:
    """A 120 x 160 wrist depth image (70 deg vertical field of view) of a 5 cm square top,
    turned `yaw` in the image (from the u axis towards up), `top_depth` from the camera over a
    table 0.4 m away, centred on pixel `centre_px` (row, column); and a quality map high on the
    top's middle. Drawn in pixels: a pixel `k` px right of the centre lies `k * top_depth / f`
    further along the camera's x, one above it along its y."""
    h, w = 120, 160
    f = 0.5 * h / np.tan(np.deg2rad(FOVY_DEG) / 2)
    v, u = np.indices((h, w))
    right, up = (u - centre_px[1]) * top_depth / f, (centre_px[0] - v) * top_depth / f
    c, s = np.cos(yaw), np.sin(yaw)
    along, across = c * right + s * up, -s * right + c * up  # the square's own axes
    on_top = (np.abs(along) <= 0.025) & (np.abs(across) <= 0.025)
    depth = np.where(on_top, top_depth, 0.4).astype(np.float32)
    quality = np.where(on_top & (np.abs(along) <= 0.015) & (np.abs(across) <= 0.015), 0.9, 0.1)
    return depth, quality.astype(np.float32)


def test_the_top_comes_out_of_the_depth_image_at_its_size_depth_and_side():
    depth, quality = block_view()
    points = top_points(depth, quality, FOVY_DEG)
    assert np.all(points[:, 2] == pytest.approx(0.25))
    assert np.ptp(points[:, 0]) == pytest.approx(0.05, abs=0.005)
    assert np.ptp(points[:, 1]) == pytest.approx(0.05, abs=0.005)
    assert top_points(depth, np.zeros_like(quality), FOVY_DEG) is None  # G* blank: nothing to align to
    # MuJoCo's camera frame: x to the image's right, y to its top (rows count down).
    upper_right = top_points(*block_view(centre_px=(30, 120)), FOVY_DEG)
    assert upper_right[:, 0].mean() > 0.03 and upper_right[:, 1].mean() > 0.03
    lower_left = top_points(*block_view(centre_px=(90, 40)), FOVY_DEG)
    assert lower_left[:, 0].mean() < -0.03 and lower_left[:, 1].mean() < -0.03


def alignment() -> JawAlignment:
    return JawAlignment(
        jaw_in_image=np.pi / 2, fingertip_depth_m=FINGERTIP_DEPTH_M, fovy_deg=FOVY_DEG, home_yaw=-np.pi
    )


def test_the_tool_turns_until_the_top_nears_the_fingertips_and_then_no_more():
    """The jaw lies along the image's y axis; the top, seen with the tool turned 0.1 rad, is turned
    another 0.2 rad from it: the tool is to turn to 0.3 rad."""
    depth, quality = block_view(top_depth=TOP_DEPTH_M, yaw=0.2)
    jaw = alignment()
    jaw.observe(depth, quality, tool_yaw=0.1)
    assert jaw.target_yaw == pytest.approx(0.3, abs=PIXEL_TOLERANCE_RAD)
    assert jaw.yaw_step(0.1) == pytest.approx(0.2, abs=PIXEL_TOLERANCE_RAD)
    target = jaw.target_yaw
    jaw.observe(depth, np.zeros_like(quality), tool_yaw=0.3)  # blank G*, nothing near: the target stays
    assert jaw.target_yaw == target and not jaw.settled
    near, near_quality = block_view(top_depth=FINGERTIP_DEPTH_M + TURN_CLEARANCE_M - 0.001, yaw=-0.2)
    jaw.observe(near, near_quality, tool_yaw=0.25)
    assert jaw.settled and jaw.yaw_step(0.25) == 0.0
    jaw.observe(depth, quality, tool_yaw=0.25)  # settled for good
    assert jaw.settled and jaw.target_yaw == target


def test_the_tool_stops_turning_when_the_jaw_closes_or_anything_nears_the_fingertips_unseen_by_g_star():
    depth, quality = block_view(top_depth=TOP_DEPTH_M, yaw=0.2)
    closing = alignment()
    closing.observe(depth, quality, tool_yaw=0.0)
    assert closing.yaw_step(0.0) > 0.1
    closing.settle()
    assert closing.yaw_step(0.0) == 0.0
    blind = alignment()
    near, _ = block_view(top_depth=FINGERTIP_DEPTH_M + TURN_CLEARANCE_M - 0.001)
    blind.observe(near, np.zeros_like(quality), tool_yaw=0.0)
    assert blind.settled


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_mount_constants_are_refused(bad):
    with pytest.raises(ValueError, match="not all finite"):
        JawAlignment(jaw_in_image=bad, fingertip_depth_m=0.15, fovy_deg=FOVY_DEG, home_yaw=0.0)
    with pytest.raises(ValueError, match="not all finite"):
        JawAlignment(jaw_in_image=0.0, fingertip_depth_m=bad, fovy_deg=FOVY_DEG, home_yaw=0.0)
