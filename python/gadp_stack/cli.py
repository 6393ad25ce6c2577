"""The `gadp` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from gadp_stack.core import GripperProfile, ProfileError, profile_json_schema
from gadp_stack.paths import BASE_GRIPPER, GRIPPER_DIR, PROFILE_SCHEMA


def _profiles_check(args: argparse.Namespace) -> int:
    console = Console()
    paths: list[Path] = []
    for given in args.paths or [GRIPPER_DIR]:
        given = Path(given)
        paths.extend(sorted(given.glob("*.yaml")) if given.is_dir() else [given])
    if not paths:
        console.print("[red]no profile files found[/red]")
        return 1
    table = Table(title="Gripper profiles")
    for column in ("file", "name", "kind", "TCP m", "jaw m", "fingertip below TCP m", "id"):
        table.add_column(column)
    failures = 0
    for path in paths:
        try:
            p = GripperProfile.load(path)
        except ProfileError as e:
            failures += 1
            table.add_row(str(path), "[red]refused[/red]", "", "", "", "", str(e))
            continue
        table.add_row(
            str(path), p.name, p.kind, f"{p.tcp_length_m:.4f}", f"{p.max_width_m:.4f}", f"{p.fingertip_below_tcp_m:.4f}", p.id
        )
    console.print(table)
    console.print(f"{len(paths) - failures} valid, {failures} refused")
    return 1 if failures else 0


def _schema(args: argparse.Namespace) -> int:
    schema = profile_json_schema()
    if args.write:
        PROFILE_SCHEMA.write_text(schema)
        print(f"wrote {PROFILE_SCHEMA}")
    else:
        sys.stdout.write(schema)
    return 0


def _demo(_: argparse.Namespace) -> int:
    from gadp_stack import demo

    demo.run()
    return 0


def _bench_projection(args: argparse.Namespace) -> int:
    from gadp_stack import bench_projection

    bench_projection.run(Path(args.gripper), args.calls, args.reference_calls, args.seed, args.json)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gadp", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)

    profiles = commands.add_parser("profiles", help="gripper profile tools")
    profiles_commands = profiles.add_subparsers(dest="profiles_command", required=True)
    check = profiles_commands.add_parser("check", help="validate profile files or folders (default: configs/grippers)")
    check.add_argument("paths", nargs="*")
    check.set_defaults(func=_profiles_check)

    schema = commands.add_parser("schema", help="print the gripper profile JSON schema")
    schema.add_argument("--write", action="store_true", help=f"write it to {PROFILE_SCHEMA}")
    schema.set_defaults(func=_schema)

    demo = commands.add_parser("demo", help="gripper mapping and safety projection on every shipped gripper")
    demo.set_defaults(func=_demo)

    bench = commands.add_parser("bench", help="benchmarks")
    bench_commands = bench.add_subparsers(dest="bench_command", required=True)
    projection = bench_commands.add_parser("projection", help="Rust projection vs reference IPOPT and greedy clamp")
    projection.add_argument("--gripper", default=str(BASE_GRIPPER), help="profile file (default G0)")
    projection.add_argument("--calls", type=int, default=2000, help="timed calls per Rust cell")
    projection.add_argument("--reference-calls", type=int, default=50, help="timed calls of the IPOPT reference")
    projection.add_argument("--seed", type=int, default=0)
    projection.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    projection.set_defaults(func=_bench_projection)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
