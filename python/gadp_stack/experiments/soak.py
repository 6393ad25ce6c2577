"""`gadp soak`: the stack left running as a user would leave it. Episodes run back to back
(`gadp run` in its own process); an outside Zenoh client swaps to a random shipped gripper every
`swap_every_s` and SIGKILLs a random node other than the sim every `kill_every_s`; every node's
RSS and open file descriptors are sampled from /proc. The summary: episodes and their causes,
swaps (request -> first chunk planned for the new gripper, p50/p95; those that waited for the
gripper to open listed apart), kills and restarts, the arm's command ledger (lost, duplicated),
tracebacks in the node logs, and RSS growth per node after the warm-up."""

from __future__ import annotations

import json
import os
import random
import signal
import statistics
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.bus.session import open_session, query_until_answered
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT
from gadp_stack.stack.profile import check_stack_checkpoint, load_profile

KILLABLE = ("perception", "policy", "controller", "recorder")  # the sim holds the episode's world
# The arm's command ledger (sim heartbeat counters), reported whether or not they ever counted.
LEDGER = ("commands_lost", "commands_duplicated", "commands_reissued", "commands_refused")
SAMPLE_PERIOD_S = 5.0
WARMUP_S = 300.0  # RSS growth is judged after this (or a third of a shorter soak)
FIRST_CHUNK_TIMEOUT_S = 10.0
# The controller's answer: a deferred swap waits for the release (up to about 20 s), and a
# controller just killed answers once it is back.
SWAP_ANSWER_TIMEOUT_S = 60.0
# What a deferred swap waited for (the controller's reply): an open gripper, or the arm high
# enough for the new fingertips.
DEFERRED = ("release", "clearance")


@dataclass(frozen=True)
class Swap:
    at_s: float  # since the soak began
    gripper: str
    ok: bool
    boundary: str  # what it waited for: action or chunk boundary, the release, or the error
    first_chunk_s: float | None  # request -> first chunk planned for the new gripper


@dataclass(frozen=True)
class Kill:
    at_s: float
    node: str
    pid: int


@dataclass
class NodeResources:
    node: str
    samples: list[tuple[float, int, int, int]] = field(default_factory=list)  # at_s, pid, RSS kB, fds

    def growth_pct(self, warmup_s: float) -> float | None:
        """The largest RSS growth of one process of this node from its first sample after its own
        warm-up (a restarted node starts a new process, which warms up again) to its last."""
        growths = []
        for pid in {p for _, p, _, _ in self.samples}:
            born = min(t for t, p, _, _ in self.samples if p == pid)
            rss = [r for t, p, r, _ in self.samples if p == pid and t >= born + warmup_s]
            if len(rss) >= 2 and rss[0] > 0:
                growths.append(100.0 * (rss[-1] - rss[0]) / rss[0])
        return max(growths) if growths else None


@dataclass(frozen=True)
class SoakSummary:
    minutes: float
    episodes: int
    successes: int
    causes: dict[str, int]
    swaps: int
    swaps_failed: int
    swaps_deferred: int  # waited for the release or the clearance
    swap_first_chunk_p50_s: float | None  # swaps that waited for a boundary only
    swap_first_chunk_p95_s: float | None
    kills: int
    restarts: dict[str, int]
    command_ledger: dict[str, int]  # the arm's counters: lost, duplicated, reissued, refused
    tracebacks: int
    rss_growth_pct: dict[str, float | None]
    fds_max: dict[str, int]


