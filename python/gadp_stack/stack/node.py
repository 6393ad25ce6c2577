"""What every node process shares: its Zenoh session, liveliness token, heartbeats and clean stop.
The nodes are listed in `registry.py` and started by `python -m gadp_stack.stack NODE ...`."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections import deque
from pathlib import Path

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.bus.session import open_session
from gadp_stack.stack.profile import ResolvedProfile


class Inbox:
    """Hands received inputs from Zenoh's callback threads to the node's loop, bounded: when
    `depth` items wait, the oldest is dropped (the newest input matters most) and counted as
    `<name>_dropped` in the node's heartbeat."""

    def __init__(self, node: Node, name: str, depth: int) -> None:
        self._node = node
        self._dropped = f"{name}_dropped"
        self._items: deque = deque(maxlen=depth)
        self._ready = threading.Condition()

    def put(self, item) -> None:
        with self._ready:
            if len(self._items) == self._items.maxlen:
                self._node.count(self._dropped)
            self._items.append(item)
            self._ready.notify()

    def drain(self, timeout_s: float = 0.0) -> list:
        """Everything waiting, after waiting up to `timeout_s` for the first item."""
        with self._ready:
            if not self._items and timeout_s > 0:
                self._ready.wait(timeout_s)
            items = list(self._items)
            self._items.clear()
        return items


class Node:
    """Base of the node processes; one process runs one node, through three stages:

    - set-up, `__init__(profile, host, run_dir)`: opens the Zenoh session; a subclass then loads
      what it needs (models, the sim) and declares its subscribers and queryables. Nothing is
      announced yet, so the supervisor does not count a node that is still loading as up.
    - run, `run()`: calls `announce()` first (the liveliness token: from then on the node is up),
      then loops until `self.stopping` is set, calling `beat()` every pass (a node silent for
      6 s is killed and restarted as hung) and publishing with `put()`.
    - stop, `close()`: SIGTERM or SIGINT sets `self.stopping`, `run()` returns, and `close()`
      runs even when `run()` raised; a subclass flushes its files there, then calls this one,
      which closes the session (the token goes with it).

    `name` must be the node's name in the registry: it names the keys and the profile section.
    """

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
        self._counters_lock = threading.Lock()  # callback threads count too
        self.limits = self.node_spec.inputs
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
                    counters=self.counter_totals(),
                ),
            )

    def count(self, name: str) -> None:
        with self._counters_lock:
            self.counters[name] = self.counters.get(name, 0) + 1

    def counter_totals(self) -> dict[str, int]:
        with self._counters_lock:
            return dict(self.counters)

    def inbox(self, name: str) -> Inbox:
        return Inbox(self, name, self.limits.queue_depth)

    def read(self, sample, kind: type):
        """The message in a received sample if it is a valid `kind` within the input size limit,
        else None, counted as `refused:<key>` (a node drops what it cannot read, never fails on it)."""
        key = str(sample.key_expr)
        try:
            m = msg.decode(sample.payload.to_bytes(), key, self.limits.max_message_bytes)
        except msg.SchemaError:
            m = None
        if not isinstance(m, kind):
            self._refused(key)
            return None
        return m

    def request(self, query, kind: type):
        """The JSON request of a query, or None once the query was answered with the reason (too
        large, malformed, of another type) and counted as `refused:<key>`."""
        key = str(query.key_expr)
        payload = query.payload.to_bytes() if query.payload else b""
        try:
            return msg.from_json(payload, kind, key, self.limits.max_message_bytes)
        except msg.SchemaError as e:
            self._refused(key)
            query.reply_err(str(e))
            return None

    def _refused(self, key: str) -> None:
        self.count("refused:" + key.split("/", 2)[-1])  # the key within the namespace

    def serve(self) -> int:
        """A node process's main: runs the node until SIGTERM or SIGINT, then closes it."""

        def stop(*_) -> None:
            self.stopping.set()

        signal.signal(signal.SIGTERM, stop)
        signal.signal(signal.SIGINT, stop)
        try:
            self.run()
        finally:
            self.close()
        return 0

    def run(self) -> None:
        """The node's loop: announce, then work and beat until `self.stopping` is set."""
        raise NotImplementedError

    def close(self) -> None:
        try:
            self.session.close()
        except Exception:
            pass
