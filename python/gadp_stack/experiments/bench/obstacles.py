"""`gadp bench obstacles`: the running stack against a wall it learns of mid-episode.

The emulator builds a wall into the cell (the launch profile's `emulator.obstacles`) that the
stack does not know of when each episode starts; when the episode's first command to close the
jaw runs (the grasp, with the carry over the wall still to come; at most `ADD_BY_S` after its
first command), the bench tells the controller of it through `obstacles/set`, as an operator's
`gadp obstacles add` would, and clears it after the episode's end. Each episode's outcome
(success, cause, contacts with the wall, the closest a fingertip came to a surface) and the
commands the controller's final keep-out check refused are reported: the projection must keep
the hand out of the wall from its next chunk on, and nothing may strike it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import msgspec
import yaml

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.bus.session import open_session, query_until_answered
from gadp_stack.obstacles import Obstacle
from gadp_stack.paths import REPO_ROOT

# Between the Panda cell's object region (y <= -0.02 m) and its bin (y >= 0.1 m), taller than the
# bin's walls: a shelf's side, say. Screened on validation seeds 200 050 - 200 053 (`gadp eval`).
DEFAULT_WALL = Obstacle("wall", (0.36, 0.06, 0.0), (0.64, 0.08, 0.14))
FIRST_COMMAND_TIMEOUT_S = 120.0
ADD_BY_S = 15.0  # an episode whose jaw has not closed by then is told of the wall anyway
ANSWER_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class WalledEpisode:
    episode: int
    seed: int
    success: bool
    cause: str
    obstacle_contacts: int
    collisions: int
    min_clearance_m: float
    added_after_s: float  # from the episode's first command to the controller's answer
    added_at_close: bool  # told at the first close (else `ADD_BY_S` after the first command)


@dataclass(frozen=True)
class WalledRun:
    wall: Obstacle
    first_seed: int
    episodes: list[WalledEpisode]
    stopped: str  # why the run ended before its last episode (empty: it did not)
    keepout_refused: int  # commands the controller's final check never sent, over the run
    success_rate: float
    obstacle_contacts: int


class _Watch:
    """The bus as the bench needs it: each episode's first command, its end, the controller's status."""

    def __init__(self, session, keys: Keys) -> None:
        self.lock = threading.Lock()
        self.first_command: dict[int, float] = {}
        self.first_close: dict[int, float] = {}
        self.ends: dict[int, msg.EpisodeEnd] = {}
        self.status: msg.ControllerStatus | None = None
        session.declare_subscriber(keys.command, self._on_command)
        session.declare_subscriber(keys.episode_end, self._on_end)
        session.declare_subscriber(keys.controller_status, self._on_status)

    def _on_command(self, sample) -> None:
        c = msg.decode_sample(sample, msg.Command)
        if c is not None and c.kind == "execute":
            open_score, close_score = c.action.numpy()[6:8]
            with self.lock:
                self.first_command.setdefault(c.header.episode, time.monotonic())
                if close_score > open_score:
                    self.first_close.setdefault(c.header.episode, time.monotonic())

    def _on_end(self, sample) -> None:
        if (e := msg.decode_sample(sample, msg.EpisodeEnd)) is not None and e.reason != "superseded":
            with self.lock:
                self.ends[e.header.episode] = e

    def _on_status(self, sample) -> None:
        if (s := msg.decode_sample(sample, msg.ControllerStatus)) is not None:
            self.status = s

    def wait(self, table: dict, episode: int, timeout_s: float, stack: subprocess.Popen, what: str):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and stack.poll() is None:
            with self.lock:
                if episode in table:
                    return table[episode]
            time.sleep(0.02)
        raise RuntimeError(f"episode {episode}: no {what} within {timeout_s} s")


def _walled_profile(profile_path: Path, wall: Obstacle, first_seed: int, out: Path) -> Path:
    """The launch profile with the wall in the emulator's scene and randomised poses from `first_seed`."""
    raw = yaml.safe_load(profile_path.read_text())
    for key in ("checkpoint", "ggcnn", "gripper", "cell"):
        if key in raw and Path(str(raw[key])).suffix:  # a path (a bare name is a shipped profile)
            raw[key] = str((profile_path.parent / raw[key]).resolve())
    box = {"name": wall.name, "min_m": list(wall.min_m), "max_m": list(wall.max_m)}
    raw["emulator"] = {**raw.get("emulator", {}), "obstacles": [box]}
    raw["episode"] = {**raw.get("episode", {}), "randomize": True, "first_seed": first_seed}
    path = out / "walled-profile.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _ask(session, keys: Keys, request: msg.ObstacleRequest) -> None:
    replies = query_until_answered(session, keys.obstacles_set, msg.to_json(request), ANSWER_TIMEOUT_S)
    if not replies or replies[0].ok is None:
        why = "no answer" if not replies else replies[0].err.payload.to_string()
        raise RuntimeError(f"obstacles/set {request.op}: {why}")


