"""`gadp grasp-stability`: the paper's Table I, KL divergence of raw GG-CNN maps vs G* across
objects, grippers and heights (`experiments/grasp_stability.py`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gadp_stack import terminal


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    gs = subparsers.add_parser(
        "grasp-stability", help="Table I: raw GG-CNN maps vs G* across objects, grippers, heights"
    )
    gs.add_argument("--poses", type=int, default=5, help="randomised object poses per condition")
    gs.add_argument("--ggcnn", type=Path, default=Path("models/ggcnn/ggcnn.safetensors"))
    gs.add_argument("--out", type=Path, default=None, help="also write figures.json and maps.png here")
    gs.add_argument("--json", action="store_true", help="print the figures as JSON instead of the table")
    return gs


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def run(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.grasp_stability import as_json, figure, measure
    from gadp_stack.grasp.ggcnn import GraspPredictor

    if args.poses < 1:
        terminal.console(stderr=True).print(f"[red]refused[/red] --poses {args.poses}: expected >= 1")
        return 2
    results, maps = measure(GraspPredictor(args.ggcnn), poses=args.poses)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "figures.json").write_text(json.dumps(as_json(results), indent=1))
        figure(results, maps, args.out / "maps.png")
    if args.json:
        terminal.print_json(as_json(results))
        return 0
    table = terminal.table(
        "KL divergence against the first condition (quality > 0.4); G* present: poses with a disk; "
        "offset: disk centre to the object's pixel centre",
        [
            "condition",
            terminal.number("poses"),
            terminal.number("KL raw"),
            terminal.number("KL G*"),
            terminal.number("G* %"),
            terminal.number("px >= 0.7"),
            terminal.number("offset px"),
        ],
    )
    for r in results:
        table.add_row(
            r.name,
            str(r.poses),
            _fmt(r.kl_raw, ".3f"),
            _fmt(r.kl_gstar, ".3f"),
            f"{r.gstar_present_pct:.0f}",
            f"{r.mean_pixels_above_07:.0f}",
            _fmt(r.mean_disk_offset_px, ".1f"),
        )
    terminal.console().print(table)
    return 0
