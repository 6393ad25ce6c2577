"""`gadp schema`: the gripper profile JSON schema."""

from __future__ import annotations

import argparse

from gadp_stack.cli.common import write_or_print
from gadp_stack.core import profile_json_schema
from gadp_stack.paths import PROFILE_SCHEMA


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    schema = subparsers.add_parser("schema", help="print the gripper profile JSON schema")
    schema.add_argument("--write", action="store_true", help=f"write it to {PROFILE_SCHEMA}")
    return schema


def run(args: argparse.Namespace) -> int:
    return write_or_print(profile_json_schema(), PROFILE_SCHEMA, args.write)
