"""`gadp driver check`: drive a robot driver through the driver contract (docs/driver.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gadp_stack import terminal


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from gadp_stack.stack.registry import BY_NAME  # imports nothing of the stack: --help stays light

    emulator = BY_NAME["sim"].target

    driver = subparsers.add_parser("driver", help="robot driver tools")
    commands = driver.add_subparsers(dest="driver_command", required=True)
    check = commands.add_parser(
        "check",
        help="start a driver node and drive it through every clause of the driver contract over Zenoh "
        "(exit 0 all passed, 1 a clause failed, 2 bad input)",
    )
    check.add_argument(
        "--driver",
        default=emulator,
        help="the driver's Node subclass, module:Class or path/to/file.py:Class "
        f"(default the emulator's, {emulator})",
    )
    check.add_argument(
        "--profile",
        type=Path,
        default=Path("configs/profiles/sim.yaml"),
        help="launch profile: the rates, cell, gripper and Zenoh settings the driver runs with",
    )
    check.add_argument("--host", default="local", help="the profile's Zenoh host to run on")
    check.add_argument(
        "--run-dir", type=Path, default=None, help="folder for driver.log (default a new temporary one)"
    )
    check.add_argument("--json", action="store_true", help="print the report as JSON instead of the lines")
    return driver


def run(args: argparse.Namespace) -> int:
    from gadp_stack.driver.check import DriverCheckError, check_driver

    console = terminal.console()

    def show(result) -> None:
        if not args.json:
            verdict = "[green]PASS[/green]" if result.passed else "[red]FAIL[/red]"
            console.print(
                f"{verdict} {result.id} {result.name} ({result.seconds:g} s): {result.detail}",
                highlight=False,
            )

    try:
        with terminal.stdout_to_stderr(args.json):
            report = check_driver(args.driver, args.profile, args.host, args.run_dir, show)
    except DriverCheckError as e:
        print(f"refused {e}", file=sys.stderr)
        return 2
    if args.json:
        terminal.print_json(report)
    else:
        passed = sum(c.passed for c in report.clauses)
        console.print(
            f"{passed}/{len(report.clauses)} clauses passed; driver log in {report.run_dir}/driver.log"
        )
    return 0 if report.passed else 1
