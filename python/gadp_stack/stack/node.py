"""What every node process shares: its Zenoh session, liveliness token, heartbeats, clean stop on
SIGTERM/SIGINT, and the command line `python -m gadp_stack.stack.node ROLE ...`."""

from __future__ import annotations

import argparse
import os
import queue
import signal
import sys
import threading
import time
from pathlib import Path

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.bus.session import open_session
from gadp_stack.stack.profile import ResolvedProfile, load_profile


def drain(q: queue.SimpleQueue, timeout_s: float = 0.0) -> list:
    """Everything queued by the Zenoh callbacks, waiting up to `timeout_s` for the first item."""
    items = []
    try:
        items.append(q.get(timeout=timeout_s) if timeout_s > 0 else q.get_nowait())
        while True:
            items.append(q.get_nowait())
    except queue.Empty:
        pass
    return items


class Node:
    """Base of the node processes. Subclasses implement `run()` and poll `self.stopping`."""

    name = "node"

    def __init__(self, profile: ResolvedProfile, host: str, run_dir: Path) -> None:
        self.profile = profile
        self.spec = profile.spec
        self.node_spec = profile.spec.node(self.name)
        self.run_dir = run_dir
        self.keys = Keys(profile.spec.namespace)
        self.stopping = threading.Event()
        self.started = time.monotonic()
        self.seq = 0
        self.profile_id = ""
        self.episode = -1
        self.restarts = int(os.environ.get("GADP_RESTARTS", "0"))
        self.counters: dict[str, int] = {}  # reported in every heartbeat
        self.session = open_session(profile.spec.zenoh[host].for_nodes())
        self._publishers: dict[str, object] = {}
        self._next_beat = 0.0
        self._beat_period = 1.0 / profile.spec.rates.heartbeat_hz

    def announce(self) -> None:
        """Declares the liveliness token: from here on the supervisor counts the node as up."""
        self.token = self.session.liveliness().declare_token(self.keys.alive(self.name))

    def header(self, stamp_ns: int | None = None) -> msg.Header:
        self.seq += 1
        return msg.header(self.name, self.seq, self.profile_id, self.episode, stamp_ns)

    def put(self, key: str, message) -> bytes:
        payload = msg.encode(message)
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._publishers[key] = self.session.declare_publisher(key)
        pub.put(payload)
        return payload

    def beat(self) -> None:
        now = time.monotonic()
        if now >= self._next_beat:
            self._next_beat = now + self._beat_period
            self.put(
                self.keys.heartbeat(self.name),
                msg.Heartbeat(
                    header=self.header(),
                    pid=os.getpid(),
                    uptime_s=now - self.started,
                    restarts=self.restarts,
                    counters=self.counters,
                ),
            )

    def count(self, name: str) -> None:
        self.counters[name] = self.counters.get(name, 0) + 1

    def run(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        try:
            self.session.close()
        except Exception:
            pass


def _role(name: str):
    if name == "sim":
        from gadp_stack.stack.sim_node import SimNode as cls
    elif name == "perception":
        from gadp_stack.stack.perception_node import PerceptionNode as cls
    elif name == "policy":
        from gadp_stack.stack.policy_node import PolicyNode as cls
    elif name == "controller":
        from gadp_stack.stack.controller_node import ControllerNode as cls
    elif name == "recorder":
        from gadp_stack.stack.recorder_node import RecorderNode as cls
    else:
        raise SystemExit(f"unknown node role {name!r}")
    return cls


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="gadp-node")
    p.add_argument("role")
    p.add_argument("--profile", type=Path, required=True)
    p.add_argument("--host", default="local")
    p.add_argument("--run-dir", type=Path, required=True)
    p.add_argument("--gripper", default=None)
    p.add_argument("--namespace", default=None)
    args, _extra = p.parse_known_args(argv)
    profile = load_profile(args.profile, args.gripper, args.namespace)
    node = _role(args.role)(profile, args.host, args.run_dir)

    def stop(*_):
        node.stopping.set()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    try:
        node.run()
    finally:
        node.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
