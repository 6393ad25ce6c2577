"""`gadp view RUN_DIR`: open a run's rerun recording in the rerun viewer, or serve it to a browser."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from urllib.parse import quote


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    view = subparsers.add_parser(
        "view", help="open a run's rerun recording (point cloud, G*, chunks, fingertip, swaps)"
    )
    view.add_argument("run_dir", type=Path, help="a `gadp run` folder (or an .rrd file)")
    view.add_argument("--web", action="store_true", help="serve the web viewer instead of a native window")
    view.add_argument("--port", type=int, default=9090, help="with --web: the web viewer's HTTP port")
    view.add_argument("--grpc-port", type=int, default=9877, help="with --web: the recording's gRPC port")
    view.add_argument("--bind", default="127.0.0.1", help="with --web: the address to listen on")
    return view


def recordings(path: Path) -> list[Path]:
    """The .rrd files of a run folder (a restarted recorder writes recording-N.rrd beside the
    first), or the file itself."""
    if path.is_file():
        return [path]
    return sorted(path.glob("recording*.rrd"))


def viewer_command(args: argparse.Namespace, files: list[Path]) -> list[str]:
    rerun = str(Path(sys.executable).parent / "rerun")  # the rerun-sdk wheel's viewer
    if not args.web:
        return [rerun, *map(str, files)]
    return [
        rerun,
        "--serve-web",
        "--web-viewer-port",
        str(args.port),
        "--port",
        str(args.grpc_port),
        "--bind",
        args.bind,
        *map(str, files),
    ]


def _url_host(bind: str) -> str:
    """The host a browser reaches a server bound to `bind` at: a wildcard bind is served on every
    address, the loopback included (browsers refuse 0.0.0.0 as a destination); an IPv6 address is
    bracketed."""
    host = {"0.0.0.0": "127.0.0.1", "::": "::1", "": "127.0.0.1"}.get(bind, bind)
    return f"[{host}]" if ":" in host else host


def web_viewer_url(args: argparse.Namespace) -> str:
    """The web viewer's page with the recording's gRPC proxy as its `url`: without it the viewer
    opens on its welcome screen, connected to nothing. (From another machine: the host's name in
    place of the loopback, in both.)"""
    host = _url_host(args.bind)
    proxy = quote(f"rerun+http://{host}:{args.grpc_port}/proxy", safe="")
    return f"http://{host}:{args.port}/?url={proxy}"


def run(args: argparse.Namespace) -> int:
    files = recordings(args.run_dir)
    if not files:
        print(f"refused: {args.run_dir}: no recording*.rrd (was record.rerun off?)", file=sys.stderr)
        return 2
    if args.web:
        print(f"web viewer: {web_viewer_url(args)} (Ctrl-C stops it)", file=sys.stderr, flush=True)
    command = viewer_command(args, files)
    os.execv(command[0], command)  # the viewer takes over this process (and its Ctrl-C)
