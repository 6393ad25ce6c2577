"""`gadp bench policy`: observation -> safe chunk latency (encoders, 10 DDIM steps, projection)
on this machine's CPU threads, p50/p99, with the projection's share; in the same run: the plain
eager model, the traced and frozen model, and the eager model with the reference-style IPOPT
projection in the loop."""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from rich.console import Console
from rich.table import Table

from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.policy.checkpoint import load_policy
from gadp_stack.policy.policy import Sampler
from gadp_stack.reference_projection import reference_project_z
from gadp_stack.torch_runtime import torch


class ReferenceProjector:
    """The reference's per-step IPOPT projection of z, behind the Projector interface."""

    def __init__(self, profile: GripperProfile, eps: float = 0.01, table_z: float = 0.0) -> None:
        self.floor = table_z + eps + profile.fingertip_below_tcp_m

    def project(self, start: np.ndarray, deltas: np.ndarray):
        out = np.array(deltas, dtype=float)
        out[:, 2] = reference_project_z(float(start[2]), out[:, 2], self.floor)
        return out, SimpleNamespace(status="reference")


def _percentiles(samples: list[float]) -> tuple[float, float]:
    s = sorted(samples)
    return statistics.median(s), s[min(len(s) - 1, int(0.99 * len(s)))]


def run(checkpoint: Path, calls: int, threads: int) -> dict:
    torch.set_num_threads(threads)
    policy = load_policy(checkpoint)
    cfg = policy.cfg
    profile = GripperProfile.load(GRIPPER_DIR / "G1.yaml")
    rng = np.random.default_rng(0)
    channels = 1 if cfg.use_gstar else 3
    obs = [
        (
            rng.uniform(0, 0.5, (cfg.n_obs_steps, cfg.point_count, 3)).astype(np.float32),
            rng.uniform(0, 0.5, (cfg.n_obs_steps, 7)).astype(np.float32),
            (rng.random((cfg.n_obs_steps, channels, cfg.map_size, cfg.map_size)) > 0.9).astype(np.float32),
            np.array([0.5, 0.0, 0.03]),
        )
        for _ in range(16)
    ]
    variants = {"eager + Rust projection": Sampler(policy, profile)}
    traced = Sampler(policy, profile)
    traced.optimize(*obs[0][:3])
    variants["traced + frozen + Rust projection"] = traced
    reference = Sampler(policy, profile)
    reference.projector = ReferenceProjector(profile)
    variants["eager + reference IPOPT projection"] = reference
    rows, figures = [], {}
    for name, sampler in variants.items():
        n = calls if "IPOPT" not in name else max(5, calls // 5)
        total, proj = [], []
        for i in range(n):
            t0 = time.perf_counter()
            result = sampler.sample(*obs[i % len(obs)])
            total.append(time.perf_counter() - t0)
            proj.append(result.projection_seconds)
        p50, p99 = _percentiles(total)
        share = statistics.median(proj) / p50
        rows.append((name, n, p50, p99, statistics.median(proj), share))
        figures[name] = {
            "p50_ms": 1e3 * p50,
            "p99_ms": 1e3 * p99,
            "projection_ms": 1e3 * statistics.median(proj),
            "projection_share": share,
        }
    table = Table(
        title=f"Observation -> safe chunk, {cfg.inference_steps} DDIM steps, {threads} CPU threads "
        f"({checkpoint.name})"
    )
    for column in ("variant", "calls", "p50 ms", "p99 ms", "projection ms", "projection share"):
        table.add_column(column, justify="left" if column == "variant" else "right")
    for name, n, p50, p99, pr, share in rows:
        table.add_row(
            name, str(n), f"{1e3 * p50:.1f}", f"{1e3 * p99:.1f}", f"{1e3 * pr:.3f}", f"{100 * share:.2f} %"
        )
    Console().print(table)
    return figures
