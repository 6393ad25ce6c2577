"""`gadp export-checkpoint`: the EMA weights of an unfinished training run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    export = subparsers.add_parser(
        "export-checkpoint", help="write the EMA weights of an unfinished run's saved state"
    )
    export.add_argument("state", type=Path, help="the run's *.train-state.pt")
    export.add_argument("--out", type=Path, required=True)
    return export


def run(args: argparse.Namespace) -> int:
    from gadp_stack.training.policy import export_checkpoint

    record = export_checkpoint(args.state, args.out, "gadp " + " ".join(sys.argv[1:]))
    print(f"wrote {args.out}: step {record['steps']} of {record['steps_planned']}")
    return 0
