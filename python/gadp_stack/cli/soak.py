"""`gadp soak`: leave the stack running with swaps and kills, and report what it survived."""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path

from gadp_stack import terminal


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    soak = subparsers.add_parser(
        "soak", help="episodes back to back with gripper swaps and node kills; resources and a summary"
    )
    soak.add_argument("profile", type=Path)
    soak.add_argument("--minutes", type=float, default=60.0)
    soak.add_argument("--swap-every", type=float, default=30.0, help="seconds between random gripper swaps")
    soak.add_argument(
        "--kill-every", type=float, default=300.0, help="seconds between SIGKILLs of a random non-sim node"
    )
    soak.add_argument("--out", type=Path, required=True, help="folder for summary.json, events.json, rss.png")
    soak.add_argument("--seed", type=int, default=0, help="seeds the choice of grippers and nodes")
    soak.add_argument("--json", action="store_true", help="print the summary as JSON instead of the table")
    return soak


def run(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.soak import soak

    if not (args.minutes > 0 and args.swap_every > 0 and args.kill_every > 0):
        terminal.console(stderr=True).print(
            "[red]refused[/red] --minutes, --swap-every, --kill-every must be > 0"
        )
        return 2
    with terminal.stdout_to_stderr(args.json):
        summary = soak(args.profile, args.minutes, args.swap_every, args.kill_every, args.out, args.seed)
    if args.json:
        terminal.print_json(asdict(summary))
        return 0
    table = terminal.table(f"Soak, {summary.minutes:g} min ({args.out})", ["figure", "value"])
    for name, value in asdict(summary).items():
        table.add_row(name.replace("_", " "), str(value))
    terminal.console().print(table)
    return 0
