"""The `controller` node: runs ControllerCore at `controller_hz` on the robot clock, publishes
commands and status, serves `gripper/set` (validate, then swap at the next chunk boundary) and
`obstacles/set` (run-time keep-out boxes, from the next chunk and command), and journals every
input with its clock readings for replay."""

from __future__ import annotations

import dataclasses
import queue
import time
from pathlib import Path

import msgspec

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import RecordWriter, read_records
from gadp_stack.core import GripperProfile, ProfileError
from gadp_stack.stack.controller_core import (
    ClockFault,
    ControllerCore,
    ControllerSettings,
    JournalStart,
    SwapExpired,
    SwapOrder,
    SwapReply,
)
from gadp_stack.stack.node import Node

SIM_QUERY_TIMEOUT_S = 10.0
JOURNAL_NAME = "controller.journal"


class ControllerNode(Node):
    name = "controller"

    def __init__(self, profile, host, run_dir) -> None:
        super().__init__(profile, host, run_dir)
        self.settings = ControllerSettings.from_profile(self.spec, self.profile.cell)
        yaml_text, source = self._mounted_on_arm()
        self.core = ControllerCore(self.settings, yaml_text, source)
        self.profile_id = self.core.profile.id
        self.inputs = self.inbox("inputs")
        # The arm's swap answers: never dropped (a lost one would leave the controller swapping).
        self.swap_replies: queue.SimpleQueue = queue.SimpleQueue()
        self.session.declare_subscriber(
            self.keys.robot_state, lambda s: self._on_input("state", s, msg.RobotState)
        )
        self.session.declare_subscriber(
            self.keys.chunk, lambda s: self._on_input("chunk", s, msg.ActionChunk)
        )
        self.gripper_queries = self.session.declare_queryable(self.keys.gripper_set)
        self.obstacle_queries = self.session.declare_queryable(self.keys.obstacles_set)
        self.waiting_swaps: dict[str, tuple[object, float]] = {}  # request id -> (operator query, received)
        self.swap_deadline: float | None = None
        held = _obstacle_requests(run_dir / JOURNAL_NAME)
        self.journal = RecordWriter(run_dir / JOURNAL_NAME)
        self.journal.write(
            "init",
            0.0,
            0,
            msgspec.json.encode(JournalStart(dataclasses.asdict(self.settings), yaml_text, source)),
        )
        for payload in held:  # a restarted controller keeps out of what it was told to before
            self._handle("obstacle_request", time.monotonic(), time.time_ns(), payload)
        self.swap_started = 0.0
        self.swap_request = ""

    def _mounted_on_arm(self) -> tuple[str, str]:
        """Asks the arm which gripper is mounted (it is the authority), waiting for it to come up."""
        deadline = time.monotonic() + self.spec.startup_timeout_s
        while time.monotonic() < deadline and not self.stopping.is_set():
            for reply in self.session.get(self.keys.sim_gripper, timeout=2.0):
                if reply.ok is not None:
                    try:
                        arm = msg.from_json(
                            reply.ok.payload.to_bytes(), msg.GripperOnArm, self.keys.sim_gripper
                        )
                    except msg.SchemaError:
                        continue  # not an answer this controller can read: ask again
                    return arm.profile_yaml, arm.source
            time.sleep(0.2)
        raise TimeoutError(
            f"no arm answered on {self.keys.sim_gripper} within {self.spec.startup_timeout_s} s"
        )

    def _on_input(self, kind: str, sample, message_type: type) -> None:
        """A valid input goes on as its raw bytes (the journal keeps those, replay decodes them)."""
        if self.read(sample, message_type) is not None:
            self.inputs.put((kind, time.monotonic(), time.time_ns(), sample.payload.to_bytes()))

    def _swap_replied(self, reply: SwapReply) -> None:
        self.swap_replies.put(("swap_reply", time.monotonic(), time.time_ns(), msgspec.json.encode(reply)))

    def _publish(self, outputs, mono: float, wall_ns: int) -> None:
        for o in outputs:
            if isinstance(o, ClockFault):
                # The core holds the arm from here on; the heartbeat's counter reports it.
                self.journal.write("out:clock_fault", mono, wall_ns, msgspec.json.encode(o))
                self.count("clock_faults")
                continue
            if isinstance(o, SwapExpired):
                self.journal.write("out:swap_expired", mono, wall_ns, msgspec.json.encode(o))
                waiting = self.waiting_swaps.pop(o.request, None)
                if waiting is not None:
                    waiting[0].reply_err(f"swap refused: {o.reason}")
                continue
            if isinstance(o, SwapOrder):
                self.journal.write("out:swap", mono, wall_ns, swap_record(o))
                self._ask_arm(o)
                self.swap_started, self.swap_deadline, self.swap_request = (
                    mono,
                    mono + SIM_QUERY_TIMEOUT_S + 1.0,
                    o.request,
                )
                continue
            payload = self.put(getattr(self.keys, o.key), o.message)
            self.journal.write("out:" + o.key, mono, wall_ns, payload)

    def _ask_arm(self, order: SwapOrder) -> None:
        """Swaps the arm's gripper (or, with no YAML, reads the mounted one back); the answer comes
        back as a journaled swap_reply input."""
        payload = (
            msg.to_json(msg.GripperRequest(profile_yaml=order.yaml, source=order.source))
            if order.yaml
            else None
        )
        done = []

        def on_reply(reply) -> None:
            if done:
                return
            done.append(True)
            if reply.ok is None:
                answer = SwapReply(
                    False, order.yaml, order.source, reply.err.payload.to_string(), order.request
                )
            else:
                try:
                    arm = msg.from_json(reply.ok.payload.to_bytes(), msg.GripperOnArm, str(reply.ok.key_expr))
                    answer = SwapReply(True, arm.profile_yaml, arm.source, "", order.request)
                except msg.SchemaError as e:  # an answer this controller cannot read: the swap failed
                    answer = SwapReply(False, order.yaml, order.source, str(e), order.request)
            self._swap_replied(answer)

        self.session.get(
            self.keys.sim_gripper, payload=payload, timeout=SIM_QUERY_TIMEOUT_S, handler=on_reply
        )

    def _handle(self, kind: str, mono: float, wall_ns: int, payload: bytes) -> None:
        self.journal.write(kind, mono, wall_ns, payload)
        outputs = replay_event(self.core, kind, mono, wall_ns, payload)
        if kind == "swap_reply":
            r = msgspec.json.decode(payload, type=SwapReply)
            self.swap_deadline = None
            waiting = self.waiting_swaps.pop(r.request, None)
            if waiting is not None:
                query, t0 = waiting
                if r.ok:
                    swapped = msg.GripperSwapped(
                        profile_id=self.core.profile.id,
                        name=self.core.profile.name,
                        elapsed_s=mono - t0,
                        boundary=self.core.swap.waited_for or self.settings.swap_at,
                        boundary_wait_s=self.swap_started - t0,
                        swap_s=mono - self.swap_started,
                    )
                    query.reply(query.key_expr, msg.to_json(swapped))
                else:
                    query.reply_err(f"the arm refused the gripper: {r.error}")
            self.profile_id = self.core.profile.id
        self._publish(outputs, mono, wall_ns)

    def _serve_gripper_set(self) -> None:
        while (query := self.gripper_queries.try_recv()) is not None:
            if (req := self.request(query, msg.GripperRequest)) is None:
                continue
            try:
                new = GripperProfile.from_yaml(req.profile_yaml, req.source)  # refused: nothing changes
            except ProfileError as e:
                query.reply_err(str(e))
                continue
            if not req.defer and (blocker := self.core.swap_blocker(new)):
                self._refused(str(query.key_expr))
                query.reply_err(f"swap refused: it would wait for the {blocker} (defer=true waits)")
                continue
            payload = query.payload.to_bytes()
            mono, wall_ns = time.monotonic(), time.time_ns()
            request = str(wall_ns)  # the core names the request by its wall stamp, live and in replay
            waiting = self.core.swap.request
            superseded = waiting.order.request if waiting is not None else None
            self._handle("swap_request", mono, wall_ns, payload)
            if superseded in self.waiting_swaps:
                old, _ = self.waiting_swaps.pop(superseded)
                old.reply_err("superseded by a newer gripper/set before it was applied")
            self.waiting_swaps[request] = (query, mono)

    def _serve_obstacles_set(self) -> None:
        while (query := self.obstacle_queries.try_recv()) is not None:
            if self.request(query, msg.ObstacleRequest) is None:
                continue
            held = self.core.obstacles
            revision = held.revision
            self._handle("obstacle_request", time.monotonic(), time.time_ns(), query.payload.to_bytes())
            if held.revision == revision:  # refused: the obstacles held stay
                self._refused(str(query.key_expr))
                query.reply_err(f"obstacle refused: {held.refusal}")
                continue
            held = msg.ObstaclesHeld(revision=held.revision, names=sorted(held.by_name))
            self.journal.flush()  # on disk before the operator is told: a restart takes it up
            query.reply(query.key_expr, msg.to_json(held))

    def run(self) -> None:
        self.announce()
        period = self.settings.tick_period_s
        next_tick = time.monotonic()
        while not self.stopping.is_set():
            delay = next_tick - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            for item in self.inputs.drain() + _drain(self.swap_replies):
                self._handle(*item)
            self._serve_gripper_set()
            self._serve_obstacles_set()
            if self.swap_deadline is not None and time.monotonic() > self.swap_deadline:
                # The arm never answered (it may be down): count the swap failed; the arm's gripper is
                # read back after.
                answer = SwapReply(False, "", "", "no answer from the arm", self.swap_request)
                self._swap_replied(answer)
                self.swap_deadline = None
                continue
            mono, wall_ns = time.monotonic(), time.time_ns()
            self._handle("tick", mono, wall_ns, b"")
            self.journal.flush()
            self.beat()
            next_tick += period
            if mono - next_tick > period:  # far behind (a stall): re-anchor rather than burst
                self.count("tick_overruns")
                next_tick = mono + period

    def close(self) -> None:
        self.journal.close()
        super().close()


