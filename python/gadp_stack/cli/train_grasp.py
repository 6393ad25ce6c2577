"""`gadp train-grasp`: train GG-CNN on rendered depth with analytic grasp labels."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    grasp = subparsers.add_parser(
        "train-grasp", help="train GG-CNN on rendered depth with analytic grasp labels"
    )
    grasp.add_argument("--samples", type=int, default=2000)
    grasp.add_argument("--epochs", type=int, default=12)
    grasp.add_argument("--batch", type=int, default=16)
    grasp.add_argument("--seed", type=int, default=0)
    grasp.add_argument("--out", type=Path, default=Path("models/ggcnn/ggcnn.safetensors"))
    return grasp


def run(args: argparse.Namespace) -> int:
    from gadp_stack.training.ggcnn import train

    record = train(args.samples, args.epochs, args.batch, args.seed, args.out)
    print(json.dumps(record, indent=2))
    return 0
