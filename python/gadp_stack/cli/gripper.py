"""`gadp gripper set`: hot-swap the gripper of a running stack."""

from __future__ import annotations

import argparse

from gadp_stack.cli.common import add_running_stack_args


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    gripper = subparsers.add_parser("gripper", help="gripper operations on a running stack")
    commands = gripper.add_subparsers(dest="gripper_command", required=True)
    gset = commands.add_parser(
        "set",
        help="hot-swap the mounted gripper (validated first; applied at the next action boundary, "
        "after the release while the gripper is closed)",
    )
    gset.add_argument("gripper", help="gripper name (G3) or profile path")
    add_running_stack_args(gset, 60.0, "seconds to wait for the swap (a deferred one waits)")
    gset.add_argument(
        "--no-defer",
        dest="defer",
        action="store_false",
        help="refuse the swap while the gripper is closed instead of waiting for the release",
    )
    return gripper


def run(args: argparse.Namespace) -> int:
    from gadp_stack.stack.operator import set_gripper

    return set_gripper(args.gripper, args.profile, args.host, args.namespace, args.timeout, args.defer)
