"""`gadp bench policy`: observation -> safe chunk latency (encoders, 10 DDIM steps, projection)
on this machine's CPU threads, p50/p99, with the projection's share; in the same run: the plain
eager model, the traced and frozen model, the same with the UNet rewritten for inference first
(`InferenceUnet`: what the evaluation and the stack run), and the eager model with the
reference-style IPOPT projection in the loop. `--preset paper` times the paper-sized network
untrained (a call costs the same whatever the weights), as no checkpoint of that size was trained
here."""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from rich.table import Table

from gadp_stack import terminal
from gadp_stack.core import EPS_SAFE_DEFAULT_M, GripperProfile
from gadp_stack.experiments.reference_projection import reference_project_z
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.policy.checkpoint import load_policy
from gadp_stack.policy.config import PolicyConfig, method_config
from gadp_stack.policy.policy import GADPPolicy, Sampler
from gadp_stack.torch_runtime import torch


class ReferenceProjector:
    """The reference's per-step IPOPT projection of z, behind the Projector interface."""

    def __init__(
        self, profile: GripperProfile, eps: float = EPS_SAFE_DEFAULT_M, table_z: float = 0.0
    ) -> None:
        self.floor = table_z + eps + profile.fingertip_below_tcp_m

    def project(self, start: np.ndarray, deltas: np.ndarray):
        out = np.array(deltas, dtype=float)
        out[:, 2] = reference_project_z(float(start[2]), out[:, 2], self.floor)
        return out, SimpleNamespace(status="reference", is_hold=False)  # the reference never holds


@dataclass(frozen=True)
class VariantLatency:
    variant: str
    calls: int
    p50_ms: float
    p99_ms: float
    projection_ms: float  # median
    projection_share: float  # of the median call


@dataclass(frozen=True)
class PolicyBench:
    checkpoint: str
    inference_steps: int
    threads: int
    variants: list[VariantLatency]


def _percentiles(samples: list[float]) -> tuple[float, float]:
    s = sorted(samples)
    return statistics.median(s), s[min(len(s) - 1, int(0.99 * len(s)))]


# The sizes of an action row (dx, dy, dz, droll, dpitch, dyaw, open, close) the untrained network's
# action normaliser spans: the demonstrations' 2 cm steps (+-15 %), small turns, the two scores.
UNTRAINED_ACTION_SPAN = (0.023, 0.023, 0.023, 0.05, 0.05, 0.05, 1.0, 1.0)


def untrained_policy(preset: str) -> GADPPolicy:
    """Ours with the preset's sizes and untrained weights, for timing only."""
    return untrained(method_config("ours", preset))


def untrained(cfg: PolicyConfig) -> GADPPolicy:
    """A policy of this config with untrained weights: its chunks are of the size the projection
    corrects for a trained policy."""
    policy = GADPPolicy(cfg).eval()
    policy.state_norm.fit(np.array([[0.0] * cfg.state_dim, [0.5] * cfg.state_dim]))
    span = np.array(UNTRAINED_ACTION_SPAN)
    policy.action_norm.fit(np.stack([-span, span]))
    return policy


def random_observations(cfg: PolicyConfig, count: int, seed: int = 0) -> list[tuple[np.ndarray, ...]]:
    """`count` observation histories of the policy's shapes (cloud, state, a sparse wrist map) and a
    TCP position, for timing and for comparing samplers."""
    rng = np.random.default_rng(seed)
    return [
        (
            rng.uniform(0, 0.5, (cfg.n_obs_steps, cfg.point_count, 3)).astype(np.float32),
            rng.uniform(0, 0.5, (cfg.n_obs_steps, cfg.state_dim)).astype(np.float32),
            (rng.random((cfg.n_obs_steps, cfg.map_channels, cfg.map_size, cfg.map_size)) > 0.9).astype(
                np.float32
            ),
            np.array([0.5, 0.0, 0.03]),
        )
        for _ in range(count)
    ]


def measure(
    checkpoint: Path, calls: int, threads: int, preset: str | None = None
) -> tuple[PolicyBench, dict[str, list[float]]]:
    """The figures, and every call's time in milliseconds by variant: of the checkpoint, or with
    `preset` of that preset's untrained network."""
    torch.set_num_threads(threads)
    policy = load_policy(checkpoint) if preset is None else untrained_policy(preset)
    cfg = policy.cfg
    profile = GripperProfile.load(GRIPPER_DIR / "G1.yaml")
    obs = random_observations(cfg, 16)
    variants = {"eager + Rust projection": Sampler(policy, profile)}
    plain = Sampler(policy, profile)
    plain.optimize(*obs[0][:3], rewrite=False)
    variants["traced + frozen + Rust projection"] = plain
    traced = Sampler(policy, profile)
    traced.optimize(*obs[0][:3])
    variants["rewritten + traced + frozen + Rust projection"] = traced
    reference = Sampler(policy, profile)
    reference.projector = ReferenceProjector(profile)
    variants["eager + reference IPOPT projection"] = reference
    results, samples_ms = [], {}
    for name, sampler in variants.items():
        n = calls if "IPOPT" not in name else max(5, calls // 5)
        total, proj = [], []
        for i in range(n):
            t0 = time.perf_counter()
            result = sampler.sample(*obs[i % len(obs)])
            total.append(time.perf_counter() - t0)
            proj.append(result.projection_seconds)
        p50, p99 = _percentiles(total)
        projection = statistics.median(proj)
        results.append(VariantLatency(name, n, 1e3 * p50, 1e3 * p99, 1e3 * projection, projection / p50))
        samples_ms[name] = [1e3 * t for t in total]
    label = checkpoint.name if preset is None else f"untrained {preset} preset"
    return PolicyBench(label, cfg.inference_steps, threads, results), samples_ms


def report_table(bench: PolicyBench) -> Table:
    table = terminal.table(
        f"Observation -> safe chunk, {bench.inference_steps} DDIM steps, {bench.threads} CPU threads "
        f"({bench.checkpoint})",
        [
            "variant",
            terminal.number("calls"),
            terminal.number("p50 ms"),
            terminal.number("p99 ms"),
            terminal.number("projection ms"),
            terminal.number("projection share %"),
        ],
    )
    for v in bench.variants:
        table.add_row(
            v.variant,
            str(v.calls),
            f"{v.p50_ms:.1f}",
            f"{v.p99_ms:.1f}",
            f"{v.projection_ms:.3f}",
            f"{100 * v.projection_share:.2f}",
        )
    return table


def run(
    checkpoint: Path, calls: int, threads: int, as_json: bool, out: Path | None, preset: str | None = None
) -> PolicyBench:
    """Prints the table (or, `as_json`, the figures); `out` also gets figures.json and latency_cdf.png."""
    bench, samples_ms = measure(checkpoint, calls, threads, preset)
    if as_json:
        terminal.print_json(bench)
    else:
        terminal.console().print(report_table(bench))
    if out is not None:
        from gadp_stack.experiments.plots import write_bench_figures

        written = write_bench_figures(out, bench, {"observation -> safe chunk": samples_ms}, "ms per call")
        terminal.console(stderr=True).print(f"wrote {', '.join(map(str, written))}", highlight=False)
    return bench
