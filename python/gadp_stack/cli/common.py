"""What several commands share: writing a generated file, loading a gripper, the scene options."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gadp_stack.core import GripperProfile


def write_or_print(text: str, path: Path, write: bool) -> int:
    if write:
        path.write_text(text)
        print(f"wrote {path}")
    else:
        sys.stdout.write(text)
    return 0


def load_gripper(name_or_path: str) -> GripperProfile:
    from gadp_stack.paths import gripper_profile_path

    return GripperProfile.load(gripper_profile_path(name_or_path))


def add_scene_args(p: argparse.ArgumentParser, objects: tuple[str, ...] = ("block", "banana")) -> None:
    p.add_argument("--object", default="block", choices=objects)
    p.add_argument("--randomize", action="store_true", help="randomise the object pose from the seed")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")


def sim_config(args: argparse.Namespace, render: bool):
    from gadp_stack.sim.config import SimConfig
    from gadp_stack.sim.scene import PROCEDURAL_OBJECT, ProceduralShape, SceneConfig

    # `gadp collect --object procedural` builds each episode's own shape; this one stands for them.
    shape = ProceduralShape.box(0.04, 0.04, 0.04) if args.object == PROCEDURAL_OBJECT else None

    return SimConfig(
        render=render,
        randomize_start=args.randomize and getattr(args, "randomize_start", False),
        scene=SceneConfig(object=args.object, randomize_object=args.randomize, shape=shape),
    )
