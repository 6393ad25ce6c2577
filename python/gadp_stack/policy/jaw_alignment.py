"""Turning the jaw across the object's narrowest direction before it closes (opt-in, beyond the
paper; measured in the README: it helps the unseen banana and costs the long narrow gripper).

The demonstrations never turn the tool: G0's 8 cm jaw takes the 5 cm block at any of the scene's
yaws (+-0.3 rad) with room to spare. A narrower jaw has none: a 6 cm jaw clears the block by
5 mm a side at yaw 0 and by about 1 mm at 0.3 rad, less than the policy's placement error. GG-CNN
says where to grasp (G*'s centre); before the gripper closes, the tool turns about its downward
axis to the yaw at which the object there, as the wrist depth shows it, is narrowest across the
jaw. GG-CNN's own angle maps are too coarse for this: on 38 of the block's held-out label renders
with G0 their direction was 0.18 rad off the label's (median), more than half the scene's yaws.
The policy sees its proprio yaw as if the tool had not turned; the wrist view turns about the
tool axis, which leaves the pixel the policy centres on where it was.
"""

from __future__ import annotations

import numpy as np

from gadp_stack.grasp.gstar import gstar_centre
from gadp_stack.policy.wrist_view import MIN_DEPTH_M

# The largest turn from the home orientation: the scene's object yaw range (0.3 rad) and a margin.
MAX_ALIGNMENT_RAD = 0.35
# Turns tried, over +-MAX_ALIGNMENT_RAD (0.01 rad apart).
CANDIDATE_TURNS = 71
# The object's top is what the wrist camera sees nearest within this distance of G*'s centre
# (the block's half diagonal is 3.5 cm) ...
GRASP_REGION_M = 0.04
# ... down to this far below the nearest point (the block's sides in view are not its width).
TOP_BAND_M = 0.01
# Widths within this of the narrowest tie; the one nearest the tool's yaw now wins (m: a fifth of
# a wrist pixel at 20 cm).
WIDTH_TIE_M = 0.0005
# The tool stops turning for good once the object's top (or, where G* is blank, anything in view)
# is this near the fingertips' depth (m): turning fingers beside the object would push it; above
# it they turn freely. One demonstrated action's descent (the expert's 2 cm steps), so that the
# action after the last turn cannot take them there while turning.
TURN_CLEARANCE_M = 0.02


def top_points(depth: np.ndarray, quality: np.ndarray, fovy_deg: float) -> np.ndarray | None:
    """Camera-frame `(x, y, z)` (m; z the depth along the optical axis) of the object's top around
    G*'s centre in a wrist depth image (MuJoCo's pinhole, `fovy_deg` vertical), or None where G*
    is blank."""
    centre = gstar_centre(quality)
    if centre is None:
        return None
    h, w = depth.shape
    f = 0.5 * h / np.tan(np.deg2rad(fovy_deg) / 2.0)
    cv, cu = centre
    v, u = np.indices((h, w))
    centre_depth = max(float(depth[int(round(cv)), int(round(cu))]), MIN_DEPTH_M)
    region = (v - cv) ** 2 + (u - cu) ** 2 <= (GRASP_REGION_M * f / centre_depth) ** 2
    top = depth <= depth[region].min() + TOP_BAND_M
    z = depth[region & top].astype(np.float64)
    x = (u[region & top] + 0.5 - w / 2.0) * z / f
    y = -(v[region & top] + 0.5 - h / 2.0) * z / f
    return np.stack([x, y, z], axis=1)


def narrowest_turn(points: np.ndarray, jaw_direction: float, tool_yaw: float) -> float:
    """The tool yaw within +-MAX_ALIGNMENT_RAD at which the points' width across the jaw is
    smallest; `jaw_direction` is the jaw's axis in the points' frame with the tool at `tool_yaw`.
    Among widths that tie, the one nearest `tool_yaw` (a tie is no reason to turn)."""
    targets = np.linspace(-MAX_ALIGNMENT_RAD, MAX_ALIGNMENT_RAD, CANDIDATE_TURNS)
    angles = jaw_direction + targets - tool_yaw
    across = points[:, :2] @ np.stack([np.cos(angles), np.sin(angles)])
    width = np.ptp(across, axis=0)
    tied = width <= width.min() + WIDTH_TIE_M
    return float(targets[tied][np.argmin(np.abs(targets[tied] - tool_yaw))])


class JawAlignment:
    """The tool yaw to command, from what the wrist camera sees until the jaw closes or nears the
    object (`settle`): the yaw at which the object is narrowest across the jaw. `jaw_in_image`
    is the jaw's closing axis in the wrist camera's frame and `fingertip_depth_m` the
    fingertips' depth along its axis (constants of the mount), `fovy_deg` the camera's vertical
    field of view, `home_yaw` the proprio yaw before the tool turned."""

    def __init__(
        self, jaw_in_image: float, fingertip_depth_m: float, fovy_deg: float, home_yaw: float
    ) -> None:
        values = (jaw_in_image, fingertip_depth_m, fovy_deg, home_yaw)
        if not all(np.isfinite(v) for v in values):
            raise ValueError(
                f"jaw direction {jaw_in_image} rad, fingertip depth {fingertip_depth_m} m, field of "
                f"view {fovy_deg} deg, home yaw {home_yaw} rad: not all finite"
            )
        self.jaw_in_image = jaw_in_image
        self.fingertip_depth_m = fingertip_depth_m
        self.fovy_deg = fovy_deg
        self.home_yaw = float(home_yaw)
        self.target_yaw = 0.0
        self.settled = False

    def settle(self) -> None:
        """The tool turns no more in this episode (the jaw closes)."""
        self.settled = True

    def observe(self, depth: np.ndarray, quality: np.ndarray, tool_yaw: float) -> None:
        """Updates the target from a wrist depth image (and its quality map) taken with the tool
        at `tool_yaw`; where G* is blank the target stays. Once the object's top (where G* is
        blank, the nearest thing in view) comes within `TURN_CLEARANCE_M` of the fingertips'
        depth, the tool turns no more."""
        if self.settled:
            return
        points = top_points(depth, quality, self.fovy_deg)
        nearest = float(depth.min()) if points is None else float(points[:, 2].min())
        if nearest <= self.fingertip_depth_m + TURN_CLEARANCE_M:
            self.settle()
        elif points is not None:
            self.target_yaw = narrowest_turn(points, self.jaw_in_image, tool_yaw)

    def yaw_step(self, tool_yaw: float) -> float:
        """The action's yaw: what is left to turn (the arm bounds each action's turn), none once
        settled."""
        return 0.0 if self.settled else self.target_yaw - tool_yaw