def measure(
    profile_path: Path, episodes: int, first_seed: int, out: Path, wall: Obstacle = DEFAULT_WALL
) -> WalledRun:
    from gadp_stack.experiments.soak import stop_stack
    from gadp_stack.stack.profile import load_profile

    out.mkdir(parents=True, exist_ok=True)
    walled = _walled_profile(profile_path.resolve(), wall, first_seed, out)
    namespace = f"bench-obstacles-{os.getpid()}-{int(time.time())}"
    spec = load_profile(walled, namespace=namespace).spec
    keys = Keys(namespace)
    add = msg.ObstacleRequest(op="add", name=wall.name, min_m=list(wall.min_m), max_m=list(wall.max_m))
    with open(out / "stack.log", "w") as log:
        stack = subprocess.Popen(
            [sys.executable, "-m", "gadp_stack.cli", "run", str(walled), "--episodes", str(episodes)]
            + ["--namespace", namespace, "--run-dir", str(out / "run")],
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=REPO_ROOT,
            start_new_session=True,
        )
        session = open_session(spec.zenoh[spec.hosts()[0]])
        watch = _Watch(session, keys)
        rows, stopped = [], ""
        try:
            for k in range(episodes):
                started = watch.wait(watch.first_command, k, FIRST_COMMAND_TIMEOUT_S, stack, "command")
                try:
                    watch.wait(watch.first_close, k, ADD_BY_S, stack, "close")
                    at_close = True
                except RuntimeError:
                    at_close = False
                _ask(session, keys, add)
                added_after = time.monotonic() - started
                end = watch.wait(watch.ends, k, spec.episode.timeout_s + 30.0, stack, "end")
                _ask(session, keys, msg.ObstacleRequest(op="clear"))
                o = json.loads(end.outcome_json)
                rows.append(
                    WalledEpisode(
                        k, o["seed"], o["success"], o["cause"], o["contacts"].get("obstacle", 0),
                        o["collisions"], o["min_clearance_m"], added_after, at_close,
                    )
                )  # fmt: skip
                print(f"episode {k + 1}/{episodes}: {o['cause']}", file=sys.stderr)
        except RuntimeError as e:  # the stack stopped answering: the episodes so far are kept
            stopped = str(e)
        finally:
            session.close()
            stop_stack(stack)
    refused = watch.status.keepout_refused if watch.status is not None else 0
    run = WalledRun(
        wall,
        first_seed,
        rows,
        stopped,
        refused,
        100.0 * sum(r.success for r in rows) / max(len(rows), 1),
        sum(r.obstacle_contacts for r in rows),
    )
    (out / "walled.json").write_text(msgspec.json.format(msgspec.json.encode(run), indent=1).decode() + "\n")
    return run


def run(profile_path: Path, episodes: int, first_seed: int, out: Path, as_json: bool) -> WalledRun:
    from gadp_stack import terminal

    result = measure(profile_path, episodes, first_seed, out)
    if as_json:
        terminal.print_json(result)
        return result
    columns = ["episode", "seed", "cause", "wall contacts", "collisions"]
    table = terminal.table(
        f"the stack against a wall it learns of mid-episode, {len(result.episodes)} episodes",
        [*columns, *map(terminal.number, ("gap mm", "added s")), "told at"],
    )
    for r in result.episodes:
        table.add_row(
            str(r.episode), str(r.seed), r.cause, str(r.obstacle_contacts), str(r.collisions),
            f"{1e3 * r.min_clearance_m:.1f}", f"{r.added_after_s:.2f}",
            "the close" if r.added_at_close else f"{ADD_BY_S:g} s",
        )  # fmt: skip
    console = terminal.console()
    console.print(table)
    if result.stopped:
        console.print(f"[red]stopped[/red] {result.stopped}")
    console.print(
        f"success {result.success_rate:.0f} %; contacts with the wall {result.obstacle_contacts}; "
        f"commands the controller's keep-out check refused {result.keepout_refused}; "
        f"wrote {out / 'walled.json'}"
    )
    return result
