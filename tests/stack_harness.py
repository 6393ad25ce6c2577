"""Drives a real stack for the end-to-end tests: `gadp run` as a child process, a Zenoh session
of the test's own that watches the bus, and helpers to wait for bus conditions."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import zenoh

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.paths import REPO_ROOT

SIM_PROFILE = REPO_ROOT / "configs" / "profiles" / "sim.yaml"
GADP = [sys.executable, "-m", "gadp_stack.cli"]
# A swap is deferred until the release while the gripper is closed (about 19 s into an episode on
# a loaded machine), so `gadp gripper set` is given its own timeout and a test more than that.
SWAP_TIMEOUT_S = 60.0
CLI_START_S = 30.0  # the CLI's interpreter start and session, on a loaded machine
# The nodes' default input limit (launch profile `inputs.max_message_bytes`): the watch refuses
# what they refuse, so a fuzzed oversized message never counts as traffic.
MAX_MESSAGE_BYTES = 4 * 2**20


class BusWatch:
    """Every schema message on `gadp/<ns>/**` with its receipt time, plus liveliness."""

    def __init__(self, namespace: str, config: zenoh.Config | None = None) -> None:
        self.keys = Keys(namespace)
        self.session = zenoh.open(config or zenoh.Config())
        self.lock = threading.Lock()
        self.messages: list[tuple[float, str, object]] = []
        self.alive: set[str] = set()
        self.session.declare_subscriber(self.keys.all, self._on)
        self.session.liveliness().declare_subscriber(self.keys.alive_all, self._on_alive, history=True)

    def _on(self, sample) -> None:
        try:
            m = msg.decode(sample.payload.to_bytes(), max_bytes=MAX_MESSAGE_BYTES)
        except msg.SchemaError:
            return
        with self.lock:
            self.messages.append((time.monotonic(), str(sample.key_expr), m))

    def _on_alive(self, sample) -> None:
        node = str(sample.key_expr).rsplit("/", 1)[-1]
        with self.lock:
            (self.alive.add if sample.kind == sample.kind.PUT else self.alive.discard)(node)

    def of(self, kind: type, since: float = 0.0) -> list:
        with self.lock:
            return [m for t, _, m in self.messages if isinstance(m, kind) and t >= since]

    def wait_for(self, predicate, timeout_s: float, what: str):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            got = predicate()
            if got:
                return got
            time.sleep(0.05)
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")

    def pid_of(self, node: str, since: float = 0.0) -> int:
        beats = [b for b in self.of(msg.Heartbeat, since) if b.header.node == node]
        return beats[-1].pid

    def close(self) -> None:
        self.session.close()


def new_namespace(tag: str) -> str:
    return f"test-{tag}-{uuid.uuid4().hex[:8]}"


def start_run(namespace: str, run_dir: Path, *extra: str, profile: Path = SIM_PROFILE) -> subprocess.Popen:
    return subprocess.Popen(
        [*GADP, "run", str(profile), "--namespace", namespace, "--run-dir", str(run_dir), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=REPO_ROOT,
        start_new_session=True,
    )


def stop_run(proc: subprocess.Popen, timeout_s: float = 20.0) -> str:
    """SIGINT (Ctrl-C) to the launcher, then its output; SIGKILL to its group if it does not stop."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        raise AssertionError(f"gadp run did not stop within {timeout_s} s of Ctrl-C:\n{out}") from None
    return out


def pid_exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True
