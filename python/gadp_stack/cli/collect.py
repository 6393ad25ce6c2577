"""`gadp collect`: record expert demonstrations to a zarr dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from gadp_stack.cli.common import add_scene_args, load_gripper, sim_config


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    collect = subparsers.add_parser(
        "collect",
        help="record expert demonstrations to a zarr dataset (`--object procedural`: a box, cylinder or "
        "capsule drawn from each episode's seed)",
    )
    collect.add_argument("--gripper", default="G0")
    collect.add_argument("--episodes", type=int, default=59)
    collect.add_argument("--out", type=Path, required=True)
    collect.add_argument(
        "--no-randomize-start",
        dest="randomize_start",
        action="store_false",
        help="with --randomize: start every episode at the home pose (default: a random offset)",
    )
    add_scene_args(collect, objects=("block", "banana", "procedural"))
    return collect


def run(args: argparse.Namespace) -> int:
    from gadp_stack.data.collect import collect

    outcomes = collect(
        load_gripper(args.gripper), args.episodes, args.out, sim_config(args, render=True), args.seed
    )
    wins = sum(o["success"] for o in outcomes)
    print(f"wrote {len(outcomes)} episodes ({wins} successful) to {args.out}")
    return 0
