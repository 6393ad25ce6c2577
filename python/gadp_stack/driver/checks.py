"""The checks of the driver contract's clauses (`contract.py`), one function each: it drives a
running driver through its clause over the bus (`probe.DriverProbe`) and returns what it
measured, or raises `ClauseFailed` saying what the driver did instead. Every check that moves the
arm starts its own episode, so a broken clause does not carry over into the next. The tolerances
are named here, each with why."""

from __future__ import annotations

import json
import math
import time

import msgspec
import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.core import GripperProfile
from gadp_stack.driver.probe import DriverProbe, action, expect
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.sim.motion import RESYNC_DISTANCE_M

# A rate is met within this fraction of the profile's (a loaded host renders late now and then).
RATE_TOLERANCE = 0.2
HEARTBEAT_RATE_MIN = 0.5  # of heartbeat_hz, at least
# The robot clock advances with the wall clock within this fraction: the controller extrapolates
# it from its own monotonic clock between states.
CLOCK_RATE_TOLERANCE = 0.2
# A header's wall stamp within this of the probe's clock (same host: one clock).
STAMP_TOLERANCE_S = 1.0
# A move lands where the action said within this (the arm settles under a millimetre).
MOVE_TOLERANCE_M = 0.002
# An arm holding its target drifts less than this over the hold.
HOLD_DRIFT_M = 0.001
MEASURE_S = 2.0  # each rate is measured over this long
STARVED_S = 2.0  # no command for this long: the profile's default `max_starved_s`
EPISODE_END_REASONS = ("success", "reflex", "max_actions", "superseded")
FOREIGN_PROFILE_ID = "G9@0000000000000000"  # no gripper profile has this id
# Cell-frame coordinates in metres stay within this of the arm's base (a cell is a few metres
# across; millimetres would read as thousands).
CELL_EXTENT_M = 3.0
JAW_MAX_M = 0.3


def _rate(p: DriverProbe, since: float, until: float) -> tuple[float, float]:
    """States per second of the robot clock over [since, until] (its pace against the wall's is
    the state-fields clause's), and the longest wall-clock gap between two of them (s)."""
    got = [r for r in p.received(msg.RobotState, since) if r.mono <= until]
    expect(len(got) >= 2, f"{len(got)} states in {until - since:.1f} s")
    robot_s = got[-1].message.sim_time_s - got[0].message.sim_time_s
    expect(robot_s > 0, f"the robot clock stood still over {until - since:.1f} s")
    gap = float(np.max(np.diff([since, *(r.mono for r in got), until])))
    return (len(got) - 1) / robot_s, gap


def _expect_rate(rate: float, want: float, what: str) -> None:
    expect(
        abs(rate - want) <= RATE_TOLERANCE * want,
        f"{what}: {rate:.1f}/s, expected {want:g}/s within {RATE_TOLERANCE:.0%}",
    )


def check_announce(p: DriverProbe) -> str:
    expect(p.alive, f"no liveliness token on {p.keys.alive('sim')}")
    t0 = time.monotonic()
    time.sleep(MEASURE_S)
    beats = p.of(msg.Heartbeat, t0)
    rate, want = len(beats) / MEASURE_S, p.rates.heartbeat_hz
    # A beat is due once per period of the node's own loop, which a slow tick delays; the
    # supervisor restarts a node only after seconds of silence.
    expect(rate >= HEARTBEAT_RATE_MIN * want, f"{rate:.1f} heartbeats/s on health/sim (profile {want:g} Hz)")
    last = beats[-1]
    expect(
        last.pid > 0 and last.header.node == "sim",
        f"heartbeat from node {last.header.node!r}, pid {last.pid}",
    )
    return f"token declared; {rate:.1f} heartbeats/s; pid {last.pid}"


def check_state_rate(p: DriverProbe) -> str:
    p.start_episode()
    t0 = time.monotonic()
    time.sleep(MEASURE_S)
    idle, idle_gap = _rate(p, t0, time.monotonic())
    t1 = time.monotonic()
    for _ in range(int(MEASURE_S / p.rates.action_period_s)):
        p.send(p.command(action(dz=0.005)))
    time.sleep(MEASURE_S)
    busy, busy_gap = _rate(p, t1, time.monotonic())
    want, gap_max = p.rates.state_hz, p.robot_state_timeout_s / 2
    _expect_rate(idle, want, "states while idle")
    _expect_rate(busy, want, "states while running actions")
    gap = max(idle_gap, busy_gap)
    # Half the controller's timeout: the other half is the network's.
    expect(gap <= gap_max, f"a {gap:.3f} s gap between states (at most {gap_max:g} s)")
    return (
        f"{idle:.1f}/s idle, {busy:.1f}/s running (robot clock; profile {want:g} Hz); longest gap {gap:.3f} s"
    )


