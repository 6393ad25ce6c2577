"""`gadp export`: a `gadp collect` dataset in another project's format."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console
from rich.markup import escape


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    export = subparsers.add_parser("export", help="write a `gadp collect` dataset in another format")
    formats = export.add_subparsers(dest="format", required=True)
    lerobot = formats.add_parser(
        "lerobot",
        help="a LeRobot dataset (codebase v3.0: parquet frames with the point clouds and wrist depth, "
        "episode metadata, stats, AV1 videos of the cameras), which `gadp train --data` reads",
    )
    lerobot.add_argument("dataset", type=Path, help="a `gadp collect` zarr dataset")
    lerobot.add_argument("out", type=Path, help="the LeRobot dataset's folder (must not exist)")
    return export


def run(args: argparse.Namespace) -> int:
    from gadp_stack.data.lerobot_export import LeRobotExportError, export_lerobot

    try:
        info = export_lerobot(args.dataset, args.out)
    except LeRobotExportError as e:
        Console(stderr=True).print(f"[red]refused[/red] {escape(str(e))}", highlight=False)
        return 2
    except OSError as e:  # a file it could not read or write (OUT under a file, no permission, disk full)
        Console(stderr=True).print(f"[red]failed[/red] {escape(str(e))}", highlight=False)
        return 2
    except KeyboardInterrupt:
        Console(stderr=True).print(
            f"interrupted: nothing written at {escape(str(args.out))}", highlight=False
        )
        return 130
    cameras = [k for k, f in info["features"].items() if f["dtype"] == "video"]
    print(
        f"wrote {args.out}: LeRobot {info['codebase_version']}, {info['total_episodes']} episodes, "
        f"{info['total_frames']} frames at {info['fps']} fps, videos {', '.join(cameras) or 'none'}"
    )
    return 0
