"""`gadp sim check` and `gadp sim expert`: the MuJoCo emulator."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

from rich.table import Table

from gadp_stack import terminal
from gadp_stack.cli.common import add_scene_args, load_gripper, sim_config
from gadp_stack.core import ProfileError


@dataclass(frozen=True)
class CheckedQuantity:
    quantity: str
    profile_m: float
    measured_m: float
    error_m: float
    ok: bool


@dataclass(frozen=True)
class GripperCheck:
    """A gripper built from its profile, measured in the emulator; `error` when it was refused."""

    given: str
    gripper: str | None
    tolerance_m: float | None
    quantities: list[CheckedQuantity]
    error: str | None = None


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    sim = subparsers.add_parser("sim", help="the MuJoCo emulator")
    commands = sim.add_subparsers(dest="sim_command", required=True)
    check = commands.add_parser(
        "check", help="measure grippers (or a cell, --cell) built from profiles against the profiles"
    )
    check.add_argument("profiles", nargs="*", help="gripper names (G3) or profile paths")
    check.add_argument(
        "--cell",
        default=None,
        help="also check a cell profile (name under configs/cells/ or path), G0 mounted",
    )
    check.add_argument(
        "--object",
        action="append",
        default=[],
        help="also check an object profile (name under configs/objects/ or path) in the cell that --cell "
        "names (default panda; with --object, --cell names where, it is not checked itself): it "
        "builds, rests where put, fits the bin, a shipped jaw takes it; repeatable",
    )
    check.add_argument(
        "--target-box",
        action="store_true",
        help="with --cell: also the arm's reach of every corner of the controller's target box",
    )
    check.add_argument("--json", action="store_true", help="print the measurements as JSON instead of tables")
    expert = commands.add_parser("expert", help="success rate of the scripted expert")
    expert.add_argument("--gripper", default="G0")
    expert.add_argument("--episodes", type=int, default=50)
    expert.add_argument("--json", type=Path, default=None, help="write every episode's outcome")
    add_scene_args(expert)
    return sim


def check_gripper(given: str) -> GripperCheck:
    from gadp_stack.sim.check import measure
    from gadp_stack.sim.grippers import GripperBuildError
    from gadp_stack.sim.motion import MountUnreachableError

    try:
        profile = load_gripper(given)
        measured = measure(profile)
    except (ProfileError, GripperBuildError, MountUnreachableError) as e:
        return GripperCheck(given, None, None, [], error=str(e))
    tolerance = json.loads(profile.to_json())["calibration"]["tolerance_m"]
    quantities = [
        CheckedQuantity(m.quantity, m.profile_m, m.measured_m, m.error_m, m.within(tolerance))
        for m in measured
    ]
    return GripperCheck(given, profile.name, tolerance, quantities)


def check_table(check: GripperCheck) -> Table:
    table = terminal.table(
        f"{check.gripper} ({check.given}), tolerance {check.tolerance_m * 1e3:.2f} mm",
        [
            "quantity",
            terminal.number("profile mm"),
            terminal.number("measured mm"),
            terminal.number("error mm"),
            "verdict",
        ],
    )
    for q in check.quantities:
        table.add_row(
            q.quantity,
            f"{q.profile_m * 1e3:.2f}",
            f"{q.measured_m * 1e3:.2f}",
            f"{q.error_m * 1e3:+.2f}",
            "ok" if q.ok else "[red]MISMATCH[/red]",
        )
    return table


def _check_cell(given: str, as_json: bool, target_box: bool) -> int:
    from gadp_stack.cli.common import load_cell_or_exit
    from gadp_stack.sim.cell_check import check_cell

    rows = check_cell(load_cell_or_exit(given), target_box=target_box)
    if as_json:
        terminal.print_json(rows)
    else:
        table = terminal.table(f"cell {given}", ["check", "profile / demanded", "built", "verdict"])
        for r in rows:
            table.add_row(r.quantity, r.expected, r.measured, "ok" if r.ok else "[red]MISMATCH[/red]")
        terminal.console().print(table)
    return 0 if all(r.ok for r in rows) else 1


def _check_objects(given: list[str], cell_given: str | None, as_json: bool) -> int:
    from gadp_stack.cli.common import load_cell_or_exit
    from gadp_stack.core import ObjectError
    from gadp_stack.object_profile import load_object
    from gadp_stack.sim.object_check import check_object

    cell = load_cell_or_exit(cell_given or "panda")
    try:
        objects = [(load_object(g), g) for g in given]
    except ObjectError as e:
        terminal.console(stderr=True).print(f"[red]refused[/red] {e}", highlight=False)
        return 2
    checks = [check_object(obj, g, cell) for obj, g in objects]
    if as_json:
        terminal.print_json(checks)
    else:
        console = terminal.console()
        for c in checks:
            table = terminal.table(
                f"object {c.object} in {c.cell}", ["check", "demanded", "built", "verdict"]
            )
            for r in c.checks:
                table.add_row(r.quantity, r.expected, r.measured, "ok" if r.ok else "[red]FAILED[/red]")
            for j in c.jaws:
                wide = j.opens_mm <= j.section_mm
                why = "opens too little" if wide else "closes too wide"
                verdict = "takes it" if j.fits else f"[yellow]{why}: left out[/yellow]"
                demanded = f"opens > {j.section_mm:g}, closes < {j.section_mm:g} mm"
                table.add_row(f"{j.gripper}'s jaw", demanded, f"{j.closes_mm:g}..{j.opens_mm:g} mm", verdict)
            console.print(table)
    return 0 if all(c.ok for c in checks) else 1


def _check(args: argparse.Namespace) -> int:
    if not args.profiles and args.cell is None and not args.object:
        terminal.console(stderr=True).print(
            "[red]refused[/red] name gripper profiles, --cell or --object (any of them)"
        )
        return 2
    if args.target_box and args.cell is None:
        terminal.console(stderr=True).print(
            "[red]refused[/red] --target-box checks a cell: name one with --cell"
        )
        return 2
    if args.object:
        if args.json and (args.profiles or args.target_box):
            terminal.console(stderr=True).print(
                "[red]refused[/red] --json prints one document: check one at a time"
            )
            return 2
        code = _check_objects(args.object, args.cell, args.json)
        if not args.profiles and not args.target_box:
            return code
        return max(code, _check(argparse.Namespace(**{**vars(args), "object": []})))
    if args.json and args.profiles and args.cell is not None:
        terminal.console(stderr=True).print(
            "[red]refused[/red] --json prints one document: check one at a time"
        )
        return 2
    cell_code = _check_cell(args.cell, args.json, args.target_box) if args.cell is not None else 0
    if not args.profiles:
        return cell_code
    checks = [check_gripper(given) for given in args.profiles]
    if args.json:
        terminal.print_json(checks)
    else:
        console = terminal.console()
        for c in checks:
            console.print(f"[red]refused[/red] {c.error}" if c.error else check_table(c))
    return max(cell_code, 1 if any(c.error or not all(q.ok for q in c.quantities) for c in checks) else 0)


def _expert(args: argparse.Namespace) -> int:
    from gadp_stack.sim.env import PandaSim
    from gadp_stack.sim.expert import run_episode

    sim = PandaSim(load_gripper(args.gripper), sim_config(args, render=False))
    outcomes = [run_episode(sim, args.seed + i) for i in range(args.episodes)]
    wins = sum(o["success"] for o in outcomes)
    pose = "randomised" if args.randomize else "fixed"
    print(
        f"expert with {sim.profile.name} on the {args.object} ({pose} pose): "
        f"{wins}/{len(outcomes)} = {100 * wins / len(outcomes):.1f}% success"
    )
    if args.json:
        args.json.write_text(json.dumps(outcomes, indent=1))
    return 0


def run(args: argparse.Namespace) -> int:
    return {"check": _check, "expert": _expert}[args.sim_command](args)