class BusClient:
    """The soak's outside client: heartbeats (pids, counters) and the chunks' gripper ids."""

    def __init__(self, spec, host: str) -> None:
        self.keys = Keys(spec.namespace)
        self.session = open_session(spec.zenoh[host])
        self.lock = threading.Lock()
        self.beats: dict[str, msg.Heartbeat] = {}
        self.chunk_profiles: list[tuple[float, str]] = []
        self.session.declare_subscriber(self.keys.heartbeat("*"), self._on_beat)
        self.session.declare_subscriber(self.keys.chunk, self._on_chunk)

    def _on_beat(self, sample) -> None:
        if (b := msg.decode_sample(sample, msg.Heartbeat)) is not None:
            with self.lock:
                self.beats[b.header.node] = b

    def _on_chunk(self, sample) -> None:
        if (c := msg.decode_sample(sample, msg.ActionChunk)) is not None:
            with self.lock:
                self.chunk_profiles.append((time.monotonic(), c.header.profile_id))

    def pid(self, node: str) -> int | None:
        with self.lock:
            b = self.beats.get(node)
        return b.pid if b is not None else None

    def counters(self, node: str) -> dict[str, int]:
        with self.lock:
            b = self.beats.get(node)
        return dict(b.counters) if b is not None else {}

    def swap(self, path: Path) -> tuple[bool, str, float | None]:
        """Asks the controller to mount `path`; returns ok, what it waited for (or the error) and
        the time from the request to the first chunk planned for it."""
        text = path.read_text()
        profile_id = load_gripper_id(text, path)
        t0 = time.monotonic()
        request = msg.to_json(msg.GripperRequest(profile_yaml=text, source=str(path)))
        replies = query_until_answered(self.session, self.keys.gripper_set, request, SWAP_ANSWER_TIMEOUT_S)
        if not replies:
            return False, "no answer", None
        if replies[0].ok is None:
            return False, replies[0].err.payload.to_string(), None
        answer = msg.from_json(replies[0].ok.payload.to_bytes(), msg.GripperSwapped)
        deadline = time.monotonic() + FIRST_CHUNK_TIMEOUT_S
        while time.monotonic() < deadline:
            with self.lock:
                first = next((t for t, p in self.chunk_profiles if t > t0 and p == profile_id), None)
            if first is not None:
                return True, answer.boundary, first - t0
            time.sleep(0.01)
        return True, answer.boundary, None

    def close(self) -> None:
        self.session.close()


def load_gripper_id(text: str, path: Path) -> str:
    from gadp_stack.core import GripperProfile

    return GripperProfile.from_yaml(text, str(path)).id


def stop_stack(stack: subprocess.Popen) -> None:
    """Stops a `gadp run` started in its own session: Ctrl-C (it writes its outcomes), then, past a
    minute, SIGKILL to its whole process group."""
    if stack.poll() is not None:
        return
    stack.send_signal(signal.SIGINT)
    try:
        stack.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(stack.pid, signal.SIGKILL)
        stack.wait()


