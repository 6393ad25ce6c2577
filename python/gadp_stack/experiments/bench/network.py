"""`gadp bench network`: the two-host stack (robot host: sim, perception, controller, recorder;
compute host: the policy; configs/profiles/multihost.yaml in two network namespaces) over a link
impaired with `tc netem`, its link cut once per episode for `outage_s`.

Reported from the robot host's bus log (every message with the recorder's receive stamp; both
hosts share one clock, being namespaces of one machine):
* each episode's outcome and contacts (collisions the sim counted);
* the commands the arm executed (the sim's `action_end` frames, in the sim's order): run twice or
  out of order; and the sim's ledger (duplicated, lost, reissued, refused);
* the chunk latency, the path that crosses the link: an ActionChunk's header stamp (the policy's
  send, compute host) to its receipt on the robot host;
* stale actions: those the controller dropped (`actions_stale`, summed over its per-episode
  schedulers) beside those the bus log shows were due before their chunk arrived (robot clock
  extrapolated from the newest state, as the controller does), and executed commands that were
  such a stale action (never, when the stale are dropped);
* holds (running -> holding), stops (the starvation limit passed), recoveries (back to running);
  each outage: whether no command ran while the link was down (past a settle for the queued rest
  of a chunk) and how soon after the heal one ran."""

from __future__ import annotations

import json
import statistics
import subprocess
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import msgspec
import yaml

from gadp_stack.bus import messages as msg
from gadp_stack.experiments.two_hosts import (
    MULTIHOST_PROFILE,
    TwoHosts,
    TwoHostsError,
    apply_netem,
    bus_messages,
    netns,
    two_hosts,
    wait_for_first_command,
)
from gadp_stack.seeds import EVALUATION_SEEDS, check_range


@dataclass(frozen=True)
class LinkProfile:
    """A `tc netem` impairment of both directions of the link: `netem` all along, and, when
    `spike_every_s` is set, `spike_netem` for `spike_s` of every `spike_every_s`."""

    name: str
    netem: tuple[str, ...]
    spike_netem: tuple[str, ...] = ()
    spike_every_s: float = 0.0
    spike_s: float = 0.0


LINK_PROFILES = {
    "clean": LinkProfile("clean", ()),
    # 30 +- 10 ms each way (normal), 2 % of packets lost, 5 % sent at once (ahead of the delayed).
    "lossy": LinkProfile(
        "lossy", ("delay", "30ms", "10ms", "distribution", "normal", "loss", "2%", "reorder", "5%", "50%")
    ),
    # A quiet 1 ms link whose delay jumps to 200 ms each way for 0.5 s of every 2 s.
    "spiky": LinkProfile("spiky", ("delay", "1ms"), ("delay", "200ms"), spike_every_s=2.0, spike_s=0.5),
}
FIRST_COMMAND_TIMEOUT_S = 90.0  # the compute host loads and traces the policy first
OUTAGE_AFTER_S = 5.0  # into each episode (its first command, or the previous episode's end)
# Past a cut, the controller may still run the queued rest of a chunk (3 actions of 0.5 s).
OUTAGE_SETTLE_S = 2.0
# An action due this long before its chunk reached the robot host was surely stale on arrival
# (the recorder and the controller receive the chunk a few ms apart).
STALE_MARGIN_S = 0.02
EPISODE_SLACK_S = 30.0  # beyond the profile's episode timeout: the reset, the outage


@dataclass(frozen=True)
class NetworkEpisode:
    episode: int
    seed: int
    success: bool
    reason: str  # why it ended: success, max_actions, reflex, timeout
    cause: str
    contacts: int  # collisions the sim counted (table, bin)
    actions: int
    wall_s: float


@dataclass(frozen=True)
class Outage:
    episode: int
    cut_s: float
    held: bool  # no command ran from OUTAGE_SETTLE_S after the cut to the heal
    states: list[str]  # the controller's states in that window
    resumed_after_s: float | None  # the first command after the heal; None: none ran


@dataclass(frozen=True)
class Latency:
    samples: int
    p50_ms: float | None  # None: no samples
    p95_ms: float | None
    p99_ms: float | None
    max_ms: float | None


@dataclass(frozen=True)
class ExecutedCommands:
    executed: int  # action_end frames the robot host recorded
    executed_twice: int
    executed_out_of_order: int  # an id below the one run before it
    duplicated: int  # the sim's ledger (its heartbeat counters, summed over its processes)
    lost: int
    reissued: int
    refused: int


@dataclass(frozen=True)
class Staleness:
    chunks: int  # chunks the robot host received from the policy
    chunks_accepted: int  # the controller's, summed over its per-episode schedulers
    chunks_refused: int
    actions_stale: int  # actions the controller dropped as stale
    stale_on_arrival: int  # actions the bus log shows were due before their chunk arrived
    stale_chunks: int  # chunks with at least one such action
    stale_executed: int  # executed commands that were a stale-on-arrival action


