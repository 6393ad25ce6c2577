"""`gadp run`: start the stack from a launch profile and run episodes."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.console import Console

from gadp_stack import terminal


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    run = subparsers.add_parser("run", help="start the stack from a launch profile and run episodes")
    run.add_argument("profile", type=Path)
    run.add_argument("--episodes", type=int, default=1)
    run.add_argument("--gripper", default=None, help="gripper name or profile path (overrides the profile's)")
    run.add_argument("--host", default=None, help="which host of the profile this is (default: its first)")
    run.add_argument("--namespace", default=None, help="overrides the profile's key namespace")
    run.add_argument("--run-dir", type=Path, default=None)
    run.add_argument(
        "--duration", type=float, default=None, help="hosts without the sim: stop after this many seconds"
    )
    run.add_argument(
        "--json",
        action="store_true",
        help="print outcomes.json instead of the episode table (progress and notes go to stderr)",
    )
    return run


def run(args: argparse.Namespace) -> int:
    from gadp_stack.stack import launch
    from gadp_stack.stack.profile import LaunchProfileError, check_stack_checkpoint, load_profile

    try:
        profile = load_profile(args.profile, args.gripper, args.namespace)
    except LaunchProfileError as e:
        Console(stderr=True).print(f"[red]refused[/red] {e}")
        return 2
    host = args.host or profile.spec.hosts()[0]
    if host not in profile.spec.zenoh:
        Console(stderr=True).print(
            f"[red]refused[/red] --host {host}: the profile defines hosts {sorted(profile.spec.zenoh)}"
        )
        return 2
    if "policy" in profile.spec.nodes_on(host):  # the host that loads the checkpoint checks it first
        try:
            check_stack_checkpoint(profile)
        except LaunchProfileError as e:
            Console(stderr=True).print(f"[red]refused[/red] {e}")
            return 2
    run_dir = args.run_dir or launch.default_run_dir(profile)
    code = launch.run(
        profile,
        host,
        args.episodes,
        run_dir,
        console=terminal.console(stderr=args.json),
        duration_s=args.duration,
        show_table=not args.json,
    )
    if args.json:
        terminal.print_json(json.loads((run_dir / "outcomes.json").read_text()))
    return code