def _runs_node(pid: int, node: str) -> bool:
    """Whether process `pid` is still `python -m gadp_stack.stack NODE` (a pid can be reused)."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    return b"gadp_stack.stack" in argv and node.encode() in argv


def _proc_sample(pid: int) -> tuple[int, int] | None:
    """RSS (kB) and open file descriptors of a process, from /proc; None once it is gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
        rss = next(int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:"))
        return rss, len(os.listdir(f"/proc/{pid}/fd"))
    except (OSError, StopIteration, ValueError):
        return None


def _p(xs: list[float], q: float) -> float | None:
    if not xs:
        return None
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def soak(
    profile_path: Path,
    minutes: float,
    swap_every_s: float,
    kill_every_s: float,
    out: Path,
    seed: int = 0,
    progress: bool = True,
) -> SoakSummary:
    """Runs the soak and writes `out/summary.json`, `out/events.json` and `out/rss.png`."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    namespace = f"soak-{os.getpid()}-{int(time.time())}"
    launched = load_profile(profile_path, namespace=namespace)
    check_stack_checkpoint(launched)  # a baseline checkpoint: refused here, not as gadp run's exit 2
    spec, profile_gripper = launched.spec, launched.gripper_path
    host = spec.hosts()[0]
    rng = random.Random(seed)
    run_dir = out / "run"
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "run.log", "w")
    stack = subprocess.Popen(
        [sys.executable, "-m", "gadp_stack.cli", "run", str(profile_path), "--episodes", "1000000"]
        + ["--namespace", namespace, "--run-dir", str(run_dir)],
        stdout=log,
        stderr=subprocess.STDOUT,
        cwd=REPO_ROOT,
        start_new_session=True,
    )
    grippers = sorted(GRIPPER_DIR.glob("G*.yaml"))
    resources = {n: NodeResources(n) for n in ("sim", *KILLABLE)}
    swaps: list[Swap] = []
    kills: list[Kill] = []
    client: BusClient | None = None
    try:
        client = BusClient(spec, host)
        deadline = time.monotonic() + spec.startup_timeout_s + 60.0
        while not all(client.pid(n) for n in resources) or not client.chunk_profiles:
            if time.monotonic() > deadline or stack.poll() is not None:
                raise RuntimeError(f"the stack did not come up: see {out / 'run.log'}")
            time.sleep(0.2)
        t_start = time.monotonic()
        end = t_start + 60.0 * minutes
        next_swap, next_kill, next_sample = t_start + swap_every_s, t_start + kill_every_s, t_start
        bar_columns = (
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
        )
        with Progress(*bar_columns, disable=not progress) as bar:
            task = bar.add_task("soak", total=60.0 * minutes, rate="")
            while (now := time.monotonic()) < end:
                if stack.poll() is not None:
                    raise RuntimeError(f"gadp run exited with {stack.returncode}: see {out / 'run.log'}")
                if now >= next_sample:
                    next_sample = now + SAMPLE_PERIOD_S
                    for node, res in resources.items():
                        pid = client.pid(node)
                        got = _proc_sample(pid) if pid else None
                        if got is not None:
                            res.samples.append((now - t_start, pid, *got))
                if now >= next_swap:
                    mounted = swaps[-1].gripper if swaps and swaps[-1].ok else Path(profile_gripper).stem
                    path = rng.choice([g for g in grippers if g.stem != mounted])
                    ok, boundary, first = client.swap(path)
                    swaps.append(Swap(now - t_start, path.stem, ok, boundary, first))
                    next_swap = time.monotonic() + swap_every_s
                if now >= next_kill:
                    node = rng.choice(KILLABLE)
                    pid = client.pid(node)
                    # The pid of a node's last heartbeat: kill it only while it still runs that node
                    # (else it is restarting: try again in a second).
                    if pid is not None and _runs_node(pid, node):
                        os.kill(pid, signal.SIGKILL)
                        kills.append(Kill(now - t_start, node, pid))
                        next_kill = now + kill_every_s
                    else:
                        next_kill = now + 1.0
                bar.update(task, completed=min(now - t_start, 60.0 * minutes), rate=f"{len(swaps)} swaps")
                time.sleep(0.1)
        counters = client.counters("sim")
        ledger = {k: counters.get(k, 0) for k in LEDGER}
    finally:
        stop_stack(stack)
        if client is not None:
            client.close()
        log.close()
    written = run_dir / "outcomes.json"  # missing only if gadp run had to be killed
    outcomes = json.loads(written.read_text()) if written.exists() else {"outcomes": [], "restarts": {}}
    ended = [o for o in outcomes["outcomes"] if o.get("reason") != "interrupted"]
    causes: dict[str, int] = {}
    for o in ended:
        cause = o.get("cause", o.get("reason", "?"))  # an episode the stack failed has only a reason
        causes[cause] = causes.get(cause, 0) + 1
    timed = [
        s.first_chunk_s for s in swaps if s.ok and s.boundary not in DEFERRED and s.first_chunk_s is not None
    ]
    warmup = min(WARMUP_S, 20.0 * minutes)
    tracebacks = sum(
        p.read_text(errors="replace").count("Traceback") for p in (run_dir / "logs").glob("*.log")
    )
    summary = SoakSummary(
        minutes=minutes,
        episodes=len(ended),
        successes=sum(bool(o.get("success")) for o in ended),
        causes=causes,
        swaps=len(swaps),
        swaps_failed=sum(not s.ok for s in swaps),
        swaps_deferred=sum(s.ok and s.boundary in DEFERRED for s in swaps),
        swap_first_chunk_p50_s=statistics.median(timed) if timed else None,
        swap_first_chunk_p95_s=_p(timed, 0.95),
        kills=len(kills),
        restarts=outcomes.get("restarts", {}),
        command_ledger=ledger,
        tracebacks=tracebacks,
        rss_growth_pct={n: r.growth_pct(warmup) for n, r in resources.items()},
        fds_max={n: max((f for *_, f in r.samples), default=0) for n, r in resources.items()},
    )
    (out / "summary.json").write_text(json.dumps(asdict(summary), indent=1))
    events = {
        "swaps": [asdict(s) for s in swaps],
        "kills": [asdict(k) for k in kills],
        "resources": {n: r.samples for n, r in resources.items()},
    }
    (out / "events.json").write_text(json.dumps(events, indent=1))
    from gadp_stack.experiments.plots import rss_over_time

    rss_over_time(
        {n: [(t, rss) for t, _, rss, _ in r.samples] for n, r in resources.items()}, out / "rss.png"
    )
    return summary
