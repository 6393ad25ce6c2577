"""The gripper-agnostic diffusion policy: observation encoders + conditional UNet, trained with
DDPM/MSE (DDIM scheduler, prediction type "sample"), sampled with 10 DDIM steps and the Rust
safety projection after each of the last K steps (paper eq. 6, Algorithm 1)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from diffusers import DDIMScheduler

from gadp_stack.cell_profile import default_cell, spec_of
from gadp_stack.core import (
    PROPRIO_WIDTH_COLUMN,
    CellProfile,
    GripperProfile,
    ProjectionResult,
    Projector,
    SafetyConstraints,
)
from gadp_stack.policy.config import PolicyConfig, ProjectionConfig
from gadp_stack.policy.inference_unet import InferenceUnet
from gadp_stack.policy.networks import ConditionalUnet1D, PointEncoder, map_encoder, mlp
from gadp_stack.policy.normalizer import LimitsNormalizer
from gadp_stack.torch_runtime import torch

TRANSLATION = slice(0, 3)


def make_scheduler(cfg: PolicyConfig) -> DDIMScheduler:
    return DDIMScheduler(
        num_train_timesteps=cfg.train_timesteps,
        beta_schedule="squaredcos_cap_v2",
        clip_sample=True,
        set_alpha_to_one=True,
        steps_offset=0,
        prediction_type="sample",
    )


class GADPPolicy(torch.nn.Module):
    def __init__(self, cfg: PolicyConfig) -> None:
        super().__init__()
        self.cfg = cfg
        # DP reads no point cloud; DP3 no wrist image; only DP the fixed camera's image. An input
        # the method does not read has no encoder, and no part in the condition.
        self.points = PointEncoder(cfg.point_dims, cfg.point_feature) if cfg.point_input else None
        self.state = mlp(cfg.state_dims, cfg.state_dim)
        self.map = (
            map_encoder(cfg.map_encoder, cfg.wrist_channels, cfg.map_feature, cfg.map_pool)
            if cfg.wrist_channels
            else None
        )
        self.front = (
            map_encoder(cfg.map_encoder, cfg.front_channels, cfg.map_feature, cfg.map_pool)
            if cfg.front_channels
            else None
        )
        per_step = (
            (cfg.point_feature if cfg.point_input else 0)
            + cfg.state_dims[-1]
            + cfg.map_feature * ((cfg.wrist_channels > 0) + (cfg.front_channels > 0))
        )
        self.unet = ConditionalUnet1D(cfg.action_dim, per_step * cfg.n_obs_steps, cfg)
        self.state_norm = LimitsNormalizer(cfg.state_dim)
        self.action_norm = LimitsNormalizer(cfg.action_dim)
        self.scheduler = make_scheduler(cfg)

    def encode(self, points: torch.Tensor, state: torch.Tensor, grasp_map: torch.Tensor) -> torch.Tensor:
        """`points (B, To, N, 3)`, `state (B, To, 7)` (mapped, raw), `grasp_map (B, To, C, H, W)`:
        the wrist image's channels, then the fixed camera's (C = 0 when it reads no image)."""
        b, to = state.shape[:2]
        feats = [self.state(self._normalized_state(state).flatten(0, 1))]
        if self.points is not None:
            feats.insert(0, self.points(points.flatten(0, 1)))
        w = self.cfg.wrist_channels
        if self.map is not None:
            feats.append(self.map(grasp_map[:, :, :w].flatten(0, 1)))
        if self.front is not None:
            feats.append(self.front(grasp_map[:, :, w:].flatten(0, 1)))
        return torch.cat(feats, dim=-1).reshape(b, -1)

    def _normalized_state(self, state: torch.Tensor) -> torch.Tensor:
        """The normalised state with the jaw width held to the range the demonstrations spanned: the
        width closed on an object is that object's width, so an object narrower than the one in the
        demonstrations would otherwise show a state the policy never saw (the banana: 4 cm against
        the block's 5 cm made G1 drop it). Identity on the training data."""
        x = self.state_norm.normalize(state)
        w = PROPRIO_WIDTH_COLUMN
        return torch.cat([x[..., :w], x[..., w : w + 1].clamp(-1.0, 1.0), x[..., w + 1 :]], dim=-1)

    def loss(
        self, batch: dict[str, torch.Tensor], noise: torch.Tensor | None = None, t: torch.Tensor | None = None
    ) -> torch.Tensor:
        """The denoising loss of a batch; `noise` and timesteps `t` are drawn here unless given (a
        data-parallel rank is given its rows of the global batch's, `training/distributed.py`)."""
        cond = self.encode(batch["points"], batch["state"], batch["map"])
        clean = self.action_norm.normalize(batch["action"])
        noise, t = draw_noise(clean, self.cfg.train_timesteps) if noise is None else (noise, t)
        noisy = self.scheduler.add_noise(clean, noise, t)
        return torch.nn.functional.mse_loss(self.unet(noisy, t, cond), clean)


def draw_noise(clean: torch.Tensor, train_timesteps: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A batch's diffusion noise and timesteps from the global generator, in this order."""
    noise = torch.randn_like(clean)
    t = torch.randint(0, train_timesteps, (clean.shape[0],), device=clean.device)
    return noise, t


@dataclass
class SampleResult:
    """One inference: the executable chunk (raw units) and what the projection did."""

    actions: np.ndarray  # (n_action_steps, action_dim)
    denoised: np.ndarray  # the same steps before the last projection
    projection_status: str
    projection_seconds: float
    projection_held: bool = False  # the last projection replaced the chunk by its hold fallback


class _Encoder(torch.nn.Module):
    """The observation encoders as one traceable module."""

    def __init__(self, policy: GADPPolicy) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, points: torch.Tensor, state: torch.Tensor, grasp_map: torch.Tensor) -> torch.Tensor:
        return self.policy.encode(points, state, grasp_map)


@dataclass(frozen=True)
class _Traced:
    encode: torch.jit.ScriptModule
    unet: torch.jit.ScriptModule  # the rewritten UNet's trunk, or (not rewritten) the whole UNet
    rewritten: InferenceUnet | None  # the rewrite's FiLM terms


class Sampler:
    """DDIM sampling with the safety projection inside the loop, for one mounted gripper."""

    def __init__(
        self,
        policy: GADPPolicy,
        profile: GripperProfile,
        seed: int = 0,
        keepout_boxes: Sequence[tuple[Sequence[float], Sequence[float]]] = (),
        projection: ProjectionConfig | None = None,
        cell: CellProfile | None = None,
    ) -> None:
        """`keepout_boxes` are the cell's (the bin's walls and floor); `projection` replaces the
        checkpoint's settings (a launch profile's). The projection keeps every chunk inside the
        cell arm's own limits too (`SafetyConstraints.for_arm`), so the arm executes it as
        certified, with the cell's eps_safe; `cell` is the cell profile (None: the demonstrations'
        cell, with the checkpoint's eps_safe)."""
        self.policy = policy.eval()
        # The networks run where the policy's weights are (a CUDA device with `gadp eval
        # --device`); noise is drawn on the CPU so a seed gives the same chunks on any device.
        self.device = next(policy.parameters()).device
        self.cfg = (
            policy.cfg if projection is None else dataclasses.replace(policy.cfg, projection=projection)
        )
        self.scheduler = make_scheduler(self.cfg)
        self.scheduler.set_timesteps(self.cfg.inference_steps)
        self.generator = torch.Generator().manual_seed(seed)
        self._traced: _Traced | None = None  # see optimize()
        p = self.cfg.projection
        # A cell's eps_safe is the one it certifies with; without one, the checkpoint's (the
        # demonstrations' cell).
        eps_safe = p.eps_safe_m if cell is None else spec_of(cell).safety.eps_safe_m
        self.profile = profile
        self._cell, self._eps_safe = cell or default_cell(), eps_safe
        self.set_keepout_boxes(keepout_boxes)

    def set_keepout_boxes(self, keepout_boxes: Sequence[tuple[Sequence[float], Sequence[float]]]) -> None:
        """The boxes the projection keeps the hand out of from the next chunk on (the cell's, then
        a running stack's obstacles); the noise stream goes on as it was."""
        p = self.cfg.projection
        self.constraints = SafetyConstraints.for_arm(
            self._cell, p.table_z_m, self._eps_safe, list(keepout_boxes)
        )
        self.projector = Projector(self.profile, self.constraints, p.mode) if p.enabled else None

    def _project(
        self, sample: torch.Tensor, start_tcp: np.ndarray
    ) -> tuple[torch.Tensor, np.ndarray, ProjectionResult]:
        """Projects the executed steps of a normalised chunk; returns it renormalised, the raw
        projected steps and the projection's result."""
        norm = self.policy.action_norm
        raw = norm.unnormalize(sample[0]).double().cpu().numpy()
        s, e = self.cfg.action_start, self.cfg.action_start + self.cfg.n_action_steps
        safe, result = self.projector.project(start_tcp, raw[s:e, TRANSLATION])
        raw[s:e, TRANSLATION] = safe
        return norm.normalize(torch.from_numpy(raw).float().to(self.device))[None], raw[s:e], result

    def _inputs(
        self, points: np.ndarray, state: np.ndarray, grasp_map: np.ndarray
    ) -> tuple[torch.Tensor, ...]:
        return tuple(torch.from_numpy(a).float()[None].to(self.device) for a in (points, state, grasp_map))

    def optimize(
        self, points: np.ndarray, state: np.ndarray, grasp_map: np.ndarray, rewrite: bool = True
    ) -> None:
        """Traces and freezes the encoders and the UNet for this observation shape (the hot path
        then skips Python module dispatch), the UNet first rewritten for this horizon and schedule
        (`InferenceUnet`; `rewrite=False` only for the benchmark's comparison). The results stay
        numerically equivalent."""
        with torch.inference_mode():
            args = self._inputs(points, state, grasp_map)
            encoder = torch.jit.freeze(torch.jit.trace(_Encoder(self.policy).eval(), args))
            cond = encoder(*args)
            x = torch.zeros((1, self.cfg.horizon, self.cfg.action_dim), device=self.device)
            if rewrite:
                rewritten = InferenceUnet(self.policy.unet, self.cfg.horizon, self.scheduler.timesteps)
                films = rewritten.step_films[:1] + rewritten.observation_films(cond)
                unet = torch.jit.freeze(torch.jit.trace(rewritten.eval(), (x, films)))
            else:
                rewritten, t = None, torch.zeros(1, dtype=torch.long, device=self.device)
                unet = torch.jit.freeze(torch.jit.trace(self.policy.unet.eval(), (x, t, cond)))
        self._traced = _Traced(encoder, unet, rewritten)

    def share_traced(self, other: Sampler) -> None:
        """Uses `other`'s traced networks (same policy and observation shapes): tracing costs more
        than a sampler's lifetime of eager calls would save."""
        if not torch.equal(self.scheduler.timesteps, other.scheduler.timesteps):
            raise ValueError("share_traced: the two samplers' DDIM schedules differ")
        self._traced = other._traced

    def _denoiser(self, cond: torch.Tensor) -> Callable[[torch.Tensor, int, torch.Tensor], torch.Tensor]:
        """`denoise(x, i, t)`: the UNet's prediction at the schedule's i-th timestep `t`."""
        traced = self._traced
        if traced is not None and traced.rewritten is not None:
            films = traced.rewritten.step_films + traced.rewritten.observation_films(cond)
            return lambda x, i, t: traced.unet(x, films[i : i + 1])
        unet = traced.unet if traced is not None else self.policy.unet
        return lambda x, i, t: unet(x, t.expand(1).to(self.device), cond)

    @torch.inference_mode()
    def sample(
        self, points: np.ndarray, state: np.ndarray, grasp_map: np.ndarray, start_tcp: np.ndarray
    ) -> SampleResult:
        """One chunk from an observation history (`To` steps each) and the mounted gripper's
        real TCP position `start_tcp` (world frame)."""
        encode = self._traced.encode if self._traced is not None else self.policy.encode
        denoise = self._denoiser(encode(*self._inputs(points, state, grasp_map)))
        x = torch.randn((1, self.cfg.horizon, self.cfg.action_dim), generator=self.generator).to(self.device)
        steps = self.scheduler.timesteps
        projected, spent = None, 0.0
        s, e = self.cfg.action_start, self.cfg.action_start + self.cfg.n_action_steps
        executed = None
        for i, t in enumerate(steps):
            pred = denoise(x, i, t)
            x = self.scheduler.step(pred, t, x).prev_sample
            if self.projector is not None and i >= len(steps) - self.cfg.projection.last_k_steps:
                denoised = self.policy.action_norm.unnormalize(x[0]).double().cpu().numpy()[s:e]
                t0 = time.perf_counter()
                x, executed, projected = self._project(x, start_tcp)
                spent += time.perf_counter() - t0
        if executed is None:  # projection off
            executed = denoised = self.policy.action_norm.unnormalize(x[0]).double().cpu().numpy()[s:e]
        return SampleResult(
            actions=executed,
            denoised=denoised,
            projection_status="off" if projected is None else projected.status,
            projection_seconds=spent,
            projection_held=projected is not None and projected.is_hold,
        )
