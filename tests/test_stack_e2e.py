"""End to end on the real stack: separate node processes over real Zenoh sessions, the real
MuJoCo Panda and the shipped policy. One launch covers an episode with a gripper hot-swap, a
refused bad gripper, a kill -9 of the policy mid-episode, and Ctrl-C; the artefacts it leaves are
then checked (replay determinism, commands executed once each, the recording)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bus_fuzz import Templates, hostile_payload, oversized_payload
from conftest import free_ports
from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import read_records
from gadp_stack.experiments.bench.stack import stack_figures
from gadp_stack.paths import REPO_ROOT
from gadp_stack.stack.replay import replay_journal
from stack_harness import (
    CLI_START_S,
    GADP,
    MAX_MESSAGE_BYTES,
    SWAP_TIMEOUT_S,
    BusWatch,
    new_namespace,
    pid_exists,
    start_run,
    stop_run,
)

pytestmark = [pytest.mark.stack, pytest.mark.slow]

STARTUP_S = 90.0
# Hostile messages published during the run (GADP_FUZZ_CASES=10000 for the measurement).
FUZZ_CASES = int(os.environ.get("GADP_FUZZ_CASES", "1500"))
FUZZ_QUERIES = 30  # per queryable
QUERY_TIMEOUT_S = 10.0  # a loaded node answers a garbage query within its loop's next pass
SETTLE_S = 30.0  # how long the nodes may take to work through the flood's backlog
SETTLED_FOR_S = 1.0  # refusal counts unchanged this long (5 heartbeats at 5 Hz) count as settled
G3 = REPO_ROOT / "configs" / "grippers" / "G3.yaml"
BAD_GRIPPER = REPO_ROOT / "tests" / "fixtures" / "grippers" / "invalid-nan.yaml"


def fuzz_bus(watch: BusWatch) -> tuple[dict[str, int], dict[str, int]]:
    """Publishes `FUZZ_CASES` hostile payloads (hypothesis, from the run's own messages) over the
    keys the nodes subscribe to, a few oversized ones on each, and garbage requests to every
    queryable. Returns the cases sent per key, and per queryable the garbage queries that got no
    error reply (a refusal answers, it never leaves the client waiting)."""
    k = watch.keys
    topics = [k.robot_state, k.frame, k.observation, k.chunk, k.command, k.controller_status]
    topics += [k.gripper_mounted, k.episode_end, k.heartbeat("policy")]
    with watch.lock:
        templates = [msg.encode(m) for _, _, m in watch.messages[-400:]]
    templates = Templates({type(msg.decode(t)): t for t in templates}.values())
    sent: dict[str, int] = {}
    publishers = {t: watch.session.declare_publisher(t) for t in topics}

    @settings(
        max_examples=FUZZ_CASES,
        database=None,
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(st.sampled_from(topics), hostile_payload(templates))
    def publish(topic, payload):
        publishers[topic].put(payload)
        sent[topic] = sent.get(topic, 0) + 1

    publish()
    harmless = msg.encode(
        msg.GripperMounted(header=msg.header("fuzz", 0, "", -1), name="x", profile_yaml="", source="")
    )
    for topic in topics:
        publishers[topic].put(oversized_payload(harmless, MAX_MESSAGE_BYTES))
    garbage = [b"\xff\x00", b"{}", b'{"episode": -1}', b"[1, 2]", b'{"profile_yaml": 3}']
    pending: list[tuple[str, object]] = []
    for key in (k.episode_start, k.sim_gripper, k.gripper_set):
        bodies = [garbage[i % len(garbage)] for i in range(FUZZ_QUERIES - 1)] + [
            b"x" * (MAX_MESSAGE_BYTES + 1)
        ]
        for body in bodies:
            assert refused_request(body)
            pending.append((key, watch.session.get(key, payload=body, timeout=QUERY_TIMEOUT_S)))
            sent[key] = sent.get(key, 0) + 1
    unanswered: dict[str, int] = {}
    for key, replies in pending:  # every query answered (or timed out) before the counts are read
        if not any(r.err is not None for r in replies):
            unanswered[key] = unanswered.get(key, 0) + 1
    return sent, unanswered


def refusals_of(counters: dict[str, int]) -> dict[str, int]:
    """The counts of what a node refused (its other counters, ticks and frames, move on)."""
    return {c: v for c, v in counters.items() if "refused" in c}


def settled_counters(watch: BusWatch, nodes, since: float) -> dict[str, dict[str, int]]:
    """Each node's counters once its refusal counts have not changed for `SETTLED_FOR_S` of
    heartbeats after `since`: a node works through the flood's backlog after the last message was
    sent, so a fixed wait reads it too early (a 10 000-case run did). After `SETTLE_S` the last
    heartbeats are returned as they are."""
    deadline = time.monotonic() + SETTLE_S
    changed: dict[str, tuple[dict, float]] = {}  # per node: its refusals, and since when
    while True:
        now = time.monotonic()
        latest = {}
        for n in nodes:
            beats = [b.counters for b in watch.of(msg.Heartbeat, since) if b.header.node == n]
            latest[n] = beats[-1] if beats else {}
            refusals = refusals_of(latest[n])
            if not beats or changed.get(n, (None, 0.0))[0] != refusals:
                changed[n] = (refusals if beats else None, now)
        settled = all(changed[n][0] is not None and now - changed[n][1] >= SETTLED_FOR_S for n in nodes)
        if settled or now > deadline:
            return latest
        time.sleep(0.1)


def refused_request(body: bytes) -> bool:
    for kind in (msg.EpisodeRequest, msg.GripperRequest):
        try:
            msg.from_json(body, kind, max_bytes=MAX_MESSAGE_BYTES)
            return False
        except msg.SchemaError:
            pass
    return True


@pytest.fixture(scope="module")
def session_run(tmp_path_factory):
    """Runs the scenario once; the tests below check its parts."""
    ns = new_namespace("e2e")
    run_dir = tmp_path_factory.mktemp("run")
    watch = BusWatch(ns)
    proc = start_run(ns, run_dir, "--episodes", "2")
    facts: dict = {"run_dir": run_dir, "watch": watch}
    try:
        watch.wait_for(
            lambda: {"sim", "controller", "perception", "policy", "recorder"} <= watch.alive,
            STARTUP_S,
            "all nodes alive",
        )
        pids = {
            n: watch.wait_for(
                lambda n=n: [b.pid for b in watch.of(msg.Heartbeat) if b.header.node == n],
                10,
                f"{n} heartbeat",
            )[-1]
            for n in ("sim", "controller", "perception", "policy", "recorder")
        }
        facts["pids"] = pids
        # Episode 0 starts; swap to G3 once the first chunk ran (before the grasp).
        watch.wait_for(
            lambda: [c for c in watch.of(msg.Command) if c.kind == "execute" and c.header.episode == 0],
            60,
            "first command",
        )
        t_swap = time.monotonic()
        swap = subprocess.run(
            [*GADP, "gripper", "set", str(G3), "--namespace", ns, "--timeout", str(SWAP_TIMEOUT_S)],
            capture_output=True,
            text=True,
            timeout=SWAP_TIMEOUT_S + CLI_START_S,
            cwd=REPO_ROOT,
        )
        facts["swap"], facts["t_swap"] = swap, t_swap
        facts["bad"] = subprocess.run(
            [*GADP, "gripper", "set", str(BAD_GRIPPER), "--namespace", ns],
            capture_output=True,
            text=True,
            timeout=CLI_START_S,
            cwd=REPO_ROOT,
        )
        # The same bad profile sent straight to the controller's queryable, as an outside client would.
        raw = msg.to_json(msg.GripperRequest(profile_yaml=BAD_GRIPPER.read_text(), source=str(BAD_GRIPPER)))
        facts["bad_raw"] = [
            r.err.payload.to_string() if r.ok is None else "accepted"
            for r in watch.session.get(watch.keys.gripper_set, payload=raw, timeout=10.0)
        ]
        facts["mounted_after_bad"] = watch.wait_for(
            lambda: [m for m in watch.of(msg.GripperMounted, time.monotonic() - 0.5)], 5, "mounted"
        )[-1].name
        # kill -9 of the policy mid-episode.
        time.sleep(1.0)
        t_kill = time.monotonic()
        os.kill(pids["policy"], signal.SIGKILL)
        facts["t_kill"] = t_kill
        facts["new_policy_pid"] = watch.wait_for(
            lambda: [
                b.pid
                for b in watch.of(msg.Heartbeat, t_kill)
                if b.header.node == "policy" and b.pid != pids["policy"]
            ],
            60,
            "policy restarted",
        )[-1]
        # The restarted policy plans again; then kill -9 of perception: same story.
        watch.wait_for(
            lambda: [c for c in watch.of(msg.ActionChunk, t_kill) if c.header.node == "policy"],
            60,
            "a chunk from the new policy",
        )
        t_kill_perception = time.monotonic()
        os.kill(pids["perception"], signal.SIGKILL)
        facts["t_kill_perception"] = t_kill_perception
        facts["new_perception_pid"] = watch.wait_for(
            lambda: [
                b.pid
                for b in watch.of(msg.Heartbeat, t_kill_perception)
                if b.header.node == "perception" and b.pid != pids["perception"]
            ],
            60,
            "perception restarted",
        )[-1]
        facts["resumed_after_perception"] = watch.wait_for(
            lambda: (
                [c for c in watch.of(msg.ActionChunk, t_kill_perception + 0.5) if c.header.episode == 0]
                or [e for e in watch.of(msg.EpisodeEnd) if e.header.episode == 0]
            ),
            60,
            "planning after the perception restart",
        )
        watch.wait_for(
            lambda: [e for e in watch.of(msg.EpisodeEnd) if e.header.episode == 0], 150, "end of episode 0"
        )
        watch.wait_for(
            lambda: [c for c in watch.of(msg.Command) if c.kind == "execute" and c.header.episode == 1],
            60,
            "episode 1 running",
        )
        # Hostile traffic on every key a node reads and every queryable, during episode 1.
        pids_before_fuzz = {
            n: watch.pid_of(n) for n in ("sim", "controller", "perception", "policy", "recorder")
        }
        t_fuzz = time.monotonic()
        facts["fuzz_cases"], facts["unanswered_queries"] = fuzz_bus(watch)
        facts["fuzz_s"] = time.monotonic() - t_fuzz
        facts["after_fuzz"] = watch.wait_for(
            lambda: (
                [
                    c
                    for c in watch.of(msg.Command, time.monotonic() - 0.2)
                    if c.kind == "execute" and c.header.episode == 1
                ]
                or [e for e in watch.of(msg.EpisodeEnd, t_fuzz) if e.header.episode == 1]
            ),
            60,
            "episode 1 going on after the fuzzing",
        )
        facts["counters_after_fuzz"] = settled_counters(watch, pids_before_fuzz, time.monotonic())
        facts["pids_before_fuzz"] = pids_before_fuzz
        # An exception in a Zenoh callback thread does not end a node: it would show in its log.
        facts["tracebacks_after_fuzz"] = {
            p.name: p.read_text(errors="replace").count("Traceback") for p in (run_dir / "logs").glob("*.log")
        }
        facts["pids_after_fuzz"] = {n: watch.pid_of(n) for n in pids_before_fuzz}
        # Ctrl-C during episode 1.
        t_int = time.monotonic()
        facts["output"] = stop_run(proc)
        facts["stop_s"] = time.monotonic() - t_int
        facts["code"] = proc.returncode
        yield facts
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        watch.close()


def test_swap_accepted_and_applied(session_run):
    swap = session_run["swap"]
    assert swap.returncode == 0, swap.stderr
    assert "mounted G3" in swap.stdout and "first chunk for it after" in swap.stdout
    watch = session_run["watch"]
    mounted = [m for m in watch.of(msg.GripperMounted) if m.name == "G3"]
    assert mounted, "the controller never announced G3"
    g3 = mounted[0].header.profile_id
    # After the mount, every command the controller sent is for G3 and every chunk it got for G0 was refused.
    first_g3 = min(t for t, _, m in watch.messages if isinstance(m, msg.GripperMounted) and m.name == "G3")
    later = [
        m
        for t, _, m in watch.messages
        if isinstance(m, msg.Command)
        and m.kind == "execute"
        and t > first_g3 + 0.05
        and m.header.episode == 0
    ]
    assert later and all(c.header.profile_id == g3 for c in later)
    end = [e for e in watch.of(msg.EpisodeEnd) if e.header.episode == 0][0]
    assert json.loads(end.outcome_json)["gripper"] == "G3"


def test_bad_gripper_refused_and_stack_keeps_working(session_run):
    bad = session_run["bad"]
    assert bad.returncode == 2
    assert "invalid-nan.yaml" in bad.stderr and "refused" in bad.stderr
    assert len(session_run["bad_raw"]) == 1 and "invalid-nan.yaml" in session_run["bad_raw"][0], session_run[
        "bad_raw"
    ]
    assert session_run["mounted_after_bad"] == "G3"
    watch = session_run["watch"]
    names = {m.name for m in watch.of(msg.GripperMounted)}
    assert names <= {"G0", "G3"}
    after = [c for c in watch.of(msg.Command, session_run["t_kill"]) if c.kind == "execute"]
    assert after, "no command ran after the refused swap"


def test_policy_killed_controller_holds_and_supervisor_restarts(session_run):
    watch, t_kill = session_run["watch"], session_run["t_kill"]
    assert session_run["new_policy_pid"] != session_run["pids"]["policy"]
    # The policy is down for seconds (restart, torch import, tracing): longer than the queued
    # actions (at most a chunk, 1.5 s + offset) plus max_starved_s, so the controller must have
    # stopped, and no action may have started between the queue running dry and the new policy's
    # first chunk.
    statuses = [
        (t, m.state) for t, _, m in watch.messages if isinstance(m, msg.ControllerStatus) and t >= t_kill
    ]
    assert any(state == "stopped" for _, state in statuses), (
        "the controller never stopped while the policy was down"
    )
    new_pid = session_run["new_policy_pid"]
    first_new_chunk = min(t for t, _, m in watch.messages if isinstance(m, msg.ActionChunk) and t > t_kill)
    gap = [
        m
        for t, _, m in watch.messages
        if isinstance(m, msg.Command) and m.kind == "execute" and t_kill + 2.0 < t < first_new_chunk
    ]
    assert not gap, f"commands {[c.cmd_seq for c in gap]} ran while the policy (now pid {new_pid}) was down"
    # Every command is finite and within the cell arm's step limit, also while the policy was down.
    from gadp_stack.cell_profile import default_cell
    from gadp_stack.stack.limits import CommandBounds

    step = CommandBounds.of(default_cell()).step_m
    for c in watch.of(msg.Command):
        if c.kind == "execute":
            a = c.action.numpy()
            assert all(abs(x) <= step + 1e-12 for x in a[:3])
    ends = [e for e in watch.of(msg.EpisodeEnd) if e.header.episode == 0]
    # Episode 0 ends one way or another; on a loaded machine the supervisor's wall-clock timeout
    # (`episode.timeout_s`) may end it first, and the sim then reports it superseded.
    assert ends and ends[0].reason in ("success", "max_actions", "reflex", "superseded")
    restarts = json.loads((session_run["run_dir"] / "outcomes.json").read_text())["restarts"]
    assert restarts == {"recorder": 0, "sim": 0, "controller": 0, "perception": 1, "policy": 1}


def test_perception_killed_is_restarted_and_planning_resumes(session_run):
    assert session_run["new_perception_pid"] != session_run["pids"]["perception"]
    assert session_run["resumed_after_perception"]


def test_ctrl_c_stops_everything(session_run):
    assert session_run["code"] == 130, session_run["output"]
    assert session_run["stop_s"] < 15
    for name, pid in {
        **session_run["pids"],
        "policy": session_run["new_policy_pid"],
        "perception": session_run["new_perception_pid"],
    }.items():
        assert not pid_exists(pid), f"{name} (pid {pid}) outlived the launcher"
    outcomes = json.loads((session_run["run_dir"] / "outcomes.json").read_text())["outcomes"]
    assert [o["episode"] for o in outcomes][:1] == [0]


def test_commands_executed_once_each_and_replay_identical(session_run):
    run_dir = session_run["run_dir"]
    report = replay_journal(run_dir / "controller.journal")
    assert report.identical, report.summary()
    assert report.commands > 10
    # The bus log: each execute command id appears once, ids increase, and the arm reported
    # starting every one of them (its last_command_seq walks through all of them).
    # Commands arriving after their episode ended are refused by the arm by design, and those
    # queued when it ended are listed in its EpisodeEnd: every other one must have run.
    cmds, done, ended = [], set(), {}
    for stamp, _key, payload in read_records(run_dir / "bus.log"):
        try:
            m = msg.decode(payload)
        except msg.SchemaError:
            continue
        if isinstance(m, msg.Command) and m.kind == "execute":
            cmds.append((stamp, m.header.episode, m.cmd_seq))
        elif isinstance(m, msg.RobotState):
            done.add(m.last_command_seq)
        elif isinstance(m, msg.EpisodeEnd):
            ended[m.header.episode] = stamp
            done.update(m.unexecuted_commands)
    ids = [c for _, _, c in cmds]
    assert ids == sorted(set(ids)), "a command id was sent twice or out of order"
    # Ctrl-C stops the arm too: a command sent in the last second may not have started.
    last = max(stamp for stamp, _, _ in cmds)
    live = [c for stamp, ep, c in cmds if stamp < min(ended.get(ep, float("inf")), last - 1_000_000_000)]
    assert set(live) <= done, f"commands never started by the arm: {sorted(set(live) - done)[:5]}"


def test_each_chunks_timing_adds_up(session_run):
    """From the observation's stamp to the chunk's arrival at the controller, the policy waited
    `wait_s` and planned `compute_s`: those two never add up to more than the whole (the bench's
    stack overhead is the rest)."""
    figures = stack_figures(session_run["run_dir"], tick_period_s=0.02)
    assert len(figures["wait_s"]) > 10
    assert min(figures["overhead_s"]) > -0.005, "a chunk's wait or compute exceeds its whole path"
    assert max(figures["wait_s"]) < 20.0  # for the arm's chunk or a swap, never the node's lifetime


def test_recording_written_and_readable_by_rerun(session_run, tmp_path):
    import sys
    from pathlib import Path

    run_dir = session_run["run_dir"]
    rrd = run_dir / "recording.rrd"
    rerun = Path(sys.executable).parent / "rerun"
    # The recorder streams without an RRD footer (recorder_node.open_recording says why), which
    # `rrd verify` reports by itself; `rrd optimize` writes the copy with a footer that a user
    # would archive, and every chunk of the stream must pass verification there.
    optimized = tmp_path / "recording-optimized.rrd"
    subprocess.run([str(rerun), "rrd", "optimize", str(rrd), "-o", str(optimized)], check=True, timeout=120)
    verify = subprocess.run(
        [str(rerun), "rrd", "verify", str(optimized)], capture_output=True, text=True, timeout=120
    )
    assert verify.returncode == 0, verify.stdout + verify.stderr
    printed = subprocess.run(
        [str(rerun), "rrd", "print", str(rrd)], capture_output=True, text=True, timeout=120
    ).stdout
    for entity in (
        "/world/point_cloud",
        "/perception/gstar",
        "/world/chunk/denoised",
        "/world/chunk/projected",
        "/world/table",
        "/world/keepout_boxes",  # the cell's, as the projection keeps the fingers out of them
        "/world/fingertip",
        "/safety/fingertip_above_table_m",
    ):
        assert entity in printed, f"{entity} missing from the recording"
    logs = {p.name for p in (run_dir / "logs").iterdir()}
    assert {"sim.log", "policy.log", "controller.log", "perception.log", "recorder.log"} <= logs


def test_invalid_launch_profile_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        (REPO_ROOT / "configs" / "profiles" / "sim.yaml")
        .read_text()
        .replace("controller_hz: 50", "controller_hz: fast")
    )
    r = subprocess.run(
        [*GADP, "run", str(bad), "--run-dir", str(tmp_path / "run")],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO_ROOT,
    )
    assert r.returncode == 2
    assert "bad.yaml" in r.stderr and "rates.controller_hz" in r.stderr


def test_fuzzed_bus_traffic_is_refused_and_every_node_stays_up(session_run):
    """Hostile payloads on every key a node reads and garbage queries to every queryable: no
    node exits or restarts, each counts what it refused, and the episode goes on."""
    cases = session_run["fuzz_cases"]
    assert sum(cases.values()) >= FUZZ_CASES
    assert session_run["unanswered_queries"] == {}, "a garbage query got no refusal"
    assert session_run["pids_after_fuzz"] == session_run["pids_before_fuzz"], "a node restarted"
    assert not any(session_run["tracebacks_after_fuzz"].values()), session_run["tracebacks_after_fuzz"]
    counters = session_run["counters_after_fuzz"]
    refusals = {n: sum(v for c, v in cs.items() if c.startswith("refused:")) for n, cs in counters.items()}
    print(f"fuzz: {sum(cases.values())} cases in {session_run['fuzz_s']:.1f} s; refusals counted {refusals}")
    for node in ("sim", "controller", "perception", "policy"):
        assert refusals[node] > 0, f"{node} counted no refusal: {counters[node]}"
    assert counters["sim"].get("refused:sim/episode/start", 0) >= 1
    assert counters["controller"].get("refused:gripper/set", 0) >= 1
    assert session_run["after_fuzz"]


def test_gadp_view_serves_the_recording_to_a_web_viewer(session_run):
    """`gadp view RUN --web` hosts rerun's web viewer with the run's recording (checked over HTTP:
    the viewer's page and its wasm; tests/test_view_web.py opens it in a browser)."""
    import urllib.request

    port, grpc = free_ports(2)
    viewer = subprocess.Popen(
        [*GADP, "view", str(session_run["run_dir"]), "--web", "--port", str(port), "--grpc-port", str(grpc)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,  # the viewer's own children go with its group
    )
    try:
        page = None
        deadline = time.monotonic() + 30
        while page is None and time.monotonic() < deadline and viewer.poll() is None:
            try:
                page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2).read().decode()
            except OSError:
                time.sleep(0.3)
        assert page is not None, f"no web viewer on port {port}"
        assert "Rerun" in page and "re_viewer" in page
        wasm = urllib.request.urlopen(f"http://127.0.0.1:{port}/re_viewer_bg.wasm", timeout=10).read()
        assert wasm[:4] == b"\0asm"
    finally:
        os.killpg(viewer.pid, signal.SIGINT)  # as Ctrl-C: rerun stops its servers
        try:
            viewer.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(viewer.pid, signal.SIGKILL)
            viewer.wait()
