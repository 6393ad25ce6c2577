"""The launcher/supervisor behind `gadp run`: starts this host's nodes as child processes, watches
their exits, liveliness tokens and heartbeats, restarts them per the profile's restart policy,
drives the episodes (on the host that runs the sim), and shuts everything down on Ctrl-C."""

from __future__ import annotations

import ctypes
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console
from rich.table import Table

from gadp_stack import terminal
from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.bus.session import open_session
from gadp_stack.stack.profile import ResolvedProfile
from gadp_stack.stack.registry import CRITICAL

# A node that announced itself and then sent no heartbeat for this long is hung: it is killed
# and restarted like a crashed one.
HUNG_AFTER_S = 6.0
# Children get SIGTERM first, SIGKILL after this.
STOP_GRACE_S = 5.0
PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL("libc.so.6", use_errno=True)  # loaded here: a forked child must not dlopen


def _die_with_parent() -> None:
    """Runs in the child before exec: the kernel sends it SIGTERM if the supervisor dies, so no
    node outlives it, even after a kill -9 of the supervisor."""
    _LIBC.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


@dataclass
class Child:
    name: str
    proc: subprocess.Popen | None = None
    restarts: int = 0  # in all (a restarted node reads it from GADP_RESTARTS)
    restart_times: list[float] = field(default_factory=list)  # monotonic, the budget's window
    next_start: float = 0.0
    failed: bool = False
    done: bool = False  # exited and, by its policy, stays down
    started_at: float = 0.0


