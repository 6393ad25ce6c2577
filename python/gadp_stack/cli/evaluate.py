"""`gadp eval`: closed-loop evaluation over grippers x objects x trials."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from gadp_stack import terminal
from gadp_stack.cli.common import add_cell_arg
from gadp_stack.core import PROJECTION_MODES
from gadp_stack.policy.config import METHOD_NAMES, shipped_checkpoint
from gadp_stack.seeds import EVALUATION_SEEDS, VALIDATION_SEEDS

if TYPE_CHECKING:
    from gadp_stack.experiments.spec import EvalSpec


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    ev = subparsers.add_parser("eval", help="closed-loop evaluation over grippers x objects x trials")
    ev.add_argument(
        "--method",
        choices=METHOD_NAMES,
        default=None,
        help="the method to evaluate: its shipped checkpoint unless --checkpoint names one (which must "
        "be of that method); default ours",
    )
    ev.add_argument("--checkpoint", type=Path, default=None, help="default: the method's shipped checkpoint")
    ev.add_argument("--grippers", default="G0,G1,G2,G3,G4,G5", help="names or profile paths, comma-separated")
    ev.add_argument("--objects", default="block,banana")
    ev.add_argument("--trials", type=int, default=20)
    ev.add_argument("--out", type=Path, required=True)
    ev.add_argument("--workers", type=int, default=2)
    ev.add_argument(
        "--ablation",
        default="none",
        help="none | no-mapping | no-projection (mapping on) | "
        "paper-no-projection (mapping and projection off, the paper's row) | no-gstar (an RGB checkpoint) | "
        "paper-mapping (eq. 5 alone: a profile's bent mount neither turned back nor mapped)",
    )
    ev.add_argument(
        "--randomize", action="store_true", help="randomise the object's x, y and yaw over the scene region"
    )
    ev.add_argument("--mode", default="joint", choices=PROJECTION_MODES)
    add_cell_arg(ev)
    ev.add_argument(
        "--seed",
        type=int,
        default=EVALUATION_SEEDS.start,
        help=f"first evaluation seed: {EVALUATION_SEEDS.start}..{EVALUATION_SEEDS.stop - 1} for results, "
        f"{VALIDATION_SEEDS.start}..{VALIDATION_SEEDS.stop - 1} to screen a choice "
        "(`gadp report` refuses those)",
    )
    ev.add_argument("--videos", type=int, default=0, help="write a GIF of the first N trials of every cell")
    _add_build_error_args(ev)
    _add_policy_args(ev)
    _add_run_args(ev)
    return ev


def _add_build_error_args(ev: argparse.ArgumentParser) -> None:
    """Cells built otherwise than the profiles and the projection believe (`BuildErrors`)."""
    ev.add_argument(
        "--calibration-error-mm",
        type=float,
        default=0.0,
        help="build every gripper this much longer than its profile says (policy and projection "
        "keep the profile)",
    )
    ev.add_argument(
        "--table-height-error-mm",
        type=float,
        default=0.0,
        help="put the table's top this much above z = 0, where the projection and the cloud's crop "
        "believe it",
    )
    ev.add_argument(
        "--fingertip-reach-error-mm",
        type=float,
        default=0.0,
        help="build every gripper's fingertips reaching this much lower below the TCP than its "
        "profile says (policy and projection keep the profile)",
    )


def _add_policy_args(ev: argparse.ArgumentParser) -> None:
    """How the policy runs: the projection, the wrist view, the mapping, the jaw."""
    ev.add_argument(
        "--projection-steps",
        type=int,
        default=None,
        help="project after each of the last K DDIM steps (default: the checkpoint's)",
    )
    ev.add_argument(
        "--no-wrist-self-filter",
        action="store_true",
        help="feed GG-CNN the raw wrist depth, the mounted gripper's own pixels in it",
    )
    ev.add_argument(
        "--extended-mapping",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="also map the wrist camera's view and the closed jaw's width to the base gripper's "
        "(beyond the paper's mapping). Default: on wherever it applies (the mapping on, G* read, the "
        "wrist self-filter on); --no-extended-mapping keeps the paper's height and width alone",
    )
    ev.add_argument(
        "--align-jaw",
        action="store_true",
        help="before the jaw closes, turn the tool about its axis to where the object at G*'s centre "
        "is narrowest across the jaw (beyond the paper, whose tool never turns; G* methods only)",
    )
    ev.add_argument(
        "--grasp-descent",
        action="store_true",
        help="before the jaw first closes, lower the open jaw to 3 mm above the safety projection's "
        "floor, the step certified by the projection (beyond the paper; the projection must be on)",
    )
    ev.add_argument(
        "--obstacle",
        action="append",
        default=[],
        metavar="X0,Y0,Z0,X1,Y1,Z1",
        help="a box (cell frame, m) built into every scene as a solid the policy never saw and kept "
        "out of by the safety projection; repeat for more (e.g. a wall between the object and the bin)",
    )
    ev.add_argument(
        "--cap-held-width",
        action="store_true",
        help="while the jaw is closed, the policy reads its width as at most the widest object the "
        "checkpoint's record says it was trained on (beyond the paper; needs the extended mapping)",
    )


def _add_run_args(ev: argparse.ArgumentParser) -> None:
    """Where and how the episodes run, and what is printed."""
    ev.add_argument(
        "--device",
        default="cpu",
        help="where the policy's networks run in each worker: cpu (default: the workers share the "
        "cores), auto, cuda or cuda:N",
    )
    ev.add_argument(
        "--matrix",
        choices=("paper",),
        default=None,
        help="every method of the paper's comparison at the fixed and the randomised pose, one folder "
        "each under --out, and its results page (--out/RESULTS.md); resumable",
    )
    ev.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="run the episodes as tasks on this Ray cluster (e.g. 10.0.0.5:6379, or auto) instead of "
        "--workers local processes",
    )
    ev.add_argument(
        "--json",
        action="store_true",
        help="print the figures per cell as JSON instead of the tables (progress goes to stderr)",
    )


def spec_from(args: argparse.Namespace, device: str) -> EvalSpec:
    """The spec of `gadp eval`'s options (refused, naming the option, when they are wrong)."""
    from gadp_stack.experiments.spec import BuildErrors, EvalSpec

    return EvalSpec(
        checkpoint=args.checkpoint or shipped_checkpoint(args.method or "ours"),
        out=args.out,
        grippers=tuple(args.grippers.split(",")),
        objects=tuple(args.objects.split(",")),
        trials=args.trials,
        first_seed=args.seed,
        randomize=args.randomize,
        method=args.method,
        ablation=args.ablation,
        mode=args.mode,
        projection_steps=args.projection_steps,
        wrist_self_filter=not args.no_wrist_self_filter,
        extended_mapping=args.extended_mapping,
        align_jaw=args.align_jaw,
        grasp_descent=args.grasp_descent,
        cap_held_width=args.cap_held_width,
        obstacles=tuple(args.obstacle),
        errors=BuildErrors(
            tcp_length_m=args.calibration_error_mm / 1e3,
            table_height_m=args.table_height_error_mm / 1e3,
            fingertip_reach_m=args.fingertip_reach_error_mm / 1e3,
        ),
        videos=args.videos,
        device=device,
        workers=args.workers,
        ray_address=args.ray,
        cell=args.cell,
    )