def check_state_fields(p: DriverProbe) -> str:
    mounted = p.gripper_on_arm().profile_id
    p.start_episode()
    t0 = time.monotonic()
    p.run(p.command(action(dx=0.01)))
    time.sleep(p.rates.action_period_s)
    got = p.received(msg.RobotState, t0)
    states = [r.message for r in got]
    for r, s in zip(got, states, strict=True):
        h = s.header
        expect(h.node == "sim", f"state from node {h.node!r}")
        expect(h.profile_id == mounted, f"state for gripper {h.profile_id}, {mounted} is mounted")
        expect(h.episode == p.episode, f"state of episode {h.episode} in episode {p.episode}")
        skew = abs(h.stamp_ns - r.wall_ns) / 1e9
        expect(skew <= STAMP_TOLERANCE_S, f"header stamp {skew:.3f} s off the wall clock")
        _expect_pose(s)
    seqs = [s.header.seq for s in states]
    expect(all(b > a for a, b in zip(seqs, seqs[1:], strict=False)), "header.seq not increasing")
    clock = [s.sim_time_s for s in states]
    expect(all(b >= a for a, b in zip(clock, clock[1:], strict=False)), "sim_time_s ran backwards")
    ratio = (clock[-1] - clock[0]) / (got[-1].mono - got[0].mono)
    expect(
        abs(ratio - 1.0) <= CLOCK_RATE_TOLERANCE,
        f"the robot clock ran at {ratio:.2f} of the wall clock (within {CLOCK_RATE_TOLERANCE:.0%})",
    )
    return f"{len(states)} states: headers, metres, radians; robot clock at {ratio:.2f} of the wall's pace"


def _expect_pose(s: msg.RobotState) -> None:
    """Units and frames of one state: metres in the cell frame, radians, the jaw in metres."""
    tcp, origin, proprio = s.tcp.numpy(), s.planning_origin.numpy(), s.proprio.numpy()
    expect(
        np.all(np.abs(tcp) < CELL_EXTENT_M) and tcp[2] > 0.0,
        f"tcp {tcp.round(4).tolist()}: not metres above the table",
    )
    off = float(np.linalg.norm(origin - tcp))
    expect(
        off <= RESYNC_DISTANCE_M + 1e-9,
        f"planning_origin {off:.4f} m from the tcp (at most {RESYNC_DISTANCE_M} m)",
    )
    expect(
        np.all(np.abs(proprio[3:6]) <= math.pi + 1e-6),
        f"proprio angles {proprio[3:6].round(3).tolist()}: not radians",
    )
    expect(0.0 <= proprio[6] <= JAW_MAX_M, f"jaw width {proprio[6]:.4f}: not metres")
    expect(
        float(np.linalg.norm(proprio[:3] - tcp)) < JAW_MAX_M, "proprio's position is not the tcp's in metres"
    )


