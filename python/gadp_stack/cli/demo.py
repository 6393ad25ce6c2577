"""`gadp demo`: the gripper mapping and the safety projection on every shipped gripper."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    return subparsers.add_parser(
        "demo", help="gripper mapping and safety projection on every shipped gripper"
    )


def run(_: argparse.Namespace) -> int:
    from gadp_stack import demo

    demo.run()
    return 0
