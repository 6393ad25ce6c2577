"""`gadp obstacles add|remove|clear`: keep-out boxes of a running stack, at run time."""

from __future__ import annotations

import argparse

from gadp_stack.cli.common import add_running_stack_args


def _corner(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected x,y,z (m)") from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r}: expected three numbers x,y,z (m)")
    return values


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    obstacles = subparsers.add_parser(
        "obstacles",
        help="run-time keep-out boxes of a running stack (the projection keeps the hand out of them "
        "from the next chunk, the controller's final check from the next command)",
    )
    commands = obstacles.add_subparsers(dest="obstacles_command", required=True)
    add = commands.add_parser("add", help="add a box (or replace the one of that name)")
    add.add_argument("name", help="1-64 letters, digits, '_', '-' or '.'")
    add.add_argument(
        "--min", dest="min_m", type=_corner, required=True, metavar="X,Y,Z", help="lower corner (m)"
    )
    add.add_argument(
        "--max", dest="max_m", type=_corner, required=True, metavar="X,Y,Z", help="upper corner (m)"
    )
    remove = commands.add_parser("remove", help="remove a box by name")
    remove.add_argument("name")
    clear = commands.add_parser("clear", help="remove every run-time box")
    for command in (add, remove, clear):
        add_running_stack_args(command, 10.0, "seconds to wait for the controller")
    return obstacles


def run(args: argparse.Namespace) -> int:
    from gadp_stack.bus import messages as msg
    from gadp_stack.stack.operator import set_obstacles

    op = args.obstacles_command
    request = msg.ObstacleRequest(
        op=op,
        name=getattr(args, "name", ""),
        min_m=getattr(args, "min_m", None),
        max_m=getattr(args, "max_m", None),
    )
    return set_obstacles(request, args.profile, args.host, args.namespace, args.timeout)
