"""`gadp bench stack`: the stack's messaging overhead beside raw Zenoh, measured in one run under
the same load. While `gadp run` executes episodes, a raw Zenoh ping-pong between two other
processes sends payloads the size of an observation out and a chunk back. Reported, p50/p99:
* stack: observation published by perception -> chunk received by the controller, minus the
  policy's planning time and the time the observation waited for the arm to finish its chunk
  (what remains is two one-way hops, what the ping-pong round trip also crosses);
* raw: the ping-pong round trip;
* the controller's tick jitter (tick-to-tick interval minus the period)."""

from __future__ import annotations

import statistics
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from rich.table import Table

from gadp_stack import terminal
from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import read_records
from gadp_stack.bus.session import open_session
from gadp_stack.bus.settings import ZenohSettings
from gadp_stack.paths import REPO_ROOT
from gadp_stack.stack.controller_node import JOURNAL_NAME

OBS_BYTES = 34_000  # points (512 x 3 float32) + G* (84 x 84 float32) + header
CHUNK_BYTES = 600
PING_HZ = 20.0
STACK_PATH = "stack obs -> chunk, minus compute"
RAW_PATH = "raw Zenoh ping-pong (34 kB out, 0.6 kB back)"


@dataclass(frozen=True)
class PathLatency:
    path: str
    samples: int
    p50_ms: float | None  # None: no samples
    p99_ms: float | None


@dataclass(frozen=True)
class StackBench:
    episodes: int
    paths: list[PathLatency]
    p99_ratio: float | None  # stack overhead p99 / raw Zenoh p99; None without both


def _pct(xs: list[float]) -> tuple[float, float]:
    s = sorted(xs)
    return statistics.median(s), s[min(len(s) - 1, int(0.99 * len(s)))]


def pong(namespace: str) -> None:
    """Echo side of the raw ping-pong (its own process): answers every ping with a chunk-sized pong."""
    s = open_session(ZenohSettings())  # the stack's own transport settings
    back = s.declare_publisher(f"bench/{namespace}/pong")
    reply = bytes(CHUNK_BYTES)
    s.declare_subscriber(
        f"bench/{namespace}/ping", lambda sample: back.put(sample.payload.to_bytes()[:8] + reply)
    )
    while True:
        time.sleep(1.0)


def ping(namespace: str, stop: threading.Event, rtts: list[float]) -> None:
    s = open_session(ZenohSettings())  # the stack's own transport settings
    got: dict[int, float] = {}
    s.declare_subscriber(
        f"bench/{namespace}/pong",
        lambda sample: got.__setitem__(
            int.from_bytes(sample.payload.to_bytes()[:8], "little"), time.perf_counter()
        ),
    )
    out = s.declare_publisher(f"bench/{namespace}/ping")
    body = bytes(OBS_BYTES - 8)
    sent: dict[int, float] = {}
    time.sleep(1.0)
    k = 0
    while not stop.is_set():
        sent[k] = time.perf_counter()
        out.put(k.to_bytes(8, "little") + body)
        k += 1
        time.sleep(1.0 / PING_HZ)
    time.sleep(0.2)
    rtts.extend(got[i] - sent[i] for i in sent if i in got)
    s.close()


def stack_figures(run_dir: Path, tick_period_s: float) -> dict:
    overhead, jitter, compute, wait = [], [], [], []
    last_tick = None
    for kind, mono, wall_ns, payload in read_records(run_dir / JOURNAL_NAME):
        if kind == "chunk":
            c = msg.decode(payload)
            overhead.append((wall_ns - c.obs_stamp_ns) / 1e9 - c.compute_s - c.wait_s)
            compute.append(c.compute_s)
            wait.append(c.wait_s)
        elif kind == "tick":
            if last_tick is not None:
                jitter.append(abs(mono - last_tick - tick_period_s))
            last_tick = mono
    return {"overhead_s": overhead, "jitter_s": jitter, "compute_s": compute, "wait_s": wait}


def summarize(episodes: int, samples_s: dict[str, list[float]]) -> StackBench:
    paths = []
    for name, xs in samples_s.items():
        p50, p99 = _pct(xs) if xs else (None, None)
        paths.append(
            PathLatency(name, len(xs), None if p50 is None else p50 * 1e3, None if p99 is None else p99 * 1e3)
        )
    by_path = {p.path: p for p in paths}
    stack, raw = by_path.get(STACK_PATH), by_path.get(RAW_PATH)
    ratio = stack.p99_ms / raw.p99_ms if stack and raw and stack.samples and raw.samples else None
    return StackBench(episodes, paths, ratio)


def report_table(bench: StackBench) -> Table:
    table = terminal.table(
        f"Stack messaging vs raw Zenoh, same run, {bench.episodes} episode(s)",
        ["path", terminal.number("samples"), terminal.number("p50 ms"), terminal.number("p99 ms")],
    )
    for p in bench.paths:
        shown = ("-", "-") if p.p50_ms is None else (f"{p.p50_ms:.2f}", f"{p.p99_ms:.2f}")
        table.add_row(p.path, str(p.samples), *shown)
    return table


def run(profile_path: Path, episodes: int, as_json: bool, out: Path | None) -> StackBench:
    """Prints the table (or, `as_json`, the figures); `out` also gets figures.json and latency_cdf.png."""
    from gadp_stack.stack.profile import load_profile

    namespace = f"bench-{int(time.time())}"
    run_dir = Path("runs") / namespace
    period = 1.0 / load_profile(profile_path).spec.rates.controller_hz
    ponger = subprocess.Popen(
        [sys.executable, "-m", "gadp_stack.experiments.bench.stack", namespace], cwd=REPO_ROOT
    )
    # The run's own progress and table go to stderr: stdout holds the bench's result.
    stack = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "gadp_stack.cli",
            "run",
            str(profile_path),
            "--episodes",
            str(episodes),
            "--namespace",
            namespace,
            "--run-dir",
            str(run_dir),
        ],
        stdout=sys.stderr,
    )
    stop, rtts = threading.Event(), []
    pinger = threading.Thread(target=ping, args=(namespace, stop, rtts))
    pinger.start()
    try:
        stack.wait()
    finally:
        stop.set()
        pinger.join()
        ponger.kill()
    f = stack_figures(run_dir, period)
    samples_s = {
        STACK_PATH: f["overhead_s"],
        RAW_PATH: rtts,
        "controller tick jitter": f["jitter_s"],
        "policy compute (for reference)": f["compute_s"],
        "observation wait in the policy (for reference)": f["wait_s"],
    }
    bench = summarize(episodes, samples_s)
    if as_json:
        terminal.print_json(bench)
    else:
        console = terminal.console()
        console.print(report_table(bench))
        if bench.p99_ratio is not None:
            console.print(f"stack overhead p99 / raw Zenoh p99 = {bench.p99_ratio:.2f} (target <= 3)")
    if out is not None:
        from gadp_stack.experiments.plots import write_bench_figures

        messaging = {name: [1e3 * x for x in samples_s[name]] for name in (STACK_PATH, RAW_PATH)}
        others = {name: [1e3 * x for x in xs] for name, xs in samples_s.items() if name not in messaging}
        panels = {"messaging": messaging, "controller and policy": others}
        written = write_bench_figures(out, bench, panels, "ms")
        terminal.console(stderr=True).print(f"wrote {', '.join(map(str, written))}", highlight=False)
    return bench


if __name__ == "__main__":
    pong(sys.argv[1])
