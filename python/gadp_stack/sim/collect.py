"""`gadp collect`: expert demonstrations with the cameras on, written to a zarr dataset."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from gadp_stack.core import GripperProfile
from gadp_stack.seeds import COLLECTION_SEEDS, check_range
from gadp_stack.sim.dataset import DemoWriter
from gadp_stack.sim.env import Observation, PandaSim, SimConfig
from gadp_stack.sim.expert import run_episode


def step_record(obs: Observation, action: np.ndarray) -> dict:
    return {
        "point_cloud": obs.point_cloud,
        "point_cloud_self_filtered": obs.point_cloud_self_filtered,
        "wrist_rgb": obs.wrist_rgb,
        "wrist_depth": obs.wrist_depth,
        "state": obs.proprio,
        "action": action,
        "timestamp": obs.time_s,
        "camera_timestamp": obs.camera_time_s,
    }


def collect(
    profile: GripperProfile, episodes: int, out: Path, config: SimConfig, first_seed: int = 0
) -> list[dict]:
    """Records with both point clouds (raw and self-filtered), seeds from `COLLECTION_SEEDS`."""
    check_range(first_seed, episodes, COLLECTION_SEEDS, "collection")
    sim = PandaSim(profile, replace(config, self_filter=True))
    writer = DemoWriter(out, config.point_count, config.scene.wrist_size)
    outcomes = []
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeRemainingColumn(),
    )
    with Progress(*columns) as progress:
        task = progress.add_task(f"collect {profile.name} {config.scene.object}", total=episodes, rate="")
        for i in range(episodes):
            steps: list[dict] = []
            outcome = run_episode(
                sim, first_seed + i, on_step=lambda o, a, steps=steps: steps.append(step_record(o, a))
            )
            writer.add_episode(steps, outcome, profile.id)
            outcomes.append(outcome)
            wins = sum(o["success"] for o in outcomes)
            progress.update(task, advance=1, rate=f"success {wins}/{len(outcomes)}")
    return outcomes
