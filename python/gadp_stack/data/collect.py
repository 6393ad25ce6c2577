"""`gadp collect`: expert demonstrations with the cameras on, written to a zarr dataset."""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from gadp_stack.cell import Observation
from gadp_stack.core import GripperProfile
from gadp_stack.data.dataset import DemoWriter
from gadp_stack.seeds import COLLECTION_SEEDS, check_range
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.expert import run_episode
from gadp_stack.sim.scene import PROCEDURAL_OBJECT, SHAPE_KINDS, ProceduralShape, ShapeRanges

# Demonstration shapes (`--object procedural`): sizes the base gripper's 8 cm jaw takes, at least
# 3 cm tall so that the grasp (at the shape's centre height, never below 2 cm: G0's fingertips
# reach 1 cm below its TCP and keep eps_safe = 1 cm) closes on it.
DEMO_SHAPES = ShapeRanges(
    width_m=(0.03, 0.06), height_m=(0.03, 0.07), length_max_m=0.12, capsule_overhang_m=0.02
)


def demo_shape(seed: int) -> ProceduralShape:
    """The box, cylinder or capsule of a procedural demonstration, from its seed alone (the kind
    cycles with the seed, so every kind is equally represented)."""
    rng = np.random.default_rng([seed, 0x5A4E])
    return ProceduralShape.draw(rng, SHAPE_KINDS[seed % len(SHAPE_KINDS)], DEMO_SHAPES)


def step_record(obs: Observation, action: np.ndarray) -> dict:
    return {
        "point_cloud": obs.point_cloud,
        "point_cloud_self_filtered": obs.point_cloud_self_filtered,
        "wrist_rgb": obs.wrist_rgb,
        "front_rgb": obs.front_rgb,
        "wrist_depth": obs.wrist_depth,
        "state": obs.proprio,
        "action": action,
        "timestamp": obs.time_s,
        "camera_timestamp": obs.camera_time_s,
    }


def collect(
    profile: GripperProfile, episodes: int, out: Path, config: SimConfig, first_seed: int = 0
) -> list[dict]:
    """Records with both point clouds (raw and self-filtered) and the fixed camera's RGB, seeds
    from `COLLECTION_SEEDS`. With the object `procedural`, every episode builds the cell for its
    own `demo_shape` and records the shape's kind as its object (and its sizes)."""
    check_range(first_seed, episodes, COLLECTION_SEEDS, "collection")
    config = replace(config, self_filter=True, front_rgb=True)
    procedural = config.scene.object == PROCEDURAL_OBJECT
    sim = None if procedural else PandaSim(profile, config)
    layout = config.scene.layout()
    writer = DemoWriter(
        out, config.point_count, layout.wrist_size, config.wrist_self_filter, layout.front_size
    )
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
            seed = first_seed + i
            shape = demo_shape(seed) if procedural else None
            if procedural:
                if sim is not None:
                    sim.close()
                sim = PandaSim(profile, replace(config, scene=replace(config.scene, shape=shape)))
            steps: list[dict] = []
            outcome = run_episode(
                sim, seed, on_step=lambda o, a, steps=steps: steps.append(step_record(o, a))
            )
            if shape is not None:
                outcome = {**outcome, "object": shape.kind, "shape": asdict(shape)}
            writer.add_episode(steps, outcome, profile.id)
            outcomes.append(outcome)
            wins = sum(o["success"] for o in outcomes)
            progress.update(task, advance=1, rate=f"success {wins}/{len(outcomes)}")
    return outcomes