def check_frames(p: DriverProbe) -> str:
    from gadp_stack.policy.checkpoint import read_config

    self_filter = read_config(p.profile.checkpoint_path).self_filter
    p.start_episode()
    t0 = time.monotonic()
    time.sleep(MEASURE_S)
    idle = p.of(msg.Frame, t0)
    expect(len(idle) >= 2, f"{len(idle)} idle frames in {MEASURE_S:g} s")
    # On the robot clock, from the intervals (no edge effects).
    rate = (len(idle) - 1) / (idle[-1].sim_time_s - idle[0].sim_time_s)
    _expect_rate(rate, 1.0 / p.rates.action_period_s, "idle frames per second of the robot clock")
    c = p.command(action(dy=0.01))
    t1 = time.monotonic()
    p.run(c)
    time.sleep(p.rates.action_period_s)
    ends = [f for f in p.of(msg.Frame, t1) if f.event == "action_end"]
    # At most one per action (a frame is newest-wins: one lost to congestion is not resent).
    expect(
        len(ends) <= 1 and all(f.last_command_seq == c.cmd_seq for f in ends),
        f"action_end frames for {[f.last_command_seq for f in ends]} after command {c.cmd_seq}",
    )
    after = [f for f in p.of(msg.Frame, t1) if f.last_command_seq == c.cmd_seq]
    expect(bool(after), f"no frame after command {c.cmd_seq} within an action period of its end")
    expect(all(f.event == "idle" for f in idle), f"events {sorted({f.event for f in idle})} while idle")
    for f in [*idle, *ends]:
        expect(f.idle and f.header.episode == p.episode, f"frame idle={f.idle}, episode {f.header.episode}")
        expect(
            f.camera_time_s <= f.sim_time_s + 1e-9,
            f"camera_time_s {f.camera_time_s} after sim_time_s {f.sim_time_s}",
        )
        cloud, depth = f.point_cloud.numpy(), f.wrist_depth.numpy()
        expect(len(cloud) > 0 and np.all(np.abs(cloud) < CELL_EXTENT_M), "point cloud empty or not metres")
        expect(np.all(depth >= 0) and np.all(depth < CELL_EXTENT_M * 3), "wrist depth not metres")
        expect(
            f.point_cloud_self_filtered == self_filter,
            f"point_cloud_self_filtered {f.point_cloud_self_filtered}; the checkpoint's: {self_filter}",
        )
    return f"{rate:.1f} idle frames/s; a frame after the action; metres; self-filtered {self_filter}"


def check_episode_start(p: DriverProbe) -> str:
    previous = p.start_episode()
    before = p.counters()
    bad = {
        "a negative seed": b'{"episode": 7, "seed": -1}',
        "an unknown field": b'{"episode": 7, "seed": 1, "speed": 2}',
        "not JSON": b"episode 7 please",
        "an object the driver does not ship": b'{"episode": 7, "seed": 1, "object": "no_such_object"}',
    }
    for what, payload in bad.items():
        reply = p.query(p.keys.episode_start, payload)
        expect(reply.err is not None, f"a request with {what} was accepted")
    p.expect_counted(before, "refused:sim/episode/start", len(bad))
    expect(p.state().header.episode == previous.episode, "a refused request changed the episode")
    started = p.start_episode()
    expect(started.episode == p.episode, f"EpisodeStarted.episode {started.episode}, asked {p.episode}")
    expect(
        started.profile_id == p.state().header.profile_id,
        "EpisodeStarted.profile_id is not the mounted gripper's",
    )
    t0 = time.monotonic()
    frame = p.wait_for(lambda: [f for f in p.of(msg.Frame, t0) if f.header.episode == p.episode], 2.0)
    expect(frame is not None, "no frame of the new episode within 2 s")
    return f"{len(bad)} bad requests answered with errors and counted; the episode starts, its frame follows"


def check_execute(p: DriverProbe) -> str:
    p.start_episode()
    s0 = p.idle_state()
    c = p.command(action(dz=0.02))
    sent = p.send(c)
    started = p.wait_for(
        lambda: [r for r in p.received(msg.RobotState, sent) if r.message.last_command_seq == c.cmd_seq], 1.0
    )
    expect(started is not None, f"command {c.cmd_seq} did not start within 1 s")
    expect(not started[0].message.idle, "the first state reporting the command says idle")
    ran = p.wait_done(c.cmd_seq, sent)
    expect(ran is not None, f"command {c.cmd_seq} never reported over")
    duration, period = ran.ended - ran.started, p.rates.action_period_s
    expect(
        0.8 * period <= duration <= 2.0 * period, f"the action took {duration:.3f} s (period {period:g} s)"
    )
    s1 = p.idle_state()
    moved = s1.planning_origin.numpy() - s0.planning_origin.numpy()
    err = float(np.linalg.norm(moved - c.action.numpy()[:3]))
    expect(err <= MOVE_TOLERANCE_M, f"moved {moved.round(4).tolist()} m for {c.action.numpy()[:3].tolist()}")
    settle = float(np.linalg.norm(s1.tcp.numpy() - s1.planning_origin.numpy()))
    expect(settle <= MOVE_TOLERANCE_M, f"the tcp rests {settle:.4f} m from its target")
    latency = started[0].mono - sent
    return f"started after {latency * 1e3:.0f} ms, ran {duration:.3f} s, landed within {err * 1e3:.2f} mm"


