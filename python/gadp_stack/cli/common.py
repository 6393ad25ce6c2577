"""What several commands share: writing a generated file, loading a gripper, the scene options."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gadp_stack.core import CellError, CellProfile, GripperProfile


def write_or_print(text: str, path: Path, write: bool) -> int:
    if write:
        path.write_text(text)
        print(f"wrote {path}")
    else:
        sys.stdout.write(text)
    return 0


def add_running_stack_args(parser: argparse.ArgumentParser, timeout_s: float, timeout_help: str) -> None:
    """The options of an operator command on a running stack: its launch profile, this host, its
    namespace, and how long to wait for the answer."""
    parser.add_argument(
        "--profile",
        type=Path,
        default=Path("configs/profiles/sim.yaml"),
        help="launch profile of the running stack",
    )
    parser.add_argument("--host", default=None)
    parser.add_argument("--namespace", default=None)
    parser.add_argument("--timeout", type=float, default=timeout_s, help=timeout_help)


def profile_files(given: list[str], default_dir: Path) -> list[Path]:
    """The YAML files a `list`/`check` command reads: each file given, each folder's `*.yaml`,
    or `default_dir`'s when none is given."""
    paths: list[Path] = []
    for g in given or [str(default_dir)]:
        p = Path(g)
        paths.extend(sorted(p.glob("*.yaml")) if p.is_dir() else [p])
    return paths


def load_gripper(name_or_path: str) -> GripperProfile:
    from gadp_stack.paths import gripper_profile_path

    return GripperProfile.load(gripper_profile_path(name_or_path))


def load_cell_or_exit(name_or_path: str) -> CellProfile:
    """The cell `--cell` names, or exit 2 with the core's refusal (file, field, value)."""
    from gadp_stack.cell_profile import load_cell

    try:
        return load_cell(name_or_path)
    except CellError as e:
        print(f"refused --cell {name_or_path}: {e}", file=sys.stderr)
        raise SystemExit(2) from None


def add_cell_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--cell", default="panda", help="cell profile: a name under configs/cells/ (default panda) or a path"
    )


def add_scene_args(p: argparse.ArgumentParser, objects: tuple[str, ...] = ("block", "banana")) -> None:
    add_cell_arg(p)
    p.add_argument("--object", default="block", choices=objects)
    p.add_argument("--randomize", action="store_true", help="randomise the object pose from the seed")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")


def sim_config(args: argparse.Namespace, render: bool):
    from gadp_stack.sim.config import SimConfig
    from gadp_stack.sim.scene import PROCEDURAL_OBJECT, ProceduralShape, SceneConfig

    # `gadp collect --object procedural` builds each episode's own shape; this one stands for them.
    shape = ProceduralShape.box(0.04, 0.04, 0.04) if args.object == PROCEDURAL_OBJECT else None

    return SimConfig(
        render=render,
        randomize_start=args.randomize and getattr(args, "randomize_start", False),
        scene=SceneConfig(
            object=args.object,
            randomize_object=args.randomize,
            shape=shape,
            cell=load_cell_or_exit(args.cell),
        ),
    )
