"""`gadp cells list|check|schema`: cell profiles (`configs/cells/`), validated by the core."""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

from gadp_stack.cli.common import profile_files, write_or_print
from gadp_stack.core import CellError, CellProfile, cell_json_schema
from gadp_stack.paths import CELL_DIR, CELL_SCHEMA


@dataclass(frozen=True)
class ValidCell:
    file: str
    name: str
    arm: str
    description: str
    id: str


@dataclass(frozen=True)
class RefusedCell:
    file: str
    error: str
    field: str | None  # the dotted field the core refused, None when the file could not be read


@dataclass(frozen=True)
class CellReport:
    valid: list[ValidCell]
    refused: list[RefusedCell]


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    cells = subparsers.add_parser(
        "cells", help="cell profile tools (the arm, table, bin, cameras, safety set)"
    )
    commands = cells.add_subparsers(dest="cells_command", required=True)
    for name, what in (("list", "list the shipped cells"), ("check", "validate cell files or folders")):
        sub = commands.add_parser(name, help=f"{what} (default: configs/cells)")
        if name == "check":
            sub.add_argument("paths", nargs="*")
        sub.add_argument("--json", action="store_true", help="print the results as JSON instead of the table")
    schema = commands.add_parser("schema", help="print the cell profile JSON schema")
    schema.add_argument("--write", action="store_true", help=f"write it to {CELL_SCHEMA}")
    return cells


def check(paths: list[Path]) -> CellReport:
    from gadp_stack.cell_profile import spec_of

    valid, refused = [], []
    for path in paths:
        shown = os.path.relpath(path) if not os.path.relpath(path).startswith("..") else str(path)
        try:
            cell = CellProfile.load(path)
        except CellError as e:
            refused.append(RefusedCell(shown, str(e), getattr(e, "field", None)))
            continue
        spec = spec_of(cell)
        valid.append(ValidCell(shown, cell.name, spec.arm.model, spec.description, cell.id))
    return CellReport(valid, refused)


def run(args: argparse.Namespace) -> int:
    from gadp_stack import terminal

    if args.cells_command == "schema":
        return write_or_print(cell_json_schema(), CELL_SCHEMA, args.write)
    report = check(profile_files(getattr(args, "paths", []), CELL_DIR))
    if args.json:
        terminal.print_json(report)
    else:
        console = terminal.console()
        table = terminal.table("Cell profiles", ["file", "name", "arm", "id", "description"])
        for c in report.valid:
            table.add_row(c.file, c.name, c.arm, c.id, c.description)
        console.print(table)
        for r in report.refused:
            console.print(f"[red]refused[/red] {r.error}", highlight=False)  # the error names the file
        console.print(f"{len(report.valid)} valid, {len(report.refused)} refused")
    # A refused file is an invalid input: exit 2, as every command's refusal.
    return 2 if report.refused else 0