def run(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.evaluate import evaluate, protocol_header
    from gadp_stack.experiments.plots import eval_plots
    from gadp_stack.experiments.records import read_episodes
    from gadp_stack.experiments.report import cell_table, success_table, summarize
    from gadp_stack.experiments.spec import EvaluationError
    from gadp_stack.torch_runtime import device

    err = Console(stderr=True)
    try:
        chosen = str(device(args.device))
    except ValueError as e:
        err.print(f"[red]refused[/red] {e}")
        return 2
    if args.matrix:
        return _run_matrix(args)
    try:
        spec = spec_from(args, chosen)
        with terminal.stdout_to_stderr(args.json):
            evaluate(spec)
    except EvaluationError as e:
        err.print(f"[red]refused[/red] {e}", highlight=False)
        return 2
    protocol, episodes = read_episodes(args.out / "episodes.json")
    plots = eval_plots(episodes, args.out)
    files = [str(args.out / name) for name in ("table.md", "episodes.json")] + [str(p) for p in plots]
    report = summarize(protocol, episodes, list(spec.grippers), list(spec.objects), files)
    if args.json:
        terminal.print_json(report)
        return 0
    console = terminal.console()
    console.print(protocol_header(protocol).strip(), highlight=False)
    console.print(success_table(report))
    console.print(cell_table(report))
    console.print(f"wrote {', '.join(files)}", highlight=False)
    return 0


# What `--matrix` sets for each of its rows itself (or runs at its default): any other value is refused.
MATRIX_SETS = (
    "checkpoint",
    "method",
    "ablation",
    "extended_mapping",
    "randomize",
    "seed",
    "videos",
    "mode",
    "projection_steps",
    "no_wrist_self_filter",
    "align_jaw",
    "grasp_descent",
    "cap_held_width",
    "obstacle",
    "calibration_error_mm",
    "table_height_error_mm",
    "fingertip_reach_error_mm",
    "device",
    "cell",  # the paper's comparison runs in the paper's cell
)


def _run_matrix(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.matrix import PAGE_NAME, run_matrix
    from gadp_stack.experiments.spec import EvaluationError

    err = Console(stderr=True)
    defaults = register(argparse.ArgumentParser().add_subparsers())
    fixed = [
        f"--{name.replace('_', '-')}"
        for name in MATRIX_SETS
        if getattr(args, name) != defaults.get_default(name)
    ]
    if fixed:
        err.print(
            f"[red]refused[/red] --matrix chooses each row's method, ablation, mapping and pose, on "
            f"the default seeds, device and cell: drop {', '.join(fixed)}"
        )
        return 2
    try:
        with terminal.stdout_to_stderr(args.json):
            cells = run_matrix(
                args.matrix,
                args.out,
                args.grippers.split(","),
                args.objects.split(","),
                args.trials,
                args.workers,
                args.ray,
            )
    except EvaluationError as e:
        err.print(f"[red]refused[/red] {e}")
        return 2
    for c in cells:
        err.print(f"{c.folder}: " + (f"skipped, {c.skipped}" if c.skipped else "done"), highlight=False)
    if args.json:
        terminal.print_json(cells)
    elif any(c.skipped is None for c in cells):
        print(f"wrote {args.out / PAGE_NAME}")
    return 0
