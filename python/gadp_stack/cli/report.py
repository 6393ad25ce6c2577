"""`gadp report`: docs/RESULTS.md from the evaluations' own files."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    rp = subparsers.add_parser("report", help="regenerate the results page from evaluation folders")
    rp.add_argument("folder", type=Path, help="one subfolder per evaluation: episodes.json, command.txt")
    rp.add_argument("--out", type=Path, default=Path("docs/RESULTS.md"))
    rp.add_argument(
        "--check",
        action="store_true",
        help="write nothing: exit 1 when the page differs from what the folder makes",
    )
    return rp


def run(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.results_page import ResultsError, load, render

    err = Console(stderr=True)
    try:
        evaluations = load(args.folder)
    except ResultsError as e:
        err.print(f"[red]refused[/red] {e}", highlight=False)
        return 2
    page = render(evaluations, args.folder.as_posix(), args.out.as_posix(), draw_plots=not args.check)
    if args.check:
        current = args.out.read_text() if args.out.is_file() else None
        if current != page:
            err.print(f"{args.out} differs from what `gadp report {args.folder}` makes", highlight=False)
            return 1
        print(f"{args.out} is up to date ({len(evaluations)} evaluations)")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(page)
    print(f"wrote {args.out} ({len(evaluations)} evaluations)")
    return 0
