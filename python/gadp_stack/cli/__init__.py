"""The `gadp` command line."""

from __future__ import annotations

import argparse

from gadp_stack.cli import (
    bench,
    collect,
    demo,
    evaluate,
    export,
    export_checkpoint,
    grasp_stability,
    gripper,
    launch_schema,
    profiles,
    replay,
    report,
    run,
    schema,
    sim,
    soak,
    train,
    train_grasp,
    view,
)

# One module per command, in `gadp --help` order: its `register(subparsers)` adds the command's
# parser and returns it, its `run(args)` handles it and returns the exit code.
COMMANDS = (
    profiles,
    schema,
    launch_schema,
    demo,
    sim,
    collect,
    train_grasp,
    grasp_stability,
    train,
    export_checkpoint,
    export,
    evaluate,
    report,
    run,
    gripper,
    replay,
    view,
    soak,
    bench,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gadp", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(subparsers).set_defaults(func=command.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)
