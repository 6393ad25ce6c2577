"""`gadp replay`: replay a controller journal and compare the commands byte for byte."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    rp = subparsers.add_parser(
        "replay", help="replay a controller journal; exit 1 unless the commands are byte-identical"
    )
    rp.add_argument("journal", type=Path, help="a run folder or its controller.journal")
    return rp


def run(args: argparse.Namespace) -> int:
    from gadp_stack.stack.replay import replay_journal

    report = replay_journal(args.journal if args.journal.is_file() else args.journal / "controller.journal")
    print(report.summary())
    return 0 if report.identical else 1