class Supervisor:
    def __init__(
        self, profile: ResolvedProfile, host: str, run_dir: Path, console: Console | None = None
    ) -> None:
        self.profile = profile
        self.spec = profile.spec
        self.host = host
        self.run_dir = run_dir
        self.console = console or Console()
        self.keys = Keys(self.spec.namespace)
        # nodes_on keeps the registry's order, which is the start order
        self.children = {n: Child(n) for n in self.spec.nodes_on(host)}
        self.stop_requested = threading.Event()
        self.alive: set[str] = set()
        self.beats: dict[str, float] = {}
        self.ends: dict[int, msg.EpisodeEnd] = {}
        self.status: msg.ControllerStatus | None = None
        self.log: list[str] = []
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "logs").mkdir(exist_ok=True)
        self.session = open_session(self.spec.zenoh[host])
        s = self.session
        s.liveliness().declare_subscriber(self.keys.alive_all, self._on_alive, history=True)
        s.declare_subscriber(self.keys.heartbeat("*"), self._on_beat)
        s.declare_subscriber(self.keys.episode_end, self._on_end)
        s.declare_subscriber(self.keys.controller_status, self._on_status)

    # -- bus callbacks -----------------------------------------------------------------------
    def _on_alive(self, sample) -> None:
        node = str(sample.key_expr).rsplit("/", 1)[-1]
        if sample.kind == sample.kind.PUT:
            self.alive.add(node)
            self.beats[node] = time.monotonic()
        else:
            self.alive.discard(node)

    def _on_beat(self, sample) -> None:
        self.beats[str(sample.key_expr).rsplit("/", 1)[-1]] = time.monotonic()

    def _on_end(self, sample) -> None:
        if (m := msg.decode_sample(sample, msg.EpisodeEnd)) is not None:
            self.ends[m.header.episode] = m

    def _on_status(self, sample) -> None:
        if (m := msg.decode_sample(sample, msg.ControllerStatus)) is not None:
            self.status = m

    # -- processes ---------------------------------------------------------------------------
    def note(self, text: str) -> None:
        line = f"[{time.strftime('%H:%M:%S')}] {text}"
        self.log.append(line)
        self.console.print(line, highlight=False)

    def _start(self, c: Child) -> None:
        spec = self.spec.node(c.name)
        env = {
            **os.environ,
            **spec.env,
            "GADP_RESTARTS": str(c.restarts),
            "OMP_NUM_THREADS": str(spec.threads),
            "PYTHONUNBUFFERED": "1",
        }
        cmd = [
            sys.executable,
            "-m",
            "gadp_stack.stack",
            c.name,
            "--profile",
            str(self.profile.source),
            "--host",
            self.host,
            "--run-dir",
            str(self.run_dir),
            "--gripper",
            str(self.profile.gripper_path),
            "--namespace",
            self.spec.namespace,
            *spec.args,
        ]
        log = open(self.run_dir / "logs" / f"{c.name}.log", "ab")
        c.proc = subprocess.Popen(
            cmd,
            env=env,  # the profile's env, the thread count and the restart count reach the node
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            preexec_fn=_die_with_parent,
            start_new_session=True,
        )
        log.close()
        c.started_at = time.monotonic()
        self.beats.pop(c.name, None)

    def start_all(self) -> None:
        for c in self.children.values():
            self._start(c)
            self.note(f"started {c.name} (pid {c.proc.pid})")

    def supervise(self) -> None:
        """One pass: restart exited or hung children per their policy."""
        now = time.monotonic()
        for c in self.children.values():
            if c.failed or c.done or c.proc is None:
                if c.proc is None and not (c.failed or c.done) and now >= c.next_start:
                    self._start(c)
                    self.note(f"restarted {c.name} (pid {c.proc.pid}, restart {c.restarts})")
                continue
            code = c.proc.poll()
            beat = self.beats.get(c.name)
            silent = (
                now - beat > HUNG_AFTER_S
                if beat is not None
                else now - c.started_at > self.spec.startup_timeout_s
            )
            if code is None and silent:
                self.note(f"{c.name} sent no heartbeat for {now - (beat or c.started_at):.1f} s: killing it")
                c.proc.kill()
                code = c.proc.wait()
            if code is None:
                continue
            restart = self.spec.node(c.name).restart
            failure = code != 0
            self.note(f"{c.name} exited with {'signal ' + str(-code) if code < 0 else 'code ' + str(code)}")
            c.proc = None
            wanted = restart.policy == "always" or (restart.policy == "on-failure" and failure)
            c.restart_times = [t for t in c.restart_times if t > now - restart.window_s]
            recent = len(c.restart_times)
            if wanted and recent < restart.max_restarts:
                c.next_start = now + min(restart.backoff_s * 2**recent, restart.max_backoff_s)
                c.restarts += 1
                c.restart_times.append(now)
            elif wanted or failure:
                c.failed = True
                self.note(
                    f"{c.name} will not be restarted ({recent}/{restart.max_restarts} restarts used "
                    f"in {restart.window_s:g} s)"
                )
            else:
                c.done = True

    def critical_failure(self) -> str | None:
        for name in CRITICAL:
            if name in self.children and self.children[name].failed:
                return name
        return None

    def wait_until_up(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        want = set(self.spec.nodes_on(self.host))
        everyone = {n for h in self.spec.hosts() for n in self.spec.nodes_on(h)}
        while time.monotonic() < deadline and not self.stop_requested.is_set():
            self.supervise()
            if self.critical_failure():
                return False
            if everyone <= self.alive or (want <= self.alive and "sim" not in want):
                return True
            time.sleep(0.1)
        missing = sorted(everyone - self.alive)
        self.note(f"not up after {timeout_s:.0f} s: {', '.join(missing)}")
        return False

    def shutdown(self) -> None:
        for c in self.children.values():
            if c.proc is not None and c.proc.poll() is None:
                c.proc.terminate()
        deadline = time.monotonic() + STOP_GRACE_S
        for c in self.children.values():
            if c.proc is None:
                continue
            try:
                c.proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                c.proc.kill()
                c.proc.wait()
        try:
            self.session.close()
        except Exception:
            pass

    # -- episodes ----------------------------------------------------------------------------
    def _clamped(self) -> tuple[int, int]:
        """Commands the controller's final check has changed so far: those that started where
        their certified chunk planned them (the arm would not have run the chunk as certified: 0
        when all is well), and the others (the arm re-based after a contact, stale drops)."""
        s = self.status
        return (s.clamped_on_plan, s.clamped - s.clamped_on_plan) if s is not None else (0, 0)

    def run_episode(self, k: int, seed: int, on_progress=None) -> dict:
        """Starts episode `k` and waits for its end: the sim's outcome, or a failure with its reason
        (the sim never started it, a critical node failed, the sim restarted, the timeout)."""
        ep = self.spec.episode
        req = msg.EpisodeRequest(
            episode=k, seed=seed, object=ep.object, randomize=ep.randomize, max_actions=ep.max_actions
        )
        started = time.monotonic()

        def failed(reason: str) -> dict:
            return {
                "episode": k,
                "seed": seed,
                "success": False,
                "reason": reason,
                "wall_s": time.monotonic() - started,
            }

        while True:
            replies = list(self.session.get(self.keys.episode_start, payload=msg.to_json(req), timeout=10.0))
            if any(r.ok is not None for r in replies):
                break
            if self.stop_requested.is_set() or time.monotonic() - started > ep.timeout_s:
                return failed("sim did not start the episode")
            self.supervise()
            time.sleep(0.5)
        sim = self.children.get("sim")
        sim_restarts = sim.restarts if sim else 0
        clamped_before = self._clamped()
        while not self.stop_requested.is_set():
            self.supervise()
            if (bad := self.critical_failure()) is not None:
                return failed(f"{bad} failed")
            if sim is not None and sim.restarts != sim_restarts:  # the cell and its episode are gone
                return failed("sim restarted")
            if (
                k in self.ends and self.ends[k].reason != "superseded"
            ):  # superseded: a retried start replaced it
                end = self.ends[k]
                return {
                    "episode": k,
                    **json.loads(end.outcome_json),
                    "reason": end.reason,
                    # A controller restarted mid-episode counts from 0 again: never below 0.
                    "changed_after_projection": max(0, self._clamped()[0] - clamped_before[0]),
                    "clamped_off_plan": max(0, self._clamped()[1] - clamped_before[1]),
                    "wall_s": time.monotonic() - started,
                }
            if time.monotonic() - started > ep.timeout_s:
                return failed("timeout")
            if on_progress:
                on_progress(self)
            time.sleep(0.05)
        return failed("interrupted")


def outcome_table(outcomes: list[dict]) -> Table:
    t = terminal.table(
        "Episodes (contacts: collisions counted by the sim; changed: certified commands the "
        "controller's final check changed, 0 when all is well; gap: the closest a fingertip came "
        "to the table)",
        [
            terminal.number("ep"),
            "gripper",
            "object",
            "outcome",
            terminal.number("actions"),
            terminal.number("contacts"),
            terminal.number("changed"),
            terminal.number("gap mm"),
            terminal.number("wall s"),
        ],
    )
    for o in outcomes:
        clearance = o.get("min_clearance_m")
        reason = o.get("reason", "")
        t.add_row(
            str(o["episode"]),
            str(o.get("gripper", "")),
            str(o.get("object", "")),
            reason if o.get("success") else f"[red]{reason or 'failed'}[/red]",
            str(o.get("actions", "")),
            str(o.get("collisions", "")),
            str(o.get("changed_after_projection", "")),
            f"{clearance * 1e3:.1f}" if isinstance(clearance, float) else "",
            f"{o.get('wall_s', 0):.1f}",
        )
    return t
