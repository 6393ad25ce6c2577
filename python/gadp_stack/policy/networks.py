"""The networks of the Simple-DP3-style multi-modal policy: point-cloud encoder, proprio MLP,
grasp-map encoder and the 1-D conditional UNet with FiLM (Diffusion Policy's ConditionalUnet1D)."""

from __future__ import annotations

import itertools
import math

import torchvision
from torch import nn

from gadp_stack.policy.config import PolicyConfig
from gadp_stack.torch_runtime import torch


class PointEncoder(nn.Module):
    """Per-point MLP with LayerNorm and ReLU, max-pool, projection (DP3's simple encoder)."""

    def __init__(self, dims: tuple[int, ...], out: int) -> None:
        super().__init__()
        layers, prev = [], 3
        for d in dims:
            layers += [nn.Linear(prev, d), nn.LayerNorm(d), nn.ReLU()]
            prev = d
        self.mlp = nn.Sequential(*layers)
        self.proj = nn.Sequential(nn.Linear(prev, out), nn.LayerNorm(out))

    def forward(self, points: torch.Tensor) -> torch.Tensor:  # (B, N, 3) -> (B, out)
        return self.proj(self.mlp(points).max(dim=1).values)


def mlp(dims: tuple[int, ...], inp: int) -> nn.Sequential:
    layers, prev = [], inp
    for d in dims:
        layers += [nn.Linear(prev, d), nn.ReLU()]
        prev = d
    return nn.Sequential(*layers)


class SpatialSoftmax(nn.Module):
    """Each channel's softmax over the image -> its expected (x, y) in [-1, 1] (Levine et al. 2016,
    "End-to-End Training of Deep Visuomotor Policies"). Diffusion Policy puts it in place of
    ResNet's global average pooling, which discards where a feature is: for G*, where the disk lies
    in the wrist image is the whole message (how far the grasp is from the jaws)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, C, H, W) -> (B, 2C)
        h, w = x.shape[-2:]
        attention = x.flatten(2).softmax(dim=-1)
        gy, gx = torch.meshgrid(
            torch.linspace(-1.0, 1.0, h, device=x.device),
            torch.linspace(-1.0, 1.0, w, device=x.device),
            indexing="ij",
        )
        return torch.cat([(attention * gx.flatten()).sum(-1), (attention * gy.flatten()).sum(-1)], dim=-1)


KEYPOINTS = 32  # channels the spatial softmax reads (Diffusion Policy's robomimic encoder uses 32)


def _pool(pool: str, channels: int, out: int) -> list[nn.Module]:
    if pool == "spatial_softmax":
        return [nn.Conv2d(channels, KEYPOINTS, 1), SpatialSoftmax(), nn.Linear(2 * KEYPOINTS, out)]
    return [nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Linear(channels, out)]


def map_encoder(kind: str, channels: int, out: int, pool: str = "avg") -> nn.Module:
    if kind == "resnet18":
        # ResNet-18 from scratch with GroupNorm instead of BatchNorm (the reference's choice). The
        # pool replaces torchvision's own (`avgpool`, then `fc`), so the weights keep their names.
        net = torchvision.models.resnet18(
            weights=None, num_classes=out, norm_layer=lambda c: nn.GroupNorm(c // 16, c)
        )
        net.conv1 = nn.Conv2d(channels, 64, kernel_size=7, stride=2, padding=3, bias=False)
        if pool == "spatial_softmax":
            keypoints, softmax, net.fc = _pool(pool, 512, out)
            net.avgpool = nn.Sequential(keypoints, softmax)
        return net
    layers, prev = [], channels
    # The last convolution keeps its resolution (11 x 11 from 84 x 84) for the spatial softmax.
    for c, stride in ((16, 2), (32, 2), (64, 2), (64, 1 if pool == "spatial_softmax" else 2)):
        layers += [nn.Conv2d(prev, c, 3, stride=stride, padding=1), nn.GroupNorm(8, c), nn.ReLU()]
        prev = c
    return nn.Sequential(*layers, *_pool(pool, prev, out))


class SinusoidalPosEmb(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        freq = torch.exp(torch.arange(half, device=t.device) * -(math.log(10000) / (half - 1)))
        arg = t[:, None].float() * freq[None]
        return torch.cat([arg.sin(), arg.cos()], dim=-1)


class Conv1dBlock(nn.Sequential):
    def __init__(self, inp: int, out: int, kernel: int, groups: int) -> None:
        super().__init__(
            nn.Conv1d(inp, out, kernel, padding=kernel // 2), nn.GroupNorm(groups, out), nn.Mish()
        )


class ConditionalResidualBlock1D(nn.Module):
    """Two conv blocks; the condition sets a per-channel scale and bias (FiLM) between them."""

    def __init__(self, inp: int, out: int, cond_dim: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.first = Conv1dBlock(inp, out, kernel, groups)
        self.second = Conv1dBlock(out, out, kernel, groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * out))
        self.residual = nn.Conv1d(inp, out, 1) if inp != out else nn.Identity()
        self.out = out

    def forward(self, x: torch.Tensor, film: torch.Tensor) -> torch.Tensor:
        """`film (B, 2 * out)`: this block's FiLM scale and bias, `self.film` of the condition."""
        scale, bias = film.reshape(-1, 2, self.out, 1).unbind(dim=1)
        return self.second(scale * self.first(x) + bias) + self.residual(x)


