"""The controller's and the supervisor's side of the bus, played against one driver process over
real Zenoh: it starts (and kills and restarts) the driver, records what the driver publishes,
sends commands and asks its queryables. The contract's checks (`contract.py`) use nothing else."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.bus.session import open_session
from gadp_stack.cell_profile import spec_of
from gadp_stack.core import ACTION_DIM
from gadp_stack.stack.profile import ResolvedProfile

STOP_GRACE_S = 5.0  # after SIGTERM, then SIGKILL
QUERY_TIMEOUT_S = 10.0
POLL_S = 0.01
LOG_TAIL_LINES = 15
SENDER = "controller"  # commands come from the controller's node name, as in the stack


class ClauseFailed(Exception):
    """A clause the driver broke; the message says what it did instead."""


def expect(condition: bool, detail: str) -> None:
    if not condition:
        raise ClauseFailed(detail)


@dataclass(frozen=True)
class Received:
    mono: float
    wall_ns: int
    message: object


@dataclass(frozen=True)
class RunAction:
    """One action as the states report it: its command, the first and last state saying it runs
    (monotonic receipt times)."""

    cmd_seq: int
    started: float
    ended: float


class DriverProcess:
    """The driver as its own process (`python -m gadp_stack.driver`), its output in `driver.log`."""

    def __init__(self, target: str, profile: ResolvedProfile, host: str, run_dir: Path) -> None:
        self.target, self.profile, self.host, self.run_dir = target, profile, host, run_dir
        self.log_path = run_dir / "driver.log"
        self.proc: subprocess.Popen | None = None

    def start(self, restarts: int = 0) -> None:
        argv = [sys.executable, "-m", "gadp_stack.driver", self.target, "--profile", str(self.profile.source)]
        argv += [
            "--run-dir",
            str(self.run_dir),
            "--host",
            self.host,
            "--namespace",
            self.profile.spec.namespace,
        ]
        env = {**os.environ, "GADP_RESTARTS": str(restarts)}  # what a supervisor's restart sets
        with self.log_path.open("a") as log:
            self.proc = subprocess.Popen(
                argv, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
            )

    @property
    def exit_code(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    def kill(self) -> None:
        """SIGKILL, as a crash or a power cut: nothing of the driver's runs after it."""
        self.proc.kill()
        self.proc.wait()

    def stop(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(STOP_GRACE_S)
        except subprocess.TimeoutExpired:
            self.kill()

    def log_tail(self) -> str:
        lines = self.log_path.read_text(errors="replace").splitlines() if self.log_path.exists() else []
        return "\n".join(lines[-LOG_TAIL_LINES:])


class DriverProbe:
    """What the driver publishes on `sim/state`, `sim/frame`, `sim/episode/end`, `health/sim` and
    its liveliness, with receipt times; commands and queries on its keys."""

    def __init__(self, profile: ResolvedProfile, host: str, driver: DriverProcess) -> None:
        spec = profile.spec
        self.profile, self.host, self.driver, self.keys = profile, host, driver, Keys(spec.namespace)
        self.rates = spec.rates
        self.arm_limits = spec_of(profile.cell).arm.limits
        self.robot_state_timeout_s = spec.node("controller").inputs.robot_state_timeout_s
        self.max_message_bytes = spec.node("sim").inputs.max_message_bytes
        self.startup_timeout_s = spec.startup_timeout_s
        self.first_seed = spec.episode.first_seed
        self.session = open_session(spec.zenoh[host])
        self._lock = threading.Lock()
        self._received: dict[type, list[Received]] = {
            k: [] for k in (msg.RobotState, msg.Frame, msg.EpisodeEnd, msg.Heartbeat)
        }
        self.alive_changes: list[tuple[float, bool]] = []
        self.episode = -1  # the episode the probe last started
        self.cmd_seq = 0  # the newest command id sent (the controller's numbering)
        self.seq = 0
        for key in (
            self.keys.robot_state,
            self.keys.frame,
            self.keys.episode_end,
            self.keys.heartbeat("sim"),
        ):
            self.session.declare_subscriber(key, self._on)
        self.session.liveliness().declare_subscriber(self.keys.alive("sim"), self._on_alive, history=True)
        self._publisher = self.session.declare_publisher(self.keys.command)

    def _on(self, sample) -> None:
        try:
            m = msg.decode(sample.payload.to_bytes(), str(sample.key_expr))
        except msg.SchemaError:
            return  # a malformed publication is missed, as a controller would miss it
        if type(m) in self._received:
            with self._lock:
                self._received[type(m)].append(Received(time.monotonic(), time.time_ns(), m))

    def _on_alive(self, sample) -> None:
        with self._lock:
            self.alive_changes.append((time.monotonic(), sample.kind == sample.kind.PUT))

    def close(self) -> None:
        self.session.close()

    # -- what the driver published ----------------------------------------------------------
    def received(self, kind: type, since: float = 0.0) -> list[Received]:
        with self._lock:
            return [r for r in self._received[kind] if r.mono >= since]

    def of(self, kind: type, since: float = 0.0) -> list:
        return [r.message for r in self.received(kind, since)]

    @property
    def alive(self) -> bool:
        with self._lock:
            return bool(self.alive_changes) and self.alive_changes[-1][1]

    def wait_for(self, predicate, timeout_s: float):
        """The first truthy value of `predicate()` within `timeout_s`, else None."""
        deadline = time.monotonic() + timeout_s
        while True:
            got = predicate()
            if got or time.monotonic() > deadline:
                return got or None
            time.sleep(POLL_S)

    def state(self, timeout_s: float = 2.0) -> msg.RobotState:
        """A state published from now on."""
        now = time.monotonic()
        got = self.wait_for(lambda: self.of(msg.RobotState, now), timeout_s)
        expect(got is not None, f"no state on {self.keys.robot_state} within {timeout_s} s")
        return got[-1]

    def idle_state(self, timeout_s: float = 3.0) -> msg.RobotState:
        """A state, published from now on, of the arm running no action."""
        now = time.monotonic()
        got = self.wait_for(lambda: [s for s in self.of(msg.RobotState, now) if s.idle], timeout_s)
        expect(got is not None, f"the arm reported no idle state within {timeout_s} s")
        return got[-1]

    def counters(self) -> dict[str, int]:
        """The counters of a heartbeat sent from now on."""
        now = time.monotonic()
        beats = self.wait_for(lambda: self.of(msg.Heartbeat, now), 3.0 / self.rates.heartbeat_hz)
        expect(beats is not None, f"no heartbeat on {self.keys.heartbeat('sim')} within a few periods")
        return beats[-1].counters

    def expect_counted(self, before: dict[str, int], name: str, times: int = 1) -> None:
        """The heartbeat's `name` counter rises by `times` from `before`."""
        want = before.get(name, 0) + times
        deadline = time.monotonic() + 5.0 / self.rates.heartbeat_hz
        while (now := self.counters().get(name, 0)) < want and time.monotonic() < deadline:
            pass  # each reading waits for the next heartbeat
        expect(
            now >= want, f"heartbeat counter {name!r} rose by {now - before.get(name, 0)}, expected {times}"
        )

    # -- episodes and the gripper ------------------------------------------------------------
    def query(self, key: str, payload: bytes | None):
        """The first reply to a query (`reply.ok` or `reply.err`); ClauseFailed when none came."""
        replies = list(self.session.get(key, payload=payload, timeout=QUERY_TIMEOUT_S))
        expect(bool(replies), f"no reply on {key} within {QUERY_TIMEOUT_S} s")
        return replies[0]

    def start_episode(self, max_actions: int = 90) -> msg.EpisodeStarted:
        """A new episode (the next number), the arm reset; waits for its first state."""
        self.episode += 1
        request = msg.EpisodeRequest(episode=self.episode, seed=self.first_seed, max_actions=max_actions)
        reply = self.query(self.keys.episode_start, msg.to_json(request))
        expect(
            reply.ok is not None,
            f"episode {self.episode} refused: {reply.err and reply.err.payload.to_string()}",
        )
        started = msg.from_json(reply.ok.payload.to_bytes(), msg.EpisodeStarted, self.keys.episode_start)
        now = time.monotonic()
        got = self.wait_for(
            lambda: [s for s in self.of(msg.RobotState, now) if s.header.episode == self.episode], 2.0
        )
        expect(got is not None, f"no state of episode {self.episode} within 2 s of its start")
        return started

    def gripper_on_arm(self, payload: bytes | None = None) -> msg.GripperOnArm:
        reply = self.query(self.keys.sim_gripper, payload)
        expect(
            reply.ok is not None,
            f"{self.keys.sim_gripper} refused: {reply.err and reply.err.payload.to_string()}",
        )
        return msg.from_json(reply.ok.payload.to_bytes(), msg.GripperOnArm, self.keys.sim_gripper)

    # -- commands ----------------------------------------------------------------------------
    def command(
        self,
        action: np.ndarray | None,
        kind: str = "execute",
        seq: int | None = None,
        episode: int | None = None,
        profile_id: str | None = None,
    ) -> msg.Command:
        """A command as the controller builds it: the next id (unless `seq`), stamped for the
        probe's episode and the gripper the arm reports (unless given)."""
        if seq is None:
            self.cmd_seq = max(self.cmd_seq, self.state().last_command_seq) + 1
            seq = self.cmd_seq
        if profile_id is None:
            profile_id = self.state().header.profile_id
        self.seq += 1
        header = msg.header(SENDER, self.seq, profile_id, self.episode if episode is None else episode)
        return msg.Command(
            header=header,
            cmd_seq=seq,
            kind=kind,
            action=None if action is None else msg.Array.of(np.asarray(action, dtype=np.float64)),
            chunk_seq=0,
            due=0.0,
            robot_time_s=0.0,
        )

    def send(self, command: msg.Command | bytes) -> float:
        """Publishes a command (or raw bytes) on the command key; returns when (monotonic)."""
        sent = time.monotonic()
        self._publisher.put(command if isinstance(command, bytes) else msg.encode(command))
        return sent

    def actions_run(self, since: float) -> list[RunAction]:
        """The actions the states report since `since`, in order: each run of states that say
        not idle with one last_command_seq. States, not frames: a frame, the newest-wins stream,
        may be lost to congestion; at state_hz one lost state leaves the run visible."""
        runs: list[RunAction] = []
        previous = None
        for r in self.received(msg.RobotState, since):
            s = r.message
            if s.idle:
                previous = None
                continue
            if previous is not None and runs[-1].cmd_seq == s.last_command_seq:
                runs[-1] = RunAction(s.last_command_seq, runs[-1].started, r.mono)
            else:
                runs.append(RunAction(s.last_command_seq, r.mono, r.mono))
            previous = s
        return runs

    def wait_done(self, cmd_seq: int, since: float) -> RunAction | None:
        """The action of command `cmd_seq` once a later state reports it over (idle, or a newer
        command running), within three action periods; None if it never ran or never ended."""

        def done():
            ran = [a for a in self.actions_run(since) if a.cmd_seq == cmd_seq]
            after = (
                [s for s in self.of(msg.RobotState, ran[0].ended) if s.idle or s.last_command_seq > cmd_seq]
                if ran
                else []
            )
            return ran[0] if after else None

        return self.wait_for(done, 3 * self.rates.action_period_s + 1.0)

    def run(self, command: msg.Command) -> RunAction:
        """Sends `command` and waits for its action to end."""
        sent = self.send(command)
        done = self.wait_done(command.cmd_seq, sent)
        expect(done is not None, f"command {command.cmd_seq} sent; the states never reported it run and over")
        return done

    def expect_not_run(self, what: str, *commands: msg.Command | bytes) -> None:
        """Sends `commands` and checks that no action starts (no state says one runs) within an
        action period."""
        sent = time.monotonic()
        for c in commands:
            self.send(c)
        time.sleep(self.rates.action_period_s)
        ran = sorted({a.cmd_seq for a in self.actions_run(sent)})
        expect(not ran, f"{what}: the arm ran it (last_command_seq {ran})")


def action(dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> np.ndarray:
    """A relative TCP translation in metres, no turn, the gripper open (channel 6 over channel 7)."""
    a = np.zeros(ACTION_DIM)
    a[:3] = dx, dy, dz
    a[6] = 1.0
    return a