def _obstacle_requests(journal: Path) -> list[bytes]:
    """The obstacle requests the last controller of this run journaled, in order (none when this is
    the first): those after the journal's last `init`, its restored ones included. Applied again,
    they give the obstacles it held; the refused ones change nothing again."""
    if not journal.exists():
        return []
    requests: list[bytes] = []
    for kind, _, _, payload in read_records(journal):
        if kind == "init":
            requests = []
        elif kind == "obstacle_request":
            requests.append(payload)
    return requests


def _drain(q: queue.SimpleQueue) -> list:
    items = []
    while True:
        try:
            items.append(q.get_nowait())
        except queue.Empty:
            return items


def replay_event(core: ControllerCore, kind: str, mono: float, wall_ns: int, payload: bytes) -> list:
    """Applies one journaled input to the core and returns its outputs (live and replay alike)."""
    if kind == "tick":
        return core.tick(mono, wall_ns)
    if kind == "state":
        m = _decode(payload)
        return core.on_state(m, mono, wall_ns) if isinstance(m, msg.RobotState) else []
    if kind == "chunk":
        m = _decode(payload)
        return core.on_chunk(m, mono, wall_ns) if isinstance(m, msg.ActionChunk) else []
    if kind == "swap_request":
        req = msg.from_json(payload, msg.GripperRequest)
        core.request_swap(req.profile_yaml, req.source, str(wall_ns), mono)
        return []
    if kind == "swap_reply":
        r = msgspec.json.decode(payload, type=SwapReply)
        return core.swap_done(r.ok, r.yaml, r.source, mono, wall_ns)
    if kind == "obstacle_request":
        return core.request_obstacles(msg.from_json(payload, msg.ObstacleRequest), wall_ns)
    raise ValueError(f"unknown journal record kind {kind!r}")


def swap_record(order: SwapOrder) -> bytes:
    """How a swap output is journaled."""
    return msgspec.json.encode(order)


def _decode(payload: bytes):
    try:
        return msg.decode(payload)
    except msg.SchemaError:
        return None  # a malformed message is dropped, live and in replay alike
