"""The wrist camera's view as it would be with the base gripper mounted.

The gripper mapping shows the policy the base gripper's TCP height at the mounted TCP (z' = z + dh).
The wrist camera sits on the flange, so with a gripper `-dh` longer than the base it looks down
from `-dh` higher above that TCP than in every demonstration: the object appears smaller and,
as the camera sits beside the tool axis, nearer the image centre. The policy then places the TCP
off the object (README, "grippers nobody shipped"). Here the depth image is re-projected to
a camera moved by `-dh` along its optical axis, which is parallel to the tool axis (the mount's
camera looks straight down the tool).
"""

from __future__ import annotations

import numpy as np

# Fixed-point passes of the inverse warp: each re-reads the source depth at the pixel the last
# pass found. Two settle a smooth surface; the rest settle pixels beside a depth step.
WARP_PASSES = 4
MIN_DEPTH_M = 1e-3  # a point the moved camera would pass keeps a positive depth; no pixel divides by 0


def shifted_depth(depth: np.ndarray, shift_m: float) -> np.ndarray:
    """`depth` (H, W), distance along the optical axis, as a pinhole camera moved `shift_m`
    forward along that axis would see it (negative: backward). The principal point is the image
    centre (MuJoCo's camera model); the focal length cancels out of an axial move. A moved-back
    camera sees past the image's border, filled with the border's depth."""
    if shift_m == 0.0:
        return depth
    if not np.isfinite(shift_m):
        raise ValueError(f"camera shift {shift_m} m is not finite")
    h, w = depth.shape
    cy, cx = (h - 1) / 2.0, (w - 1) / 2.0
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    source = depth.astype(np.float64)

    def settle(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A fixed point of: the moved camera's pixel sees depth z, so it sees the source pixel
        where (u - cx) / (u' - cx) = (z - shift) / z. Returns the depth and whether it is one."""
        for _ in range(WARP_PASSES + 1):
            scale = np.maximum(z - shift_m, MIN_DEPTH_M) / np.maximum(z, MIN_DEPTH_M)
            us = np.clip(np.rint(cx + (u - cx) * scale), 0, w - 1).astype(np.intp)
            vs = np.clip(np.rint(cy + (v - cy) * scale), 0, h - 1).astype(np.intp)
            z, previous = source[vs, us], z
        return z, z == previous

    # Beside a depth step both the near and the far surface can be fixed points; the near one
    # hides the far (a z-buffer). One search starts on the far side, one from the nearest depth;
    # where neither settles, the far search's last value stands.
    far, far_ok = settle(source)
    near, near_ok = settle(np.full_like(source, source.min()))
    z = np.where(near_ok & (~far_ok | (near < far)), near, far)
    return np.maximum(z - shift_m, MIN_DEPTH_M).astype(depth.dtype)
