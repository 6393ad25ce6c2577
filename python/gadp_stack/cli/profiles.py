"""`gadp profiles check`: validate gripper profile files."""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

from rich.table import Table

from gadp_stack import terminal
from gadp_stack.core import GripperProfile, ProfileError
from gadp_stack.paths import GRIPPER_DIR


@dataclass(frozen=True)
class ValidProfile:
    file: str
    name: str
    kind: str
    tcp_length_m: float
    max_width_m: float
    fingertip_below_tcp_m: float
    mount: Mount
    id: str


@dataclass(frozen=True)
class Mount:
    """The profile's mount (zeros: straight)."""

    clock_deg: float
    tilt_deg: float
    offset_m: tuple[float, float]

    def shown(self) -> str:
        """`c90 t15 o30,0`: clocked 90 degrees, tilted 15, off axis by (30, 0) mm; `-`: straight."""
        parts = [
            f"c{self.clock_deg:g}" if self.clock_deg else "",
            f"t{self.tilt_deg:g}" if self.tilt_deg else "",
            f"o{1e3 * self.offset_m[0]:g},{1e3 * self.offset_m[1]:g}" if any(self.offset_m) else "",
        ]
        return " ".join(p for p in parts if p) or "-"


@dataclass(frozen=True)
class RefusedProfile:
    file: str
    error: str


@dataclass(frozen=True)
class CheckReport:
    valid: list[ValidProfile]
    refused: list[RefusedProfile]


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    profiles = subparsers.add_parser("profiles", help="gripper profile tools")
    commands = profiles.add_subparsers(dest="profiles_command", required=True)
    check = commands.add_parser("check", help="validate profile files or folders (default: configs/grippers)")
    check.add_argument("paths", nargs="*")
    check.add_argument("--json", action="store_true", help="print the results as JSON instead of the table")
    return profiles


def _shown(path: Path) -> str:
    """Relative to the working folder when inside it: absolute paths would fill the column."""
    relative = os.path.relpath(path)
    return str(path) if relative.startswith("..") else relative


def check(paths: list[Path]) -> CheckReport:
    valid, refused = [], []
    for path in paths:
        try:
            p = GripperProfile.load(path)
        except ProfileError as e:
            refused.append(RefusedProfile(_shown(path), str(e)))
            continue
        valid.append(
            ValidProfile(
                _shown(path),
                p.name,
                p.kind,
                p.tcp_length_m,
                p.max_width_m,
                p.fingertip_below_tcp_m,
                Mount(p.mount_clock_deg, p.mount_tilt_deg, p.mount_offset_m),
                p.id,
            )
        )
    return CheckReport(valid, refused)


def report_table(report: CheckReport) -> Table:
    """Files relative to the folder they share, named in the title: full paths would take the row.
    The mount column only when a profile is mounted bent (80 columns hold no more)."""
    folder = os.path.commonpath([Path(p.file).parent for p in report.valid]) if report.valid else "."
    bent = any(p.mount.shown() != "-" for p in report.valid)
    legend = "; mount: clocked c, tilted t degrees, off axis o x,y mm" if bent else ""
    table = terminal.table(
        f"Gripper profiles in {folder} (tip: the fingertip's reach below the TCP{legend})",
        [
            "file",
            "kind",
            terminal.number("TCP mm"),
            terminal.number("jaw mm"),
            terminal.number("tip mm"),
            *(["mount"] if bent else []),
            "id",
        ],
    )
    for p in report.valid:
        table.add_row(
            os.path.relpath(p.file, folder),
            p.kind,
            f"{1e3 * p.tcp_length_m:.1f}",
            f"{1e3 * p.max_width_m:.1f}",
            f"{1e3 * p.fingertip_below_tcp_m:.1f}",
            *([p.mount.shown()] if bent else []),
            p.id,
        )
    return table


def run(args: argparse.Namespace) -> int:
    console = terminal.console()
    paths: list[Path] = []
    for given in args.paths or [GRIPPER_DIR]:
        given = Path(given)
        paths.extend(sorted(given.glob("*.yaml")) if given.is_dir() else [given])
    if not paths:
        console.print("[red]no profile files found[/red]")
        return 1
    report = check(paths)
    if args.json:
        terminal.print_json(report)
    else:
        console.print(report_table(report))
        for r in report.refused:
            console.print(f"[red]refused[/red] {r.error}", highlight=False)  # the error names the file
        console.print(f"{len(report.valid)} valid, {len(report.refused)} refused")
    return 1 if report.refused else 0