@dataclass(frozen=True)
class Holds:
    holds: int  # running -> holding (the queue ran dry)
    stops: int  # -> stopped (starved past the scheduler's max_starved_s)
    recoveries: int  # holding or stopped -> running
    longest_s: float  # the longest from leaving running to running again


@dataclass(frozen=True)
class NetworkRun:
    link: LinkProfile
    first_seed: int
    outage_s: float
    episodes: list[NetworkEpisode]
    success_rate: float
    contacts: int
    commands: ExecutedCommands
    staleness: Staleness
    holds: Holds
    outages: list[Outage]
    chunk_latency: Latency
    spikes: int  # delay spikes applied


class NetworkBenchRefused(ValueError):
    """An argument of the bench out of its range (names it and the range)."""


class _Spikes:
    """Applies the profile's spike for `spike_s` of every `spike_every_s`, in a thread."""

    def __init__(self, prefix: str, link: LinkProfile) -> None:
        self.prefix, self.link = prefix, link
        self.applied = 0
        self.error: Exception | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        if link.spike_every_s:
            self._thread.start()

    def _run(self) -> None:
        try:
            while not self._stop.wait(self.link.spike_every_s - self.link.spike_s):
                apply_netem(self.prefix, self.link.spike_netem)
                self.applied += 1
                self._stop.wait(self.link.spike_s)
                apply_netem(self.prefix, self.link.netem)
        except Exception as e:  # reported by stop(): the run must not go on unimpaired
            self.error = e

    def stop(self) -> int:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        if self.error is not None:
            raise self.error
        return self.applied


def _episode_profile(out: Path, first_seed: int, profile: Path = MULTIHOST_PROFILE) -> Path:
    """The two-host launch profile with randomised poses from `first_seed`."""
    raw = yaml.safe_load(profile.read_text())
    for key in ("checkpoint", "ggcnn"):  # paths relative to the profile's folder
        raw[key] = str((profile.parent / raw[key]).resolve())
    raw["episode"] = {**raw["episode"], "randomize": True, "first_seed": first_seed}
    path = out / "profile.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _drive(hosts: TwoHosts, episodes: int, outage_s: float, episode_timeout_s: float) -> list[tuple]:
    """Cuts the link for `outage_s` once per episode, `OUTAGE_AFTER_S` in; waits for the robot
    host's episodes to end. The outages as (episode, cut ns, heal ns)."""
    wait_for_first_command(hosts.robot_dir, FIRST_COMMAND_TIMEOUT_S)
    windows = []
    for k in range(episodes if outage_s > 0 else 0):
        if k:
            hosts.robot.wait_line(f"] episode {k - 1}: ", episode_timeout_s)
        time.sleep(OUTAGE_AFTER_S)
        if hosts.robot.has_line(f"] episode {k}: "):
            continue  # over before the cut
        cut = time.time_ns()
        netns("cut", hosts.prefix)
        time.sleep(outage_s)
        windows.append((k, cut, time.time_ns()))
        netns("heal", hosts.prefix)
    try:
        hosts.robot.proc.wait(episodes * episode_timeout_s)
    except subprocess.TimeoutExpired:
        raise TwoHostsError(
            f"the robot host's {episodes} episodes outlasted {episodes * episode_timeout_s:.0f} s:\n"
            + hosts.robot.output()[-4000:]
        ) from None
    return windows


def measure(link: LinkProfile, episodes: int, first_seed: int, outage_s: float, out: Path) -> NetworkRun:
    from gadp_stack.stack.profile import load_profile

    check_range(first_seed, episodes, EVALUATION_SEEDS, "gadp bench network")
    if outage_s != 0 and outage_s <= OUTAGE_SETTLE_S:
        raise NetworkBenchRefused(
            f"outage_s = {outage_s}: expected 0 (no outage) or more than {OUTAGE_SETTLE_S} s (the "
            "controller may run the queued rest of a chunk that long after a cut)"
        )
    out.mkdir(parents=True, exist_ok=True)
    profile = _episode_profile(out, first_seed)
    spec = load_profile(profile).spec
    episode_timeout_s = spec.episode.timeout_s + EPISODE_SLACK_S
    with two_hosts(out, episodes, profile, link.netem) as hosts:
        spikes = _Spikes(hosts.prefix, link)
        try:
            windows = _drive(hosts, episodes, outage_s, episode_timeout_s)
        finally:
            applied = spikes.stop()
        (out / "robot-host.log").write_text(hosts.robot.output())
        (out / "compute-host.log").write_text(hosts.compute.output())
    outcomes = json.loads((hosts.robot_dir / "outcomes.json").read_text())["outcomes"]
    run = analyse(
        link, first_seed, outage_s, outcomes, list(bus_messages(hosts.robot_dir)), windows,
        spec.scheduler.execution_offset_s, applied,
    )  # fmt: skip
    (out / "network.json").write_text(msgspec.json.format(msgspec.json.encode(run), indent=1).decode() + "\n")
    return run


