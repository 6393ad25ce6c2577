"""`gadp launch-schema`: the launch profile JSON schema."""

from __future__ import annotations

import argparse
import json

from gadp_stack.cli.common import write_or_print


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    launch_schema = subparsers.add_parser("launch-schema", help="print the launch profile JSON schema")
    launch_schema.add_argument(
        "--write", action="store_true", help="write it to configs/schema/launch-profile.schema.json"
    )
    return launch_schema


def run(args: argparse.Namespace) -> int:
    from gadp_stack.paths import LAUNCH_SCHEMA
    from gadp_stack.stack.profile import json_schema

    return write_or_print(
        json.dumps(json_schema(), indent=2, sort_keys=True) + "\n", LAUNCH_SCHEMA, args.write
    )