class ConditionalUnet1D(nn.Module):
    """The condition (step embedding and observation features) enters only through each residual
    block's FiLM, so `films` computes those apart from the convolutions (`trunk`): the inference
    rewrite (`inference_unet`) computes them once per chunk instead of once per denoising step."""

    def __init__(self, action_dim: int, cond_dim: int, cfg: PolicyConfig) -> None:
        super().__init__()
        k, g, e = cfg.kernel_size, cfg.n_groups, cfg.step_embed_dim
        self.step_encoder = nn.Sequential(
            SinusoidalPosEmb(e), nn.Linear(e, 4 * e), nn.Mish(), nn.Linear(4 * e, e)
        )
        cond = e + cond_dim
        dims = (action_dim, *cfg.down_dims)
        self.down = nn.ModuleList()
        for i, (a, b) in enumerate(itertools.pairwise(dims)):
            last = i == len(dims) - 2
            self.down.append(
                nn.ModuleList(
                    [
                        ConditionalResidualBlock1D(a, b, cond, k, g),
                        ConditionalResidualBlock1D(b, b, cond, k, g),
                        nn.Conv1d(b, b, 3, stride=2, padding=1) if not last else nn.Identity(),
                    ]
                )
            )
        mid = cfg.down_dims[-1]
        self.mid = nn.ModuleList(
            [
                ConditionalResidualBlock1D(mid, mid, cond, k, g),
                ConditionalResidualBlock1D(mid, mid, cond, k, g),
            ]
        )
        self.up = nn.ModuleList()
        rev = list(reversed(cfg.down_dims))
        for a, b in itertools.pairwise(rev):
            self.up.append(
                nn.ModuleList(
                    [
                        ConditionalResidualBlock1D(2 * a, b, cond, k, g),
                        ConditionalResidualBlock1D(b, b, cond, k, g),
                        nn.ConvTranspose1d(b, b, 4, stride=2, padding=1),
                    ]
                )
            )
        first = cfg.down_dims[0]
        self.final = nn.Sequential(Conv1dBlock(first, first, k, g), nn.Conv1d(first, action_dim, 1))
        self.film_widths = [2 * block.out for block in self.blocks()]

    def blocks(self) -> list[ConditionalResidualBlock1D]:
        """The residual blocks in the order `trunk` runs them."""
        levels = [*self.down, self.mid, *self.up]
        return [m for level in levels for m in level if isinstance(m, ConditionalResidualBlock1D)]

    def condition(self, timestep: torch.Tensor, global_cond: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.step_encoder(timestep), global_cond], dim=-1)

    def films(self, cond: torch.Tensor) -> torch.Tensor:
        """Every block's FiLM scale and bias from the condition, concatenated in block order."""
        return torch.cat([block.film(cond) for block in self.blocks()], dim=-1)

    def trunk(self, sample: torch.Tensor, films: torch.Tensor) -> torch.Tensor:
        """The convolutions: `sample (B, T, action_dim)` and `films (B, sum(film_widths))` -> like sample."""
        film = iter(films.split(self.film_widths, dim=-1))
        x = sample.transpose(1, 2)
        skips = []
        for res1, res2, down in self.down:
            x = res2(res1(x, next(film)), next(film))
            skips.append(x)
            x = down(x)
        for block in self.mid:
            x = block(x, next(film))
        for res1, res2, up in self.up:
            x = torch.cat([x, skips.pop()], dim=1)
            x = up(res2(res1(x, next(film)), next(film)))
        return self.final(x).transpose(1, 2)

    def forward(
        self, sample: torch.Tensor, timestep: torch.Tensor, global_cond: torch.Tensor
    ) -> torch.Tensor:
        """`sample (B, T, action_dim)`, `timestep (B,)`, `global_cond (B, cond_dim)` -> like sample."""
        return self.trunk(sample, self.films(self.condition(timestep, global_cond)))
