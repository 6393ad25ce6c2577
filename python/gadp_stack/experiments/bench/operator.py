"""`gadp bench operator`: what `gadp gripper set` costs an operator beyond the swap it reports.

A stack runs episodes (`gadp run`, its own process); the bench calls the `gadp gripper set`
command as an operator would (a new process each time, alternating between two shipped grippers)
and times each call from start to exit. The command reports when the new gripper was mounted and
when the first chunk planned for it arrived, both from its request; the call's wall time beyond
that report is its own cost (interpreter, imports, launch profile, Zenoh session). A bare
interpreter start, timed in the same run, is the floor no command can go under."""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from gadp_stack.paths import REPO_ROOT

# "mounted G3 (...) after 1.234 s (...), first chunk for it after 1.456 s": the last figure the
# command reports is the first chunk's, or the mount's when no chunk came.
REPORTED = re.compile(
    r"mounted .*? after (?P<mounted>[0-9.]+) s .*?(first chunk for it after (?P<chunk>[0-9.]+) s)?$"
)
SWAP_PAIR = ("G3", "G0")
BEYOND_TARGET_S = 0.5  # issue 29's target for the wall time beyond the reported swap


@dataclass(frozen=True)
class OperatorCall:
    gripper: str
    wall_s: float
    reported_s: float | None  # None: the command reported no mount (it failed)
    exit_code: int


@dataclass(frozen=True)
class OperatorBench:
    calls: list[OperatorCall]
    beyond_p50_s: float | None
    beyond_max_s: float | None
    interpreter_p50_s: float  # `python -c pass`, same run


def timed_call(argv: list[str]) -> tuple[float, int, str]:
    t0 = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, cwd=REPO_ROOT)
    return time.perf_counter() - t0, done.returncode, done.stdout


def reported_s(stdout: str) -> float | None:
    m = REPORTED.search(stdout.strip())
    if m is None:
        return None
    return float(m["chunk"] or m["mounted"])


def _gadp() -> str:
    # The console script the user runs, beside this interpreter (a venv's bin/).
    script = Path(sys.executable).with_name("gadp")
    return str(script) if script.exists() else "gadp"


def _wait_for_chunks(profile_path: Path, namespace: str, stack: subprocess.Popen) -> None:
    from gadp_stack.experiments.soak import BusClient
    from gadp_stack.stack.profile import load_profile

    spec = load_profile(profile_path, namespace=namespace).spec
    client = BusClient(spec, spec.hosts()[0])
    try:
        deadline = time.monotonic() + spec.startup_timeout_s + 60.0
        while not client.chunk_profiles:
            if time.monotonic() > deadline or stack.poll() is not None:
                raise RuntimeError("the stack did not come up (no chunk on the bus)")
            time.sleep(0.2)
    finally:
        client.close()


def measure(profile_path: Path, swaps: int) -> OperatorBench:
    from gadp_stack.experiments.soak import stop_stack

    namespace = f"bench-operator-{os.getpid()}-{int(time.time())}"
    # The stack and the calls run in the repository: paths given here are resolved here first.
    profile_path, runs = profile_path.resolve(), REPO_ROOT / "runs"
    runs.mkdir(exist_ok=True)
    with open(runs / f"{namespace}.log", "w") as log:
        stack = subprocess.Popen(
            [sys.executable, "-m", "gadp_stack.cli", "run", str(profile_path), "--episodes", "1000000"]
            + ["--namespace", namespace, "--run-dir", str(runs / namespace)],
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=REPO_ROOT,
            start_new_session=True,
        )
        try:
            _wait_for_chunks(profile_path, namespace, stack)
            calls, floor = [], []
            for k in range(swaps):
                gripper = SWAP_PAIR[k % 2]
                argv = [_gadp(), "gripper", "set", gripper, "--profile", str(profile_path)]
                wall, code, out = timed_call([*argv, "--namespace", namespace])
                calls.append(OperatorCall(gripper, wall, reported_s(out), code))
                floor.append(timed_call([sys.executable, "-c", "pass"])[0])
        finally:
            stop_stack(stack)
    beyond = [c.wall_s - c.reported_s for c in calls if c.reported_s is not None]
    return OperatorBench(
        calls,
        statistics.median(beyond) if beyond else None,
        max(beyond) if beyond else None,
        statistics.median(floor),
    )


def run(profile_path: Path, swaps: int, as_json: bool) -> OperatorBench:
    from gadp_stack import terminal

    bench = measure(profile_path, swaps)
    if as_json:
        terminal.print_json(bench)
        return bench
    table = terminal.table(
        f"`gadp gripper set` against a running stack, {len(bench.calls)} calls",
        ["gripper", "exit", *map(terminal.number, ("wall s", "reported s", "beyond s"))],
    )
    for c in bench.calls:
        beyond = "-" if c.reported_s is None else f"{c.wall_s - c.reported_s:.3f}"
        reported = "-" if c.reported_s is None else f"{c.reported_s:.3f}"
        table.add_row(c.gripper, str(c.exit_code), f"{c.wall_s:.3f}", reported, beyond)
    console = terminal.console()
    console.print(table)
    if bench.beyond_p50_s is not None:
        console.print(
            f"beyond the reported swap: p50 {bench.beyond_p50_s:.3f} s, max {bench.beyond_max_s:.3f} s "
            f"(target < {BEYOND_TARGET_S} s); a bare interpreter start {bench.interpreter_p50_s:.3f} s"
        )
    return bench
