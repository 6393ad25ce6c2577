"""GG-CNN (Morrison et al., 2018): a small fully convolutional network from a depth image to
per-pixel grasp quality, cos 2θ, sin 2θ and width maps."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from safetensors.torch import load_file, save_file
from torch import nn
from torch.nn import functional as F

from gadp_stack.torch_runtime import torch

# Filter sizes, channels and strides of the published network (about 62 k parameters).
FILTERS = (9, 5, 3, 3, 5, 9)
CHANNELS = (32, 16, 8, 8, 16, 32)
STRIDES = (3, 2, 2, 2, 2, 3)
INPUT_MULTIPLE = 12  # product of the encoder strides
# Depth is fed as metres relative to the image's median, clipped to this range.
DEPTH_CLIP_M = 0.3
INFERENCE_BATCH = 64


class GGCNN(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        f, c, s = FILTERS, CHANNELS, STRIDES
        self.encoder = nn.Sequential(
            nn.Conv2d(1, c[0], f[0], stride=s[0], padding=f[0] // 2),
            nn.ReLU(),
            nn.Conv2d(c[0], c[1], f[1], stride=s[1], padding=f[1] // 2),
            nn.ReLU(),
            nn.Conv2d(c[1], c[2], f[2], stride=s[2], padding=f[2] // 2),
            nn.ReLU(),
        )
        self.decoder = nn.Sequential(
            nn.ConvTranspose2d(c[2], c[3], f[3], stride=s[3], padding=1, output_padding=1),
            nn.ReLU(),
            nn.ConvTranspose2d(c[3], c[4], f[4], stride=s[4], padding=2, output_padding=1),
            nn.ReLU(),
            nn.ConvTranspose2d(c[4], c[5], f[5], stride=s[5], padding=3, output_padding=0),
            nn.ReLU(),
        )
        self.heads = nn.Conv2d(c[5], 4, kernel_size=2)

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        """`depth (N, 1, H, W)` normalised -> `(N, 4, H, W)`: quality (sigmoid), cos, sin, width."""
        h, w = depth.shape[-2:]
        ph, pw = -h % INPUT_MULTIPLE, -w % INPUT_MULTIPLE
        x = F.pad(depth, (0, pw + INPUT_MULTIPLE, 0, ph + INPUT_MULTIPLE), mode="replicate")
        y = self.heads(self.decoder(self.encoder(x)))[..., :h, :w]
        return torch.cat([torch.sigmoid(y[:, :1]), torch.tanh(y[:, 1:3]), torch.sigmoid(y[:, 3:])], dim=1)


def normalise_depth(depth: np.ndarray) -> np.ndarray:
    """Depth `(..., H, W)` in metres to the network's input: minus the median, clipped."""
    d = np.asarray(depth, dtype=np.float32)
    med = np.median(d.reshape(*d.shape[:-2], -1), axis=-1)[..., None, None]
    return np.clip(d - med, -DEPTH_CLIP_M, DEPTH_CLIP_M) / DEPTH_CLIP_M


class GraspPredictor:
    """A trained GG-CNN for inference: depth images in, quality maps out."""

    def __init__(self, weights: Path) -> None:
        self.net = GGCNN()
        # What its quality maps depend on: the weights and this module's code.
        code = Path(__file__).read_bytes()
        self.fingerprint = hashlib.sha256(Path(weights).read_bytes() + code).hexdigest()
        state = load_file(str(weights))
        missing, unexpected = self.net.load_state_dict(state, strict=False)
        if missing or unexpected:
            raise ValueError(f"{weights}: not GG-CNN weights (missing {missing}, unexpected {unexpected})")
        self.net.eval()

    @torch.inference_mode()
    def quality(self, depth: np.ndarray) -> np.ndarray:
        """Quality maps `(N, H, W)` (or `(H, W)`) in [0, 1] for depth images of the same shape."""
        single = np.ndim(depth) == 2
        images = np.asarray(depth)[None] if single else np.asarray(depth)
        x = torch.from_numpy(normalise_depth(images))[:, None]
        # In slices: full-resolution activations of thousands of images do not fit in memory.
        q = torch.cat(
            [self.net(x[i : i + INFERENCE_BATCH])[:, 0] for i in range(0, len(x), INFERENCE_BATCH)]
        ).numpy()
        return q[0] if single else q


def save_weights(net: GGCNN, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    save_file({k: v.contiguous() for k, v in net.state_dict().items()}, str(path))
