"""`gadp profiles check`: validate gripper profile files."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console
from rich.table import Table

from gadp_stack.core import GripperProfile, ProfileError
from gadp_stack.paths import GRIPPER_DIR


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    profiles = subparsers.add_parser("profiles", help="gripper profile tools")
    commands = profiles.add_subparsers(dest="profiles_command", required=True)
    check = commands.add_parser("check", help="validate profile files or folders (default: configs/grippers)")
    check.add_argument("paths", nargs="*")
    return profiles


def run(args: argparse.Namespace) -> int:
    console = Console()
    paths: list[Path] = []
    for given in args.paths or [GRIPPER_DIR]:
        given = Path(given)
        paths.extend(sorted(given.glob("*.yaml")) if given.is_dir() else [given])
    if not paths:
        console.print("[red]no profile files found[/red]")
        return 1
    table = Table(title="Gripper profiles")
    for column in ("file", "name", "kind", "TCP m", "jaw m", "fingertip below TCP m", "id"):
        table.add_column(column)
    failures = 0
    for path in paths:
        try:
            p = GripperProfile.load(path)
        except ProfileError as e:
            failures += 1
            table.add_row(str(path), "[red]refused[/red]", "", "", "", "", str(e))
            continue
        table.add_row(
            str(path),
            p.name,
            p.kind,
            f"{p.tcp_length_m:.4f}",
            f"{p.max_width_m:.4f}",
            f"{p.fingertip_below_tcp_m:.4f}",
            p.id,
        )
    console.print(table)
    console.print(f"{len(paths) - failures} valid, {failures} refused")
    return 1 if failures else 0
