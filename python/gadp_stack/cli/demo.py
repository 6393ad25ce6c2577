"""`gadp demo`: the gripper mapping and the safety projection on every shipped gripper."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    demo = subparsers.add_parser(
        "demo", help="gripper mapping and safety projection on every shipped gripper"
    )
    demo.add_argument("--json", action="store_true", help="print the figures as JSON instead of the tables")
    return demo


def run(args: argparse.Namespace) -> int:
    from gadp_stack.experiments import demo

    demo.run(as_json=args.json)
    return 0