def analyse(
    link: LinkProfile,
    first_seed: int,
    outage_s: float,
    outcomes: list[dict],
    bus: list[tuple[int, msg.Message]],
    windows: list[tuple[int, int, int]],
    execution_offset_s: float,
    spikes: int,
) -> NetworkRun:
    """The run's figures from the robot host's outcomes and bus log (see the module's docstring)."""
    rows = [
        NetworkEpisode(
            o["episode"], o["seed"], bool(o["success"]), o["reason"], o["cause"], o["collisions"],
            o["actions"], o["wall_s"],
        )
        for o in outcomes
    ]  # fmt: skip
    chunks = [(t, m) for t, m in bus if isinstance(m, msg.ActionChunk) and m.header.node == "policy"]
    return NetworkRun(
        link=link,
        first_seed=first_seed,
        outage_s=outage_s,
        episodes=rows,
        success_rate=100.0 * sum(r.success for r in rows) / max(len(rows), 1),
        contacts=sum(r.contacts for r in rows),
        commands=_executed(bus),
        staleness=_staleness(bus, chunks, execution_offset_s),
        holds=_holds(m for _, m in bus if isinstance(m, msg.ControllerStatus)),
        outages=[_outage(bus, *w) for w in windows],
        chunk_latency=_latency([(t - m.header.stamp_ns) / 1e6 for t, m in chunks]),
        spikes=spikes,
    )


def _executed(bus: list[tuple[int, msg.Message]]) -> ExecutedCommands:
    ends = sorted(
        (
            m
            for _, m in bus
            if isinstance(m, msg.Frame) and m.header.node == "sim" and m.event == "action_end"
        ),
        key=lambda f: f.header.seq,
    )
    ids = [f.last_command_seq for f in ends]
    ledger: dict[int, dict[str, int]] = {}  # the newest counters of each sim process
    for _, m in bus:
        if isinstance(m, msg.Heartbeat) and m.header.node == "sim":
            ledger[m.pid] = m.counters
    return ExecutedCommands(
        executed=len(ids),
        executed_twice=len(ids) - len(set(ids)),
        executed_out_of_order=sum(b < a for a, b in zip(ids, ids[1:], strict=False)),
        **{
            k: sum(c.get(f"commands_{k}", 0) for c in ledger.values())
            for k in ("duplicated", "lost", "reissued", "refused")
        },
    )


def _staleness(bus, chunks, execution_offset_s: float) -> Staleness:
    # The robot clock at each chunk's arrival, extrapolated from the newest state before it.
    states = [(t, m.sim_time_s) for t, m in bus if isinstance(m, msg.RobotState)]
    arrival_clock: dict[int, float] = {}
    stale_on_arrival = stale_chunks = 0
    k = -1
    for t, c in chunks:
        while k + 1 < len(states) and states[k + 1][0] <= t:
            k += 1
        if k < 0:
            continue
        now = states[k][1] + (t - states[k][0]) / 1e9
        arrival_clock[c.header.seq] = now
        n = len(c.actions.numpy())
        due = [c.t_obs + i * c.dt + execution_offset_s for i in range(n)]
        stale = sum(d < now - STALE_MARGIN_S for d in due)
        stale_on_arrival += stale
        stale_chunks += stale > 0
    stale_executed = sum(
        1
        for _, m in bus
        if isinstance(m, msg.Command)
        and m.kind == "execute"
        and m.chunk_seq in arrival_clock
        and m.due < arrival_clock[m.chunk_seq] - STALE_MARGIN_S
    )
    totals = _controller_totals(m for _, m in bus if isinstance(m, msg.ControllerStatus))
    return Staleness(
        chunks=len(chunks),
        chunks_accepted=totals["chunks_accepted"],
        chunks_refused=totals["chunks_refused"],
        actions_stale=totals["actions_stale"],
        stale_on_arrival=stale_on_arrival,
        stale_chunks=stale_chunks,
        stale_executed=stale_executed,
    )


