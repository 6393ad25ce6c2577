"""The `gadp` command line."""

from __future__ import annotations

import argparse
import importlib
import sys

# One module per command, in `gadp --help` order: its `register(subparsers)` adds the command's
# parser and returns it, its `run(args)` handles it and returns the exit code. A module is imported
# only when its command runs (or for `gadp --help`), so an operator command such as `gadp gripper
# set` does not pay for the imports of the evaluation's tables or the emulator's.
COMMANDS: dict[str, str] = {
    "profiles": "profiles",
    "cells": "cells",
    "objects": "objects",
    "schema": "schema",
    "launch-schema": "launch_schema",
    "demo": "demo",
    "sim": "sim",
    "collect": "collect",
    "train-grasp": "train_grasp",
    "grasp-stability": "grasp_stability",
    "train": "train",
    "export-checkpoint": "export_checkpoint",
    "export": "export",
    "eval": "evaluate",
    "report": "report",
    "run": "run",
    "gripper": "gripper",
    "obstacles": "obstacles",
    "driver": "driver",
    "replay": "replay",
    "view": "view",
    "soak": "soak",
    "bench": "bench",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser for every command, or only for `command` when it names one."""
    parser = argparse.ArgumentParser(prog="gadp", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    names = [command] if command in COMMANDS else list(COMMANDS)
    for name in names:
        module = importlib.import_module(f"gadp_stack.cli.{COMMANDS[name]}")
        module.register(subparsers).set_defaults(func=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(argv[0] if argv else None).parse_args(argv)
    return args.func(args)
