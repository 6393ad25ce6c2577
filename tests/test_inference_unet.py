"""The UNet rewritten for inference (`InferenceUnet`) computes what the UNet computes, for any
horizon, depth and kernel, and reads fewer weights per denoising step where the horizon is short."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gadp_stack.core import GripperProfile
from gadp_stack.experiments.bench.policy import random_observations, untrained
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.policy.inference_unet import InferenceUnet
from gadp_stack.policy.networks import ConditionalUnet1D
from gadp_stack.policy.policy import GADPPolicy, Sampler
from gadp_stack.torch_runtime import torch
from tiny_policy import TINY

COND_DIM = 24


def _unet(cfg: PolicyConfig, seed: int) -> ConditionalUnet1D:
    """A UNet with random weights everywhere, biases and norms included (not the init's zeros and
    ones), so that every term of the rewrite is exercised."""
    torch.manual_seed(seed)
    unet = ConditionalUnet1D(cfg.action_dim, COND_DIM, cfg).eval()
    with torch.no_grad():
        for p in unet.parameters():
            p.copy_(0.3 * torch.randn_like(p))
    return unet


def _trunk_weights(module: torch.nn.Module) -> int:
    convs = (torch.nn.Conv1d, torch.nn.ConvTranspose1d)
    return sum(m.weight.numel() for m in module.modules() if isinstance(m, convs))


@pytest.mark.slow
@settings(max_examples=12, deadline=None)
@given(
    levels=st.integers(2, 3),
    horizon_factor=st.sampled_from([1, 2, 4]),
    kernel=st.sampled_from([3, 5]),
    seed=st.integers(0, 10_000),
)
def test_the_rewrite_predicts_what_the_unet_predicts_at_every_step(levels, horizon_factor, kernel, seed):
    dims = (16, 32, 48)[:levels]
    horizon = 2 ** (levels - 1) * horizon_factor
    cfg = dataclasses.replace(
        TINY, down_dims=dims, kernel_size=kernel, horizon=horizon, n_obs_steps=1, n_action_steps=1
    )
    unet = _unet(cfg, seed)
    timesteps = torch.tensor([90, 45, 3])
    rewritten = InferenceUnet(unet, horizon, timesteps).eval()
    torch.manual_seed(seed + 1)
    x, cond = torch.randn(1, horizon, cfg.action_dim), torch.randn(1, COND_DIM)
    with torch.inference_mode():
        films = rewritten.step_films + rewritten.observation_films(cond)
        for i, t in enumerate(timesteps):
            expected = unet(x, t[None], cond)
            got = rewritten(x, films[i : i + 1])
            np.testing.assert_allclose(got.numpy(), expected.numpy(), rtol=1e-4, atol=1e-5)


def test_at_the_policys_horizon_the_taps_that_meet_only_padding_are_cut():
    cfg = dataclasses.replace(TINY, down_dims=(16, 32, 48), horizon=4)
    unet = _unet(cfg, 0)
    rewritten = InferenceUnet(unet, cfg.horizon, torch.tensor([10]))
    deepest = rewritten.trunk_net.mid[0].first[0]  # length 1: only the centre tap meets data
    assert deepest.kernel_size == (1,) and deepest.padding == (0,)
    assert _trunk_weights(rewritten.trunk_net) < _trunk_weights(unet)
    first = rewritten.trunk_net.down[0][0].first[0]  # length 4 reads every tap of a kernel 5
    assert first.kernel_size == (cfg.kernel_size,)
    # The rewrite works on a copy: the policy's own UNet keeps its weights.
    assert unet.mid[0].first[0].kernel_size == (cfg.kernel_size,)


@pytest.mark.slow
def test_a_rewritten_sampler_gives_the_eager_samplers_chunks():
    torch.manual_seed(0)
    policy = untrained(TINY)
    profile = GripperProfile.load(GRIPPER_DIR / "G1.yaml")
    obs = random_observations(policy.cfg, 4)
    eager, rewritten = Sampler(policy, profile, seed=5), Sampler(policy, profile, seed=5)
    rewritten.optimize(*obs[0][:3])
    for o in obs:
        a, b = eager.sample(*o), rewritten.sample(*o)
        np.testing.assert_allclose(b.actions, a.actions, atol=1e-6)
        assert b.projection_status == a.projection_status


def test_samplers_with_different_schedules_do_not_share_a_rewrite():
    policy = GADPPolicy(TINY).eval()
    profile = GripperProfile.load(GRIPPER_DIR / "G1.yaml")
    other = GADPPolicy(dataclasses.replace(TINY, inference_steps=5)).eval()
    with pytest.raises(ValueError, match="schedules differ"):
        Sampler(other, profile).share_traced(Sampler(policy, profile))


def test_the_rewrite_builds_where_the_unets_weights_are_and_draws_no_random_numbers():
    # The meta device stands in for a GPU here: every tensor the rewrite makes must be made there.
    cfg = dataclasses.replace(TINY, down_dims=(16, 32, 48), horizon=4)
    unet = _unet(cfg, 0).to("meta")
    torch.manual_seed(7)
    rewritten = InferenceUnet(unet, cfg.horizon, torch.tensor([10, 0]).to("meta"))
    after = torch.rand(3)
    torch.manual_seed(7)
    assert torch.equal(after, torch.rand(3))
    assert {p.device.type for p in rewritten.parameters()} | {rewritten.step_films.device.type} == {"meta"}
    films = rewritten.step_films[:1] + rewritten.observation_films(torch.zeros(1, COND_DIM, device="meta"))
    assert rewritten(torch.zeros(1, cfg.horizon, cfg.action_dim, device="meta"), films).shape == (
        1,
        cfg.horizon,
        cfg.action_dim,
    )
