"""`gadp bench projection`: the Rust projection against the reference's per-step IPOPT projection
and against the greedy clamp, timed in one run on the same inputs."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rich.table import Table

from gadp_stack import terminal
from gadp_stack.core import GripperProfile, Projector, SafetyConstraints
from gadp_stack.experiments.reference_projection import reference_project_z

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


@dataclass(frozen=True)
class ProjectionBench:
    """The figures of one run, as `--json` prints them (the per-call samples are drawn, not printed)."""

    gripper: str
    timings: list[Timing]
    reference_over_joint_T4: float
    joint_over_greedy_T16_all: float
    greedy_vs_reference_max_abs_m: float


def _time_calls(fn: Callable[[int], object], calls: int) -> list[float]:
    """Every call's time in microseconds, sorted."""
    samples = []
    for i in range(calls):
        t0 = time.perf_counter_ns()
        fn(i)
        samples.append((time.perf_counter_ns() - t0) / 1e3)
    return sorted(samples)


def _timing(method: str, horizon: int, constraints: str, samples: list[float]) -> Timing:
    p99 = samples[min(len(samples) - 1, int(0.99 * len(samples)))]
    return Timing(method, horizon, constraints, statistics.median(samples), p99, len(samples))


def _chunks(rng: np.random.Generator, horizon: int, count: int) -> np.ndarray:
    """Chunks that descend towards the table, as a policy does before a grasp."""
    xy = rng.uniform(-0.02, 0.02, size=(count, horizon, 2))
    z = rng.uniform(-0.04, 0.0, size=(count, horizon, 1))
    return np.concatenate([xy, z], axis=2)


def measure(
    profile_path: Path, calls: int, reference_calls: int, seed: int
) -> tuple[ProjectionBench, dict[str, dict[str, list[float]]]]:
    """The figures, and every call's time in microseconds by horizon, then method and constraints."""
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
    samples_us: dict[str, dict[str, list[float]]] = {}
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
        panel = samples_us[f"T = {horizon}"] = {}
        for (method, family), projector in projectors.items():
            samples = _time_calls(lambda i, p=projector, c=chunks: p.project(start, c[i]), calls)
            timings.append(_timing(method, horizon, family, samples))
            panel[f"{method}, {family}"] = samples
        n_ref = reference_calls if horizon <= 16 else max(3, reference_calls // 10)
        samples = _time_calls(lambda i, c=chunks: reference_project_z(start[2], c[i, :, 2], floor), n_ref)
        timings.append(_timing("reference-ipopt", horizon, "table", samples))
        panel["reference-ipopt, table"] = samples
        for i in range(min(n_ref, 20)):
            greedy, _ = projectors[("greedy", "table")].project(start, chunks[i])
            ref = reference_project_z(start[2], chunks[i, :, 2], floor)
            agreement = max(agreement, float(np.max(np.abs(greedy[:, 2] - ref))))

    def lookup(method: str, horizon: int, family: str) -> float:
        return next(
            t.median_us for t in timings if (t.method, t.horizon, t.constraints) == (method, horizon, family)
        )

    bench = ProjectionBench(
        gripper=profile.name,
        timings=timings,
        reference_over_joint_T4=lookup("reference-ipopt", 4, "table") / lookup("joint", 4, "table"),
        joint_over_greedy_T16_all=lookup("joint", 16, "all") / lookup("greedy", 16, "all"),
        greedy_vs_reference_max_abs_m=agreement,
    )
    return bench, samples_us


def report_table(bench: ProjectionBench) -> Table:
    calls = max(t.calls for t in bench.timings)
    table = terminal.table(
        f"Projection per call ({bench.gripper}, up to {calls} calls per cell, Python API)",
        [
            "method",
            terminal.number("T"),
            "constraints",
            terminal.number("median us"),
            terminal.number("p99 us"),
        ],
    )
    for t in bench.timings:
        table.add_row(t.method, str(t.horizon), t.constraints, f"{t.median_us:.1f}", f"{t.p99_us:.1f}")
    return table


def summary_lines(bench: ProjectionBench) -> list[str]:
    return [
        f"reference IPOPT / Rust joint at T=4 (table): {bench.reference_over_joint_T4:.0f}x "
        f"(target >= {REFERENCE_SPEEDUP_TARGET:.0f}x)",
        f"Rust joint / Rust greedy at T=16 (every family): {bench.joint_over_greedy_T16_all:.2f}x "
        f"(target <= {GREEDY_RATIO_TARGET:.0f}x)",
        "largest |Rust greedy - reference IPOPT| on the same chunks: "
        f"{bench.greedy_vs_reference_max_abs_m:.2e} m",
        "Python-API times include the binding's call overhead; `cargo bench` times the Rust alone.",
    ]


def run(
    profile_path: Path, calls: int, reference_calls: int, seed: int, as_json: bool, out: Path | None
) -> ProjectionBench:
    """Prints the table (or, `as_json`, the figures); `out` also gets figures.json and latency_cdf.png."""
    bench, samples_us = measure(profile_path, calls, reference_calls, seed)
    if as_json:
        terminal.print_json(bench)
    else:
        console = terminal.console()
        console.print(report_table(bench))
        for line in summary_lines(bench):
            console.print(line, highlight=False)
    if out is not None:
        from gadp_stack.experiments.plots import write_bench_figures

        written = write_bench_figures(out, bench, samples_us, "us per call")
        terminal.console(stderr=True).print(f"wrote {', '.join(map(str, written))}", highlight=False)
    return bench