def check_order(p: DriverProbe) -> str:
    p.start_episode()
    s0 = p.idle_state()
    commands = [p.command(action(dz=0.01)) for _ in range(3)]
    t0 = time.monotonic()
    for c in commands:
        p.send(c)
    last = p.wait_done(commands[-1].cmd_seq, t0)
    expect(last is not None, f"command {commands[-1].cmd_seq} never reported over")
    time.sleep(p.rates.action_period_s)
    runs = p.actions_run(t0)
    ran = [a.cmd_seq for a in runs]
    expect(ran == [c.cmd_seq for c in commands], f"ran {ran}, sent {[c.cmd_seq for c in commands]}")
    shortest = min(a.ended - a.started for a in runs)
    expect(shortest >= 0.6 * p.rates.action_period_s, f"an action ran {shortest:.3f} s: merged, not queued")
    moved = p.idle_state().planning_origin.numpy()[2] - s0.planning_origin.numpy()[2]
    expect(abs(moved - 0.03) <= MOVE_TOLERANCE_M, f"three 0.01 m steps moved {moved:.4f} m")
    return f"ran {ran} in order, one action period each"


def check_duplicate(p: DriverProbe) -> str:
    p.start_episode()
    c = p.command(action(dx=0.01))
    p.run(c)
    p.idle_state()
    before = p.counters()
    p.expect_not_run("a second copy of a command it ran", msg.encode(c))
    p.expect_counted(before, "commands_duplicated")
    reissued = p.command(action(dx=0.01), seq=c.cmd_seq)  # another stamp: a restarted controller's
    p.expect_not_run("the id of a command it ran, from another sender", reissued)
    p.expect_counted(before, "commands_reissued")
    return f"command {c.cmd_seq} ran once; its copy and its reissue were not run, each counted"


def check_stale(p: DriverProbe) -> str:
    p.start_episode()
    late = p.command(action(dx=0.01))
    newer = p.command(action(dx=0.01))
    before = p.counters()
    p.run(newer)
    p.expect_counted(before, "commands_lost")
    p.idle_state()
    p.expect_not_run(f"command {late.cmd_seq}, arriving after {newer.cmd_seq}", late)
    return f"{late.cmd_seq} after {newer.cmd_seq}: not run; the gap counted as lost"


def check_foreign(p: DriverProbe) -> str:
    p.start_episode()
    before = p.counters()
    p.expect_not_run("a command for another episode", p.command(action(dx=0.01), episode=p.episode + 1000))
    p.expect_counted(before, "commands_refused")
    p.expect_not_run(
        "a command for another gripper", p.command(action(dx=0.01), profile_id=FOREIGN_PROFILE_ID)
    )
    p.expect_counted(before, "commands_refused", 2)
    p.run(p.command(action(dx=0.01)))
    return "commands for another episode or gripper refused and counted; the next for this one ran"


def check_malformed(p: DriverProbe) -> str:
    p.start_episode()
    pid, before = p.of(msg.Heartbeat)[-1].pid, p.counters()

    def changed(**fields) -> bytes:
        return msg.encode(msgspec.structs.replace(p.command(action(dx=0.01)), **fields))

    beat = msg.Heartbeat(
        header=msg.header("controller", 1, "", p.episode), pid=1, uptime_s=0.0, restarts=0, counters={}
    )
    good_header = p.command(action()).header
    bad = {
        "undecodable bytes": b"\xc1 not MessagePack",
        "another message type": msg.encode(beat),
        "an action of shape (3,)": changed(action=msg.Array.of(np.zeros(3))),
        "an execute without an action": changed(action=None),
        "schema version 2": changed(header=msgspec.structs.replace(good_header, schema=2)),
        "a payload over the input limit": b"\x00" * (p.max_message_bytes + 1),
    }
    p.expect_not_run(f"one of: {', '.join(bad)}", *bad.values())
    p.expect_counted(before, "refused:controller/cmd", len(bad))
    expect(p.of(msg.Heartbeat)[-1].pid == pid, "the driver restarted")
    return f"{len(bad)} malformed payloads not run, each counted; the driver kept running"


