"""`gadp bench projection`: the Rust projection against the reference's per-step IPOPT projection
and against the greedy clamp, timed in one run on the same inputs."""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from gadp_stack.core import GripperProfile, Projector, SafetyConstraints
from gadp_stack.reference_projection import reference_project_z

HORIZONS = (4, 16, 64)
# Targets from the issue: >= 500x faster than the reference at T = 4; within 20x of greedy at T = 16.
REFERENCE_SPEEDUP_TARGET = 500.0
GREEDY_RATIO_TARGET = 20.0


@dataclass
class Timing:
    """Median and 99th percentile of one method's per-call time, in microseconds."""

    method: str
    horizon: int
    constraints: str
    median_us: float
    p99_us: float
    calls: int


def _time_calls(fn: Callable[[int], object], calls: int) -> tuple[float, float]:
    samples = []
    for i in range(calls):
        t0 = time.perf_counter_ns()
        fn(i)
        samples.append((time.perf_counter_ns() - t0) / 1e3)
    samples.sort()
    return statistics.median(samples), samples[min(len(samples) - 1, int(0.99 * len(samples)))]


def _chunks(rng: np.random.Generator, horizon: int, count: int) -> np.ndarray:
    """Chunks that descend towards the table, as a policy does before a grasp."""
    xy = rng.uniform(-0.02, 0.02, size=(count, horizon, 2))
    z = rng.uniform(-0.04, 0.0, size=(count, horizon, 1))
    return np.concatenate([xy, z], axis=2)


def run(
    profile_path: Path, calls: int, reference_calls: int, seed: int, json_out: Path | None
) -> list[Timing]:
    console = Console()
    profile = GripperProfile.load(profile_path)
    table_only = SafetyConstraints()
    every_family = SafetyConstraints(
        workspace_min=(-0.4, -0.4, 0.0),
        workspace_max=(0.4, 0.4, 0.5),
        max_step_m=0.03,
        keepout_boxes=[((0.05, -0.05, 0.0), (0.15, 0.05, 0.04))],
    )
    floor = table_only.table_z + table_only.eps_safe + profile.fingertip_below_tcp_m
    rng = np.random.default_rng(seed)
    start = np.array([0.0, 0.0, floor + 0.03])
    timings: list[Timing] = []
    agreement = 0.0
    for horizon in HORIZONS:
        chunks = _chunks(rng, horizon, calls)
        projectors = {
            ("joint", "table"): Projector(profile, table_only),
            ("greedy", "table"): Projector(profile, table_only, mode="greedy"),
            ("joint", "all"): Projector(profile, every_family),
            ("greedy", "all"): Projector(profile, every_family, mode="greedy"),
            ("joint-clarabel", "all"): Projector(profile, every_family, solver="clarabel"),
        }
        for (method, family), projector in projectors.items():
            median, p99 = _time_calls(lambda i, p=projector, c=chunks: p.project(start, c[i]), calls)
            timings.append(Timing(method, horizon, family, median, p99, calls))
        n_ref = reference_calls if horizon <= 16 else max(3, reference_calls // 10)
        median, p99 = _time_calls(lambda i, c=chunks: reference_project_z(start[2], c[i, :, 2], floor), n_ref)
        timings.append(Timing("reference-ipopt", horizon, "table", median, p99, n_ref))
        for i in range(min(n_ref, 20)):
            greedy, _ = projectors[("greedy", "table")].project(start, chunks[i])
            ref = reference_project_z(start[2], chunks[i, :, 2], floor)
            agreement = max(agreement, float(np.max(np.abs(greedy[:, 2] - ref))))

    def lookup(method: str, horizon: int, family: str) -> float:
        return next(
            t.median_us for t in timings if (t.method, t.horizon, t.constraints) == (method, horizon, family)
        )

    table = Table(title=f"Projection per call ({profile.name}, {calls} calls per cell, Python API)")
    for column in ("method", "T", "constraints", "median us", "p99 us"):
        table.add_column(column, justify="right" if column.endswith("us") or column == "T" else "left")
    for t in timings:
        table.add_row(t.method, str(t.horizon), t.constraints, f"{t.median_us:.1f}", f"{t.p99_us:.1f}")
    console.print(table)

    speedup = lookup("reference-ipopt", 4, "table") / lookup("joint", 4, "table")
    greedy_ratio = lookup("joint", 16, "all") / lookup("greedy", 16, "all")
    console.print(
        f"reference IPOPT / Rust joint at T=4 (table): {speedup:.0f}x "
        f"(target >= {REFERENCE_SPEEDUP_TARGET:.0f}x)"
    )
    console.print(
        f"Rust joint / Rust greedy at T=16 (every family): {greedy_ratio:.2f}x "
        f"(target <= {GREEDY_RATIO_TARGET:.0f}x)"
    )
    console.print(f"largest |Rust greedy - reference IPOPT| on the same chunks: {agreement:.2e} m")
    console.print("Python-API times include the binding's call overhead; `cargo bench` times the Rust alone.")
    if json_out is not None:
        summary = {
            "timings": [asdict(t) for t in timings],
            "reference_over_joint_T4": speedup,
            "joint_over_greedy_T16_all": greedy_ratio,
            "greedy_vs_reference_max_abs_m": agreement,
        }
        json_out.write_text(json.dumps(summary, indent=2))
    return timings