def _controller_totals(statuses: Iterable[msg.ControllerStatus]) -> dict[str, int]:
    """The controller's counters summed over its schedulers: a new one (and zeroed counters) each
    episode, and after a restart (its counters fall)."""
    fields = ("chunks_accepted", "chunks_refused", "actions_stale")
    totals = dict.fromkeys(fields, 0)
    last: msg.ControllerStatus | None = None
    for s in statuses:
        if last is not None and (
            s.header.episode != last.header.episode or s.chunks_accepted < last.chunks_accepted
        ):
            for f in fields:
                totals[f] += getattr(last, f)
        last = s
    if last is not None:
        for f in fields:
            totals[f] += getattr(last, f)
    return totals


def _holds(statuses: Iterable[msg.ControllerStatus]) -> Holds:
    holds = stops = recoveries = 0
    longest_ns, since = 0, None  # since: the controller's stamp when it left running
    previous = None
    for s in statuses:
        if s.state == previous:
            continue
        holds += previous == "running" and s.state == "holding"
        stops += previous in ("running", "holding") and s.state == "stopped"
        if previous == "running" and s.state in ("holding", "stopped"):
            since = s.header.stamp_ns
        if previous in ("holding", "stopped") and s.state == "running":
            recoveries += 1
            if since is not None:
                longest_ns = max(longest_ns, s.header.stamp_ns - since)
        previous = s.state
    return Holds(holds, stops, recoveries, longest_ns / 1e9)


def _outage(bus, episode: int, cut_ns: int, heal_ns: int) -> Outage:
    settled = cut_ns + int(OUTAGE_SETTLE_S * 1e9)
    executes = [t for t, m in bus if isinstance(m, msg.Command) and m.kind == "execute"]
    states = sorted(
        {m.state for t, m in bus if settled < t < heal_ns and isinstance(m, msg.ControllerStatus)}
    )
    after = [t for t in executes if t > heal_ns]
    return Outage(
        episode=episode,
        cut_s=(heal_ns - cut_ns) / 1e9,
        held=not any(settled < t < heal_ns for t in executes),
        states=states,
        resumed_after_s=(after[0] - heal_ns) / 1e9 if after else None,
    )


def _latency(ms: list[float]) -> Latency:
    if not ms:
        return Latency(0, None, None, None, None)
    s = sorted(ms)

    def at(q: float) -> float:
        return s[min(len(s) - 1, int(q * len(s)))]

    return Latency(len(s), statistics.median(s), at(0.95), at(0.99), s[-1])


def run(
    link_name: str, episodes: int, first_seed: int, outage_s: float, out: Path, as_json: bool
) -> NetworkRun:
    from gadp_stack import terminal

    result = measure(LINK_PROFILES[link_name], episodes, first_seed, outage_s, out)
    if as_json:
        terminal.print_json(result)
        return result
    table = terminal.table(
        f"the two-host stack over the {link_name} link, {len(result.episodes)} episodes",
        ["episode", "seed", "cause", "contacts", *map(terminal.number, ("actions", "wall s"))],
    )
    for r in result.episodes:
        table.add_row(
            str(r.episode), str(r.seed), r.cause, str(r.contacts), str(r.actions), f"{r.wall_s:.1f}"
        )
    console = terminal.console()
    console.print(table)
    c, s, h, lat = result.commands, result.staleness, result.holds, result.chunk_latency
    outages = ", ".join(
        f"{o.cut_s:.1f} s {'held' if o.held else 'NOT held'}, resumed "
        + (f"{o.resumed_after_s:.2f} s after" if o.resumed_after_s is not None else "never")
        for o in result.outages
    )
    latency = (
        f"p50 {lat.p50_ms:.1f}, p95 {lat.p95_ms:.1f}, p99 {lat.p99_ms:.1f}, max {lat.max_ms:.1f} ms"
        if lat.samples
        else "none"
    )
    lines = [
        f"success {result.success_rate:.0f} %; contacts {result.contacts}",
        f"commands executed {c.executed}: twice {c.executed_twice}, out of order {c.executed_out_of_order}; "
        f"the sim's ledger: duplicated {c.duplicated}, lost {c.lost}, reissued {c.reissued}, "
        f"refused {c.refused}",
        f"chunks {s.chunks}: accepted {s.chunks_accepted}, refused {s.chunks_refused}; actions dropped "
        f"as stale {s.actions_stale} (due before their chunk arrived: {s.stale_on_arrival}, in "
        f"{s.stale_chunks} chunks; executed anyway: {s.stale_executed})",
        f"holds {h.holds}, stops {h.stops}, recoveries {h.recoveries} (the longest {h.longest_s:.2f} s); "
        f"outages: {outages or 'none'}",
        f"chunk latency (the policy's send, compute host -> receipt, robot host), {lat.samples} chunks: "
        + latency,
        f"delay spikes applied {result.spikes}; wrote {out / 'network.json'}",
    ]
    console.print("\n".join(lines), highlight=False)
    return result
