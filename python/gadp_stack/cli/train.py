"""`gadp train`: train the policy on `gadp collect` datasets (resumes)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

from gadp_stack.policy.config import MAP_POOLS, METHOD_NAMES


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    train = subparsers.add_parser("train", help="train the policy on a `gadp collect` dataset (resumes)")
    train.add_argument(
        "--data",
        type=Path,
        nargs="+",
        required=True,
        help="one or more `gadp collect` zarr datasets or LeRobot datasets (v3.0, read with LeRobot in "
        ".venv-lerobot; features by name: docs/policy.md)",
    )
    train.add_argument(
        "--self-filter", action="store_true", help="train on the point cloud without the robot's own points"
    )
    train.add_argument("--preset", default="cpu", choices=("cpu", "paper"), help="network sizes")
    train.add_argument(
        "--method",
        default="ours",
        choices=METHOD_NAMES,
        help="inputs and switches: ours (G*, mapping, projection), ours-no-gstar (wrist RGB), "
        "dp3 (point cloud and proprio only), dp (wrist and fixed-camera RGB; both without mapping "
        "and projection)",
    )
    train.add_argument(
        "--map-pool",
        choices=MAP_POOLS,
        default=None,
        help="how the image encoders pool (default: the preset's)",
    )
    train.add_argument(
        "--cloud-shift-mm",
        type=float,
        default=None,
        help="shift each training sample's point clouds by up to this much in x and y "
        "(default: the preset's)",
    )
    train.add_argument("--steps", type=int, default=3000)
    train.add_argument("--batch", type=int, default=64)
    train.add_argument("--lr", type=float, default=3e-4)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--out", type=Path, default=None, help="default: the method's shipped checkpoint")
    train.add_argument(
        "--overwrite",
        action="store_true",
        help="start afresh: replace an existing --out checkpoint and discard a run's saved state there "
        "(without it, only an unfinished run resumes)",
    )
    train.add_argument(
        "--device", default="auto", help="auto (a CUDA device when present), cpu, cuda or cuda:N"
    )
    train.add_argument(
        "--no-mixed-precision",
        dest="mixed_precision",
        action="store_false",
        help="on CUDA, train in float32 instead of bfloat16 autocast",
    )
    return train


def run(args: argparse.Namespace) -> int:
    # glibc returns large activation buffers to the OS every step and re-faults them; keeping them
    # made training 1.8-2.7x faster on this project's cpu preset (measured on a 2-core host). The
    # allocator reads these only at start-up.
    if os.environ.get("MALLOC_MMAP_MAX_") is None:
        env = {**os.environ, "MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(1 << 40)}
        os.execve(sys.executable, [sys.executable, "-m", "gadp_stack.cli", *sys.argv[1:]], env)
    from gadp_stack.policy.config import method_config, shipped_checkpoint
    from gadp_stack.torch_runtime import device
    from gadp_stack.training.distributed import from_environment
    from gadp_stack.training.policy import TrainConfig, TrainingRefused, train

    try:
        chosen = device(args.device)
    except ValueError as e:
        print(f"refused: {e}", file=sys.stderr)
        return 2
    command = "gadp " + " ".join(sys.argv[1:])
    cfg = method_config(args.method, args.preset)
    changes = {"self_filter": args.self_filter}
    if args.map_pool is not None:
        changes["map_pool"] = args.map_pool
    if args.cloud_shift_mm is not None:
        changes["cloud_shift_m"] = args.cloud_shift_mm / 1000.0
    try:
        cfg = dataclasses.replace(cfg, **changes)
    except ValueError as e:
        print(f"refused: {e}", file=sys.stderr)
        return 2
    try:
        training = TrainConfig(
            data=tuple(args.data),
            out=args.out or shipped_checkpoint(args.method),
            steps=args.steps,
            batch=args.batch,
            lr=args.lr,
            seed=args.seed,
            command=command,
            mixed_precision=args.mixed_precision,
            fresh=args.overwrite,
        )
        record = train(cfg, training, device=chosen)
    except TrainingRefused as e:
        print(f"refused: {e}", file=sys.stderr)
        return 2
    if from_environment().main:  # under torchrun, the main rank speaks for the run
        print(json.dumps(record, indent=2))
    return 0
