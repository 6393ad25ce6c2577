"""`gadp bench stack`: the stack's messaging overhead beside raw Zenoh, measured in one run under
the same load. While `gadp run` executes episodes, a raw Zenoh ping-pong between two other
processes sends payloads the size of an observation out and a chunk back. Reported, p50/p99:
* stack: observation published by perception -> chunk received by the controller, minus the
  policy's planning time and the time the observation waited for the arm to finish its chunk
  (what remains is two one-way hops, what the ping-pong round trip also crosses);
* raw: the ping-pong round trip;
* the controller's tick jitter (tick-to-tick interval minus the period)."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import zenoh
from rich.console import Console
from rich.table import Table

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import read_records
from gadp_stack.paths import REPO_ROOT
from gadp_stack.stack.controller_node import JOURNAL_NAME

OBS_BYTES = 34_000  # points (512 x 3 float32) + G* (84 x 84 float32) + header
CHUNK_BYTES = 600
PING_HZ = 20.0


def _pct(xs: list[float]) -> tuple[float, float]:
    s = sorted(xs)
    return statistics.median(s), s[min(len(s) - 1, int(0.99 * len(s)))]


def pong(namespace: str) -> None:
    """Echo side of the raw ping-pong (its own process): answers every ping with a chunk-sized pong."""
    s = zenoh.open(zenoh.Config())
    back = s.declare_publisher(f"bench/{namespace}/pong")
    reply = bytes(CHUNK_BYTES)
    s.declare_subscriber(
        f"bench/{namespace}/ping", lambda sample: back.put(sample.payload.to_bytes()[:8] + reply)
    )
    while True:
        time.sleep(1.0)


def ping(namespace: str, stop: threading.Event, rtts: list[float]) -> None:
    s = zenoh.open(zenoh.Config())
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


def run(profile_path: Path, episodes: int, out_json: Path | None) -> None:
    from gadp_stack.stack.profile import load_profile

    console = Console()
    namespace = f"bench-{int(time.time())}"
    run_dir = Path("runs") / namespace
    period = 1.0 / load_profile(profile_path).spec.rates.controller_hz
    ponger = subprocess.Popen([sys.executable, "-m", "gadp_stack.stack.bench", namespace], cwd=REPO_ROOT)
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
        ]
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
    rows = {
        "stack obs -> chunk, minus compute": f["overhead_s"],
        "raw Zenoh ping-pong (34 kB out, 0.6 kB back)": rtts,
        "controller tick jitter": f["jitter_s"],
        "policy compute (for reference)": f["compute_s"],
        "observation wait in the policy (for reference)": f["wait_s"],
    }
    table = Table(title=f"Stack messaging vs raw Zenoh, same run, {episodes} episode(s)")
    for col in ("path", "samples", "p50 ms", "p99 ms"):
        table.add_column(col)
    figures = {}
    for name, xs in rows.items():
        if not xs:
            table.add_row(name, "0", "-", "-")
            continue
        p50, p99 = _pct(xs)
        figures[name] = {"samples": len(xs), "p50_ms": p50 * 1e3, "p99_ms": p99 * 1e3}
        table.add_row(name, str(len(xs)), f"{p50 * 1e3:.2f}", f"{p99 * 1e3:.2f}")
    console.print(table)
    s, r = figures.get(list(rows)[0]), figures.get(list(rows)[1])
    if s and r:
        ratio = s["p99_ms"] / r["p99_ms"]
        console.print(f"stack overhead p99 / raw Zenoh p99 = {ratio:.2f} (target <= 3)")
        figures["p99_ratio"] = ratio
    if out_json:
        out_json.write_text(json.dumps(figures, indent=1))


if __name__ == "__main__":
    pong(sys.argv[1])
