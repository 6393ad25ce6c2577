"""Diffusion Policy's "limits" normaliser: every field to [-1, 1] from the dataset's min/max."""

from __future__ import annotations

import numpy as np

from gadp_stack.torch_runtime import torch

RANGE_EPS = 1e-4


class LimitsNormalizer(torch.nn.Module):
    """Per-dimension affine map to [-1, 1]; dimensions with (almost) no range keep their offset."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.register_buffer("scale", torch.ones(dim))
        self.register_buffer("offset", torch.zeros(dim))

    def fit(self, data: np.ndarray) -> LimitsNormalizer:
        lo, hi = data.min(axis=0), data.max(axis=0)
        span = hi - lo
        flat = span < RANGE_EPS
        scale = np.where(flat, 1.0, 2.0 / np.where(flat, 1.0, span))
        offset = np.where(flat, -lo, -1.0 - lo * scale)
        self.scale.copy_(torch.as_tensor(scale, dtype=torch.float32))
        self.offset.copy_(torch.as_tensor(offset, dtype=torch.float32))
        return self

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.scale + self.offset

    def unnormalize(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.offset) / self.scale
