"""`gadp run PROFILE`: start this host's nodes, run the episodes with live progress, print the
outcomes, shut down cleanly (Ctrl-C included) and leave the run folder: outcomes.json, the
supervisor's log, every node's log, the controller journal, the bus log and the rerun recording."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from gadp_stack import terminal
from gadp_stack.stack.profile import ResolvedProfile
from gadp_stack.stack.supervisor import Supervisor, outcome_table


def default_run_dir(profile: ResolvedProfile) -> Path:
    return Path(profile.spec.record.dir) / f"{time.strftime('%Y%m%d-%H%M%S')}-{profile.spec.name}"


def run(
    profile: ResolvedProfile,
    host: str,
    episodes: int,
    run_dir: Path,
    console: Console | None = None,
    duration_s: float | None = None,
    show_table: bool = True,
) -> int:
    """`show_table` False leaves the episode table out (`gadp run --json` prints outcomes.json)."""
    console = console or terminal.console()
    sup = Supervisor(profile, host, run_dir, console)
    previous = {
        s: signal.signal(s, lambda *_: sup.stop_requested.set()) for s in (signal.SIGINT, signal.SIGTERM)
    }
    outcomes: list[dict] = []
    code = 0
    try:
        console.print(
            f"run folder {run_dir}; namespace gadp/{profile.spec.namespace}; host {host}; "
            f"gripper {profile.gripper_path.name}"
        )
        sup.start_all()
        if not sup.wait_until_up(profile.spec.startup_timeout_s):
            return 1 if not sup.stop_requested.is_set() else 130
        sup.note("all nodes up")
        if "sim" not in sup.children:  # a remote host: supervise until stopped
            end = time.monotonic() + duration_s if duration_s else float("inf")
            while not sup.stop_requested.is_set() and time.monotonic() < end:
                sup.supervise()
                time.sleep(0.1)
            return 130 if sup.stop_requested.is_set() else 0
        ep = profile.spec.episode
        with Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total}"),
            TimeElapsedColumn(),
            console=console,
            transient=True,
        ) as bar:
            task = bar.add_task("episodes", total=episodes)

            def progress(s: Supervisor) -> None:
                st = s.status
                detail = (
                    f" | controller {st.state}, {st.actions_executed} actions, {st.chunks_accepted} chunks"
                    if st
                    else ""
                )
                bar.update(task, description=f"episode {len(outcomes) + 1}/{episodes}{detail}")

            for k in range(episodes):
                if sup.stop_requested.is_set():
                    break
                o = sup.run_episode(k, ep.first_seed + k, progress)
                outcomes.append(o)
                sup.note(f"episode {k}: {'success' if o.get('success') else 'failure'} ({o.get('reason')})")
                bar.advance(task)
        if show_table:
            console.print(outcome_table(outcomes))
        wins = sum(bool(o.get("success")) for o in outcomes)
        console.print(f"{wins}/{len(outcomes)} successful")
        if sup.stop_requested.is_set():
            code = 130
        elif sup.critical_failure() or len(outcomes) < episodes:
            code = 1
        return code
    finally:
        sup.shutdown()
        for s, h in previous.items():
            signal.signal(s, h)
        restarts = {c.name: c.restarts for c in sup.children.values()}
        (run_dir / "outcomes.json").write_text(
            json.dumps({"outcomes": outcomes, "restarts": restarts}, indent=1)
        )
        (run_dir / "supervisor.log").write_text("\n".join(sup.log) + "\n")
        console.print(f"stopped; wrote {run_dir}")