def check_non_finite(p: DriverProbe) -> str:
    p.start_episode()
    s0, before = p.idle_state(), p.counters()
    non_finite = []
    for channel, value in ((0, math.nan), (2, math.inf), (7, -math.inf)):
        a = action(dx=0.01)
        a[channel] = value
        non_finite.append(p.command(a))
    p.expect_not_run("an action with NaN or Inf", *non_finite)
    p.expect_counted(before, "refused:controller/cmd", 3)
    drift = float(np.linalg.norm(p.idle_state().tcp.numpy() - s0.tcp.numpy()))
    expect(drift <= HOLD_DRIFT_M, f"the arm moved {drift:.4f} m")
    return "NaN and Inf actions not run, each counted; the arm did not move"


def check_limits(p: DriverProbe) -> str:
    lim = p.arm_limits
    p.start_episode()
    s0 = p.idle_state()
    p.run(p.command(action(dx=-0.3, dz=0.5)))
    s1 = p.idle_state()
    moved = s1.planning_origin.numpy() - s0.planning_origin.numpy()
    expect(
        np.all(np.abs(moved) <= lim.step_m + MOVE_TOLERANCE_M),
        f"moved {moved.round(4).tolist()} m for one action (the arm's step is {lim.step_m} m)",
    )
    goal = s1.planning_origin.numpy()
    inside = np.all(goal >= np.array(lim.target_min_m) - MOVE_TOLERANCE_M) and np.all(
        goal <= np.array(lim.target_max_m) + MOVE_TOLERANCE_M
    )
    expect(inside, f"target {goal.round(4).tolist()} outside the arm's box")
    return f"a (-0.3, 0, 0.5) m action moved {moved.round(4).tolist()} m (step {lim.step_m} m)"


def check_hold(p: DriverProbe) -> str:
    p.start_episode()
    p.run(p.command(action(dz=0.01)))
    s0 = p.idle_state()
    t0 = time.monotonic()
    for kind in ("hold", "stopped"):  # the controller's numbering: the id of the last command sent
        p.send(p.command(None, kind=kind, seq=p.cmd_seq))
    time.sleep(STARVED_S)
    states, frames = p.of(msg.RobotState, t0), p.of(msg.Frame, t0)
    expect(all(s.idle for s in states), "the arm reported an action running while held")
    expect(
        {s.last_command_seq for s in states} == {s0.last_command_seq}, "last_command_seq changed while held"
    )
    drift = max(float(np.linalg.norm(s.tcp.numpy() - s0.tcp.numpy())) for s in states)
    expect(drift <= HOLD_DRIFT_M, f"the held arm drifted {drift * 1e3:.2f} mm")
    _, gap = _rate(p, t0, time.monotonic())
    expect(gap <= p.robot_state_timeout_s / 2, f"a {gap:.3f} s gap between states while held")
    expect(
        len(frames) >= STARVED_S / p.rates.action_period_s / 2, f"{len(frames)} idle frames in {STARVED_S} s"
    )
    expect(
        not [e for e in p.of(msg.EpisodeEnd, t0) if e.header.episode == p.episode],
        "the episode ended while held",
    )
    return f"held {STARVED_S:g} s (hold, stopped, no command): drift {drift * 1e3:.3f} mm; states, frames on"


def check_episode_end(p: DriverProbe) -> str:
    p.start_episode(max_actions=2)
    t0 = time.monotonic()
    commands = [p.command(action(dx=0.01)) for _ in range(3)]
    for c in commands:
        p.send(c)
    ends = p.wait_for(
        lambda: [e for e in p.of(msg.EpisodeEnd, t0) if e.header.episode == p.episode],
        4 * p.rates.action_period_s + 2,
    )
    expect(ends is not None, f"no episode_end for episode {p.episode} after max_actions=2 actions")
    end = ends[0]
    expect(end.reason == "max_actions", f"reason {end.reason!r}, expected 'max_actions'")
    outcome = json.loads(end.outcome_json)
    expect(
        isinstance(outcome, dict) and isinstance(outcome.get("success"), bool),
        "outcome_json has no boolean success",
    )
    expect(outcome.get("actions") == 2, f"outcome_json says {outcome.get('actions')} actions, 2 ran")
    unrun = [commands[2].cmd_seq]
    expect(
        end.unexecuted_commands == unrun,
        f"unexecuted_commands {end.unexecuted_commands}, expected {unrun} (received, never run)",
    )
    before = p.counters()
    p.expect_not_run("a command for the ended episode", p.command(action(dx=0.01)))
    p.expect_counted(before, "commands_refused")
    p.start_episode()
    superseded, t1 = p.episode, time.monotonic()
    p.start_episode()
    got = p.wait_for(lambda: [e for e in p.of(msg.EpisodeEnd, t1) if e.header.episode == superseded], 2.0)
    expect(
        got is not None and got[0].reason == "superseded", f"episode {superseded}, replaced, reported {got}"
    )
    expect(
        all(e.reason in EPISODE_END_REASONS for e in p.of(msg.EpisodeEnd)),
        "an episode_end reason not in the contract",
    )
    return f"max_actions end with outcome, unexecuted {unrun}; late command refused; superseded reported"


