"""One node process, as the supervisor starts it:
`python -m gadp_stack.stack NODE --profile P --run-dir D [--host H] [--gripper G] [--namespace NS]`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gadp_stack.stack.profile import load_profile
from gadp_stack.stack.registry import BY_NAME, NODE_NAMES


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gadp_stack.stack")
    # `choices`: an unknown node is refused before anything loads, with the valid names listed.
    p.add_argument("node", metavar="NODE", choices=NODE_NAMES, help=f"one of: {', '.join(NODE_NAMES)}")
    p.add_argument("--profile", type=Path, required=True)
    p.add_argument("--host", default="local")
    p.add_argument("--run-dir", type=Path, required=True)
    p.add_argument("--gripper", default=None)
    p.add_argument("--namespace", default=None)
    args, _extra = p.parse_known_args(argv)
    profile = load_profile(args.profile, args.gripper, args.namespace)
    node = BY_NAME[args.node].load()(profile, args.host, args.run_dir)
    return node.serve()


if __name__ == "__main__":
    sys.exit(main())
