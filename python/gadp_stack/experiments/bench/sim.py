"""`gadp bench sim`: real-time factor of the emulator with both cameras at 5 Hz (and without
cameras, in the same run), and the time of a live gripper swap."""

from __future__ import annotations

import statistics
import time

from rich.console import Console
from rich.table import Table

from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.sim.env import PandaSim, SimConfig
from gadp_stack.sim.expert import run_episode


def _rtf(sim: PandaSim, episodes: int) -> float:
    sim_time = wall = 0.0
    for seed in range(episodes):
        t0 = time.perf_counter()
        run_episode(sim, seed)
        wall += time.perf_counter() - t0
        sim_time += sim.data.time
    return sim_time / wall


def run(episodes: int, swaps: int) -> dict:
    console = Console()
    g0 = GripperProfile.load(GRIPPER_DIR / "G0.yaml")
    with_cameras = PandaSim(g0, SimConfig(render=True))
    rtf_cameras = _rtf(with_cameras, episodes)
    rtf_plain = _rtf(PandaSim(g0, SimConfig(render=False)), episodes)
    profiles = [GripperProfile.load(p) for p in sorted(GRIPPER_DIR.glob("G*.yaml"))]
    swap_s = []
    for i in range(swaps):
        t0 = time.perf_counter()
        with_cameras.swap_gripper(profiles[(i + 1) % len(profiles)])
        swap_s.append(time.perf_counter() - t0)
    table = Table(title=f"Emulator speed ({episodes} expert episodes each, G0, block)")
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_row("real-time factor, front depth + wrist RGB-D at 5 Hz, point cloud", f"{rtf_cameras:.1f}x")
    table.add_row("real-time factor, no cameras", f"{rtf_plain:.1f}x")
    table.add_row(
        f"gripper swap with cameras (median of {swaps})", f"{1e3 * statistics.median(swap_s):.0f} ms"
    )
    table.add_row("gripper swap, slowest", f"{1e3 * max(swap_s):.0f} ms")
    console.print(table)
    return {
        "rtf_cameras": rtf_cameras,
        "rtf_no_cameras": rtf_plain,
        "swap_median_s": statistics.median(swap_s),
        "swap_max_s": max(swap_s),
    }
