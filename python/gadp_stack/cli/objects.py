"""`gadp objects list|check|schema`: object profiles (`configs/objects/`), validated by the core."""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

from gadp_stack.cli.common import profile_files, write_or_print
from gadp_stack.core import ObjectError, ObjectProfile, object_json_schema
from gadp_stack.paths import OBJECT_DIR, OBJECT_SCHEMA


@dataclass(frozen=True)
class ValidObject:
    file: str
    name: str
    split: str  # training | evaluation
    size_mm: tuple[float, float, float]  # the extent along body x, y, z before the placement yaw
    description: str
    id: str


@dataclass(frozen=True)
class RefusedObject:
    file: str
    error: str
    field: str | None  # the dotted field the core refused, None when the file could not be read


@dataclass(frozen=True)
class ObjectReport:
    valid: list[ValidObject]
    refused: list[RefusedObject]


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    objects = subparsers.add_parser("objects", help="object profile tools (shape, mass, friction, split)")
    commands = objects.add_subparsers(dest="objects_command", required=True)
    for name, what in (("list", "list the shipped objects"), ("check", "validate object files or folders")):
        sub = commands.add_parser(name, help=f"{what} (default: configs/objects)")
        if name == "check":
            sub.add_argument("paths", nargs="*")
        sub.add_argument("--json", action="store_true", help="print the results as JSON instead of the table")
    schema = commands.add_parser("schema", help="print the object profile JSON schema")
    schema.add_argument("--write", action="store_true", help=f"write it to {OBJECT_SCHEMA}")
    return objects


def check(paths: list[Path]) -> ObjectReport:
    valid, refused = [], []
    for path in paths:
        shown = os.path.relpath(path) if not os.path.relpath(path).startswith("..") else str(path)
        try:
            obj = ObjectProfile.load(path)
        except ObjectError as e:
            refused.append(RefusedObject(shown, str(e), getattr(e, "field", None)))
            continue
        lo, hi = obj.extent_m()
        size = tuple(round(1e3 * (b - a), 1) for a, b in zip(lo, hi, strict=True))
        valid.append(ValidObject(shown, obj.name, obj.split, size, obj.description, obj.id))
    return ObjectReport(valid, refused)


def run(args: argparse.Namespace) -> int:
    from gadp_stack import terminal

    if args.objects_command == "schema":
        return write_or_print(object_json_schema(), OBJECT_SCHEMA, args.write)
    report = check(profile_files(getattr(args, "paths", []), OBJECT_DIR))
    if args.json:
        terminal.print_json(report)
    else:
        console = terminal.console()
        table = terminal.table("Object profiles", ["file", "name", "split", "size mm (x, y, z)", "id"])
        for o in report.valid:
            table.add_row(o.file, o.name, o.split, " x ".join(f"{v:g}" for v in o.size_mm), o.id)
        console.print(table)
        for r in report.refused:
            console.print(f"[red]refused[/red] {r.error}", highlight=False)  # the error names the file
        console.print(f"{len(report.valid)} valid, {len(report.refused)} refused")
    # A refused file is an invalid input: exit 2, as every command's refusal.
    return 2 if report.refused else 0
