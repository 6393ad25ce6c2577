"""`gadp sim check` and `gadp sim expert`: the MuJoCo emulator."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.console import Console
from rich.table import Table

from gadp_stack.cli.common import add_scene_args, load_gripper, sim_config
from gadp_stack.core import ProfileError


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    sim = subparsers.add_parser("sim", help="the MuJoCo emulator")
    commands = sim.add_subparsers(dest="sim_command", required=True)
    check = commands.add_parser("check", help="measure grippers built from profiles against the profiles")
    check.add_argument("profiles", nargs="+", help="gripper names (G3) or profile paths")
    expert = commands.add_parser("expert", help="success rate of the scripted expert")
    expert.add_argument("--gripper", default="G0")
    expert.add_argument("--episodes", type=int, default=50)
    expert.add_argument("--json", type=Path, default=None, help="write every episode's outcome")
    add_scene_args(expert)
    return sim


def _check(args: argparse.Namespace) -> int:
    from gadp_stack.sim.check import measure
    from gadp_stack.sim.grippers import GripperBuildError

    console = Console()
    failed = 0
    for given in args.profiles:
        try:
            profile = load_gripper(given)
            measured = measure(profile)
        except (ProfileError, GripperBuildError) as e:
            console.print(f"[red]refused[/red] {e}")
            failed += 1
            continue
        tolerance = json.loads(profile.to_json())["calibration"]["tolerance_m"]
        table = Table(title=f"{profile.name} ({given}), tolerance {tolerance * 1e3:.2f} mm")
        for column in ("quantity", "profile m", "measured m", "difference mm", "verdict"):
            table.add_column(column)
        for m in measured:
            ok = abs(m.error_m) <= tolerance
            failed += not ok
            table.add_row(
                m.quantity,
                f"{m.profile_m:.5f}",
                f"{m.measured_m:.5f}",
                f"{m.error_m * 1e3:+.2f}",
                "ok" if ok else "[red]MISMATCH[/red]",
            )
        console.print(table)
    return 1 if failed else 0


def _expert(args: argparse.Namespace) -> int:
    from gadp_stack.sim.env import PandaSim
    from gadp_stack.sim.expert import run_episode

    sim = PandaSim(load_gripper(args.gripper), sim_config(args, render=False))
    outcomes = [run_episode(sim, args.seed + i) for i in range(args.episodes)]
    wins = sum(o["success"] for o in outcomes)
    pose = "randomised" if args.randomize else "fixed"
    print(
        f"expert with {sim.profile.name} on the {args.object} ({pose} pose): "
        f"{wins}/{len(outcomes)} = {100 * wins / len(outcomes):.1f}% success"
    )
    if args.json:
        args.json.write_text(json.dumps(outcomes, indent=1))
    return 0


def run(args: argparse.Namespace) -> int:
    return {"check": _check, "expert": _expert}[args.sim_command](args)
