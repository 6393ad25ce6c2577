"""G*: the paper's filter of a GG-CNN quality map (Sec. IV-B).

Pixels with quality below 0.7 are dropped; if enough remain, the map becomes a disk of radius
30 px (on the paper's 400 x 400 map) around their centroid, 1 inside and 0 outside; otherwise it
is blank (the reference code needs more than 700 pixels). Radius and pixel count scale with the
map's size, so that every resolution means the same thing. This one function serves both the
training data and online inference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_MAP_SIZE_PX = 400


@dataclass(frozen=True)
class GStarConfig:
    """G* settings, validated at construction."""

    threshold: float = 0.7
    radius_px_at_400: float = 30.0
    min_pixels_at_400: int = 700

    def __post_init__(self) -> None:
        if not (0.0 < self.threshold < 1.0):
            raise ValueError(f"gstar.threshold = {self.threshold}: expected (0, 1)")
        if not (0.0 < self.radius_px_at_400 <= PAPER_MAP_SIZE_PX):
            raise ValueError(f"gstar.radius_px_at_400 = {self.radius_px_at_400}: expected (0, 400]")
        if self.min_pixels_at_400 < 1:
            raise ValueError(f"gstar.min_pixels_at_400 = {self.min_pixels_at_400}: expected >= 1")


def gstar_centre(quality: np.ndarray, config: GStarConfig = GStarConfig()) -> tuple[float, float] | None:
    """The (row, column) centroid of the pixels G* keeps in one quality map `(H, W)`, or None
    where too few pass and G* is blank."""
    h, w = quality.shape
    scale = np.sqrt(h * w) / PAPER_MAP_SIZE_PX
    passing = np.argwhere(quality >= config.threshold)
    if len(passing) <= config.min_pixels_at_400 * scale**2:
        return None
    cv, cu = passing.mean(axis=0)
    return float(cv), float(cu)


def gstar(quality: np.ndarray, config: GStarConfig = GStarConfig()) -> np.ndarray:
    """G* of one quality map `(H, W)` (or a batch `(N, H, W)`), as float32 of the same shape."""
    q = np.asarray(quality, dtype=np.float32)
    if q.ndim == 3:
        return np.stack([gstar(m, config) for m in q])
    if q.ndim != 2 or not np.all(np.isfinite(q)):
        raise ValueError(f"quality map must be a finite (H, W) array, got shape {q.shape}")
    h, w = q.shape
    scale = np.sqrt(h * w) / PAPER_MAP_SIZE_PX
    out = np.zeros((h, w), dtype=np.float32)
    centre = gstar_centre(q, config)
    if centre is None:
        return out
    cv, cu = centre
    v, u = np.indices((h, w))
    out[(v - cv) ** 2 + (u - cu) ** 2 <= (config.radius_px_at_400 * scale) ** 2] = 1.0
    return out
