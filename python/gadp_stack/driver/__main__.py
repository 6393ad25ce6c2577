"""One driver process, as `gadp driver check` starts it:
`python -m gadp_stack.driver TARGET --profile P --run-dir D [--host H] [--namespace NS]`, where
TARGET names a `Node` subclass called `sim` (`module:Class` or `path/to/file.py:Class`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gadp_stack.driver.target import load_driver_class
from gadp_stack.stack.profile import load_profile


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gadp_stack.driver")
    p.add_argument("target", metavar="TARGET", help="module:Class or path/to/file.py:Class")
    p.add_argument("--profile", type=Path, required=True)
    p.add_argument("--host", default="local")
    p.add_argument("--run-dir", type=Path, required=True)
    p.add_argument("--namespace", default=None)
    args = p.parse_args(argv)
    node = load_driver_class(args.target)(
        load_profile(args.profile, namespace=args.namespace), args.host, args.run_dir
    )
    return node.serve()


if __name__ == "__main__":
    sys.exit(main())
