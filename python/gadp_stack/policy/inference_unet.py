"""The UNet rewritten for inference at one horizon and one DDIM schedule, by two exact rewrites (the
same sums but for float rounding). At batch 1 and the policy's horizon of 4 the UNet's time goes to
reading its weights, not to arithmetic, so both cut weights read per denoising step:

- FiLM. A block's condition is `Linear(Mish(cat(step_embedding, obs)))`. Mish acts per element, so
  the Linear splits into a step term, fixed for each of the schedule's timesteps and computed here
  once, and an observation term, computed once per chunk (`observation_films`) instead of once per
  step. For the paper-sized UNet that is 5.5 of its 16.3 M weights.
- Taps. A zero-padded stride-1 Conv1d over a sequence of length L reads only its 2L - 1 central
  taps at most: the others meet padding only. The UNet halves the horizon at each level, so its
  deepest levels run at lengths 2 and 1, where most of a kernel-5 weight is such taps; they are cut.
"""

from __future__ import annotations

import copy

from torch import nn

from gadp_stack.policy.networks import ConditionalUnet1D
from gadp_stack.torch_runtime import torch


def _conv_input_lengths(unet: ConditionalUnet1D, sample: torch.Tensor) -> dict[nn.Conv1d, int]:
    """The longest sequence each Conv1d of the trunk reads for a sample of this horizon (a module
    run at two lengths keeps the taps the longer one needs)."""
    lengths: dict[nn.Conv1d, int] = {}

    def record(conv: nn.Module, args: tuple[torch.Tensor, ...]) -> None:
        lengths[conv] = max(lengths.get(conv, 0), args[0].shape[-1])

    hooks = [m.register_forward_pre_hook(record) for m in unet.modules() if isinstance(m, nn.Conv1d)]
    try:
        unet.trunk(sample, torch.zeros(1, sum(unet.film_widths), device=sample.device))
    finally:
        for hook in hooks:
            hook.remove()
    return lengths


def _central_taps(conv: nn.Conv1d, length: int) -> nn.Conv1d | None:
    """`conv` with only the taps that meet data at this input length, or None if it reads them all
    (or is not a zero-padded, stride-1, undilated, ungrouped "same" convolution)."""
    (k,), (pad,) = conv.kernel_size, conv.padding
    plain = conv.stride == (1,) and conv.dilation == (1,) and conv.groups == 1
    if not plain or conv.padding_mode != "zeros" or k % 2 == 0 or pad != k // 2:
        return None
    reach = min(pad, length - 1)  # taps either side of the centre that can meet data
    if reach == pad:
        return None
    # skip_init: the weights are copied, so no initialisation (which would draw from torch's RNG).
    cut = nn.utils.skip_init(
        nn.Conv1d,
        conv.in_channels,
        conv.out_channels,
        2 * reach + 1,
        padding=reach,
        bias=conv.bias is not None,
        device=conv.weight.device,
    )
    with torch.no_grad():
        cut.weight.copy_(conv.weight[:, :, pad - reach : pad + reach + 1])
        if conv.bias is not None:
            cut.bias.copy_(conv.bias)
    return cut


class InferenceUnet(nn.Module):
    """`forward(sample, films)` is the UNet's trunk with the unread taps cut; `step_films[i] +
    observation_films(global_cond)` are the FiLM terms of the schedule's i-th timestep."""

    def __init__(self, unet: ConditionalUnet1D, horizon: int, timesteps: torch.Tensor) -> None:
        super().__init__()
        self.trunk_net = copy.deepcopy(unet).eval()
        device = next(unet.parameters()).device
        sample = torch.zeros(1, horizon, self.trunk_net.final[-1].out_channels, device=device)
        for conv, length in _conv_input_lengths(self.trunk_net, sample).items():
            cut = _central_taps(conv, length)
            if cut is not None:
                setattr(*self._parent_of(conv), cut)
        films = [block.film[1] for block in unet.blocks()]  # the Linear after the Mish
        step_dim = unet.step_encoder[-1].out_features
        weight = torch.cat([f.weight for f in films], dim=0).detach()
        bias = torch.cat([f.bias for f in films], dim=0).detach()
        with torch.no_grad():
            step = nn.functional.mish(unet.step_encoder(timesteps.to(device)))
            self.register_buffer("step_films", step @ weight[:, :step_dim].T + bias)
        self.observation = nn.utils.skip_init(
            nn.Linear, weight.shape[1] - step_dim, weight.shape[0], bias=False, device=device
        )
        with torch.no_grad():
            self.observation.weight.copy_(weight[:, step_dim:])

    def _parent_of(self, module: nn.Module) -> tuple[nn.Module, str]:
        for path, m in self.trunk_net.named_modules():
            if m is module:
                parent, _, name = path.rpartition(".")
                return self.trunk_net.get_submodule(parent), name
        raise LookupError("module not in the trunk")

    def observation_films(self, global_cond: torch.Tensor) -> torch.Tensor:
        """The observation's part of every block's FiLM, `(B, sum(film_widths))`."""
        return self.observation(nn.functional.mish(global_cond))

    def forward(self, sample: torch.Tensor, films: torch.Tensor) -> torch.Tensor:
        return self.trunk_net.trunk(sample, films)