def check_swap(p: DriverProbe) -> str:
    mounted = p.gripper_on_arm()
    expect(
        mounted.profile_id == p.state().header.profile_id,
        "sim/gripper and the states name different grippers",
    )
    expect(
        GripperProfile.from_yaml(mounted.profile_yaml, mounted.source).id == mounted.profile_id,
        "the reply's YAML is not the reply's profile",
    )
    other_path = next(
        g for g in sorted(GRIPPER_DIR.glob("G*.yaml")) if GripperProfile.load(g).id != mounted.profile_id
    )
    other = GripperProfile.load(other_path)
    p.start_episode()
    refused = p.query(
        p.keys.sim_gripper, msg.to_json(msg.GripperRequest(profile_yaml="name: [", source="<check>"))
    )
    expect(refused.err is not None, "a profile that is not YAML was mounted")
    expect(p.state().header.profile_id == mounted.profile_id, "a refused swap changed the gripper")
    t0 = time.monotonic()
    on = p.gripper_on_arm(
        msg.to_json(msg.GripperRequest(profile_yaml=other_path.read_text(), source=str(other_path)))
    )
    expect(on.profile_id == other.id, f"swapped to {on.profile_id}, asked {other.id}")
    swapped = p.wait_for(lambda: p.of(msg.RobotState, t0) and p.state().header.profile_id == other.id, 1.0)
    expect(swapped is not None, f"states still name {p.state().header.profile_id} after the swap")
    t1 = time.monotonic()
    frame = p.wait_for(lambda: [f for f in p.of(msg.Frame, t1) if f.header.profile_id == other.id], 2.0)
    expect(frame is not None, "no frame for the new gripper within 2 s")
    before = p.counters()
    p.expect_not_run(
        "a command for the old gripper", p.command(action(dz=0.01), profile_id=mounted.profile_id)
    )
    p.expect_counted(before, "commands_refused")
    p.run(p.command(action(dz=0.01)))
    back = p.gripper_on_arm(
        msg.to_json(msg.GripperRequest(profile_yaml=mounted.profile_yaml, source=mounted.source))
    )
    expect(back.profile_id == mounted.profile_id, "the swap back did not mount the first gripper")
    return f"{mounted.name} -> {on.name} ({on.swap_s:.3f} s) -> {back.name}; old-gripper command refused"


def check_restart(p: DriverProbe) -> str:
    pid = p.of(msg.Heartbeat)[-1].pid
    p.driver.kill()
    gone = p.wait_for(lambda: not p.alive, p.profile.spec.zenoh[p.host].lease_ms / 1e3 + 2.0)
    expect(gone is not None, "the liveliness token outlived the process")
    t0 = time.monotonic()
    p.driver.start(restarts=1)
    back = p.wait_for(
        lambda: [b for b in p.of(msg.Heartbeat, t0) if b.pid != pid] and p.alive and p.of(msg.RobotState, t0),
        p.startup_timeout_s,
    )
    expect(back is not None, f"not back within {p.startup_timeout_s:g} s:\n{p.driver.log_tail()}")
    up_s = time.monotonic() - t0
    beat = [b for b in p.of(msg.Heartbeat, t0) if b.pid != pid][-1]
    expect(beat.restarts == 1, f"heartbeat restarts {beat.restarts} after one restart")
    expect(
        p.gripper_on_arm().profile_id == p.state().header.profile_id, "sim/gripper and the states disagree"
    )
    before = p.counters()
    p.expect_not_run("a command before any episode of the restarted driver", p.command(action(dz=0.01)))
    p.expect_counted(before, "commands_refused")
    p.start_episode()
    p.run(p.command(action(dz=0.01)))
    return (
        f"back in {up_s:.1f} s (restarts 1); no episode until asked; then ran the controller's numbering on"
    )
