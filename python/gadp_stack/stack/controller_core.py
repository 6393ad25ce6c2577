"""The controller's logic, free of I/O: the Rust action-chunk scheduler on the robot clock, the
final limit clamp, starvation hold, gripper swaps at action or chunk boundaries, never while the
gripper is closed (it may hold an object: the swap waits for the release). Every output is a pure
function of the input events and the clock readings passed in, so a journal of those events
replays to byte-identical commands (`gadp replay`)."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import msgspec
import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.core import ACTION_DIM, ActionScheduler, GripperProfile, ProfileError, SchedulerError
from gadp_stack.stack.limits import clamp_action

STATUS_PERIOD_S = 0.1  # status is also sent on every change
# An action starts where its chunk planned it when the controller's origin for it lies within this
# of the chunk's own path (its start_tcp plus the actions before it): the path the projection
# certified. A clamp there changed a certified command; elsewhere (the arm re-based after a
# contact, actions dropped as stale, chunks merged) the chunk was not being run as planned anyway.
ON_PLAN_TOLERANCE_M = 1e-4
PLANS_KEPT = 16  # chunks whose plan is remembered (a few seconds of chunks)
# A swap waits at most this long for the release or the clearance, then is refused (the operator
# waits 60 s for the answer by default, so the refusal reaches them).
SWAP_WAIT_MAX_S = 50.0
MOUNTED_PERIOD_S = 1.0  # late joiners (a restarted policy) learn the gripper within this


@dataclass(frozen=True)
class ControllerSettings:
    tick_period_s: float
    execution_offset_s: float
    max_starved_ticks: int
    aggregation: str
    resume_on_fresh_chunk: bool
    swap_at: str
    robot_state_timeout_s: float
    table_z_m: float
    eps_safe_m: float
    # A swap moves the fingertips by the change of gripper length, with no projection to check
    # the new ones: it waits until they would stay this high (the highest surface, table or
    # keep-out box top, plus eps_safe).
    swap_floor_z_m: float = float("-inf")  # journals written before the field replay without it

    @classmethod
    def from_profile(cls, spec) -> ControllerSettings:
        period = 1.0 / spec.rates.controller_hz
        s = spec.scheduler
        return cls(
            period,
            s.execution_offset_s,
            max(1, int(round(s.max_starved_s / period))),
            s.aggregation,
            s.resume_on_fresh_chunk,
            s.swap_at,
            spec.node("controller").inputs.robot_state_timeout_s,
            spec.constraints.table_z_m,
            spec.constraints.eps_safe_m,
            max([spec.constraints.table_z_m, *(b.max_m[2] for b in spec.constraints.keepout_boxes)])
            + spec.constraints.eps_safe_m,
        )


class SwapOrder(msgspec.Struct, frozen=True):
    """Mount `yaml` on the arm for `request` (journaled as the controller's output); with no
    YAML, read the mounted gripper back instead."""

    yaml: str
    source: str
    request: str


RESYNC = SwapOrder(yaml="", source="", request="resync")


class SwapExpired(msgspec.Struct, frozen=True):
    """A swap that waited `SWAP_WAIT_MAX_S` for the release or the clearance and was dropped
    (journaled as the controller's output; the node refuses the operator's query with `reason`)."""

    request: str
    reason: str


class JournalStart(msgspec.Struct, frozen=True):
    """The journal's `init` record: what a fresh core is built from (the controller started or
    restarted)."""

    settings: dict
    yaml: str
    source: str


class SwapReply(msgspec.Struct, frozen=True):
    """The arm's answer to a `SwapOrder` (journaled as the controller's input)."""

    ok: bool
    yaml: str
    source: str
    error: str
    request: str


@dataclass(frozen=True)
class _Plan:
    """A chunk as the controller received it: where the projection certified it from."""

    start: np.ndarray
    actions: np.ndarray
    t_obs: float
    dt: float


@dataclass(frozen=True)
class Publish:
    """A message to publish on `key` (a `Keys` attribute name)."""

    key: str
    message: object


# What the core emits: messages to publish, and orders for the arm.
Output = Publish | SwapOrder | SwapExpired


class ControllerCore:
    def __init__(self, settings: ControllerSettings, profile_yaml: str, source: str) -> None:
        self.settings = settings
        self.seq = 0
        self.cmd_seq = 0
        self.episode = -1
        self.last_chunk_seq = 0
        self.last_command_episode = -1  # the episode of the last command sent
        self.clamped = 0  # commands the final clamp changed
        self.clamped_on_plan = 0  # ... of which started where their certified chunk planned them
        self._plans: OrderedDict[int, _Plan] = OrderedDict()  # by chunk seq
        self.state = "no_robot"
        self.robot: msg.RobotState | None = None
        self.robot_recv = -np.inf
        self.pending_swap: SwapOrder | None = None
        self.swap_waited_for = ""  # what the pending (or last) swap waited for beyond the boundary
        self.swapping = False
        self.arm_disagrees = False  # the arm reports another gripper (e.g. the sim restarted)
        self.expected_origin: np.ndarray | None = None
        self._last_status: tuple | None = None
        self._next_status = -np.inf
        self._next_mounted = -np.inf
        self._mount(profile_yaml, source)

    # -- helpers -----------------------------------------------------------------------------
    def _mount(self, yaml_text: str, source: str) -> None:
        self.profile = GripperProfile.from_yaml(yaml_text, source)
        self.profile_yaml, self.profile_source = yaml_text, source
        self.scheduler = self._new_scheduler()

    def _new_scheduler(self) -> ActionScheduler:
        s = self.settings
        return ActionScheduler(
            self.profile.id, ACTION_DIM, s.execution_offset_s, s.max_starved_ticks, s.aggregation
        )

    def _header(self, wall_ns: int) -> msg.Header:
        self.seq += 1
        return msg.header("controller", self.seq, self.profile.id, self.episode, wall_ns)

    def robot_now(self, mono: float) -> float | None:
        """The robot clock, extrapolated from the newest state by the local monotonic clock."""
        if self.robot is None:
            return None
        return self.robot.sim_time_s + (mono - self.robot_recv)

    def mounted_message(self, wall_ns: int) -> Publish:
        return Publish(
            "gripper_mounted",
            msg.GripperMounted(
                header=self._header(wall_ns),
                name=self.profile.name,
                profile_yaml=self.profile_yaml,
                source=self.profile_source,
            ),
        )

    def _status(self, mono: float, wall_ns: int, force: bool = False) -> list[Output]:
        st = self.scheduler.stats()
        snapshot = (
            self.state,
            self.scheduler.queued,
            self.last_chunk_seq,
            self.cmd_seq,
            st.chunks_accepted,
            st.chunks_refused,
            st.actions_executed,
            st.actions_stale,
            self.clamped,
            self.clamped_on_plan,
            self.episode,
            self.profile.id,
        )
        if not force and snapshot == self._last_status and mono < self._next_status:
            return []
        self._last_status, self._next_status = snapshot, mono + STATUS_PERIOD_S
        return [
            Publish(
                "controller_status",
                msg.ControllerStatus(
                    header=self._header(wall_ns),
                    state=self.state,
                    queued=self.scheduler.queued,
                    last_chunk_seq=self.last_chunk_seq,
                    last_command_seq=self.cmd_seq,
                    chunks_accepted=st.chunks_accepted,
                    chunks_refused=st.chunks_refused,
                    actions_executed=st.actions_executed,
                    actions_stale=st.actions_stale,
                    clamped=self.clamped,
                    clamped_on_plan=self.clamped_on_plan,
                ),
            )
        ]

    # -- events ------------------------------------------------------------------------------
    def on_state(self, state: msg.RobotState, mono: float, wall_ns: int) -> list[Output]:
        if state.header.episode != self.episode:
            self.episode = state.header.episode
            self.scheduler = self._new_scheduler()
            self.expected_origin = None
        self.robot, self.robot_recv = state, mono
        # A restarted controller continues the arm's command numbering (the arm runs only newer ids).
        self.cmd_seq = max(self.cmd_seq, state.last_command_seq)
        self.arm_disagrees = state.header.profile_id != self.profile.id and not self.swapping
        return []

    def on_chunk(self, chunk: msg.ActionChunk, mono: float, wall_ns: int) -> list[Output]:
        self.last_chunk_seq = max(self.last_chunk_seq, chunk.header.seq)
        now = self.robot_now(mono)
        if self.swapping or now is None or chunk.header.episode != self.episode:
            return self._status(mono, wall_ns, force=True)  # seen (its seq counts) but not accepted
        try:
            if (
                self.scheduler.is_stopped
                and self.settings.resume_on_fresh_chunk
                and chunk.header.profile_id == self.profile.id
            ):
                self.scheduler.resume(now)
            self.scheduler.submit(
                chunk.header.seq, chunk.t_obs, chunk.dt, chunk.header.profile_id, chunk.actions.numpy(), now
            )
            self._plans[chunk.header.seq] = _Plan(
                chunk.start_tcp.numpy(), chunk.actions.numpy(), chunk.t_obs, chunk.dt
            )
            while len(self._plans) > PLANS_KEPT:
                self._plans.popitem(last=False)
        except SchedulerError:
            pass  # counted in the scheduler's stats: foreign profile, stale seq, non-finite...
        return self._status(mono, wall_ns, force=True)

    def request_swap(self, profile_yaml: str, source: str, request_id: str, mono: float) -> None:
        """A validated profile to mount at the next boundary; a newer request replaces a waiting one."""
        self.pending_swap = SwapOrder(profile_yaml, source, request_id)
        self._pending_profile = GripperProfile.from_yaml(profile_yaml, source)
        self._pending_since = mono
        self.swap_waited_for = ""

    def swap_blocker(self, new: GripperProfile) -> str:
        """Why a swap to `new` cannot go now: `release` while the gripper is closed (it may hold
        an object), `clearance` while the new fingertips would come lower than the swap floor;
        empty when it can (or the arm has not reported yet)."""
        if self.robot is None:
            return ""
        if self.holding():
            return "release"
        tcp_z = float(self.robot.tcp.numpy()[2])
        tips_z = tcp_z + self.profile.tcp_length_m - new.tcp_length_m - new.fingertip_below_tcp_m
        return "clearance" if tips_z < self.settings.swap_floor_z_m else ""

    def holding(self) -> bool:
        """The arm reports its gripper closed: it may hold an object, which new fingers would
        drop, so a swap waits until the policy opens the gripper."""
        return self.robot is not None and self.robot.gripper_closed

    def swap_done(self, ok: bool, profile_yaml: str, source: str, mono: float, wall_ns: int) -> list[Output]:
        """The arm reports the swap: mount the new profile (clearing the queue) or keep the old one."""
        self.swapping = False
        try:
            profile = GripperProfile.from_yaml(profile_yaml, source) if ok else None
        except ProfileError:
            profile = None  # the arm answered with a profile this controller refuses: keep the old one
        if profile is not None:
            self.profile = profile
            self.profile_yaml, self.profile_source = profile_yaml, source
            self.scheduler.mount_profile(self.profile.id)
            self.expected_origin = None  # the TCP moved with the gripper length
            self.arm_disagrees = False
            return [self.mounted_message(wall_ns), *self._status(mono, wall_ns, force=True)]
        return self._status(mono, wall_ns, force=True)

    def _arm_done(self) -> bool:
        """The arm is idle and has run every command sent, or is in a later episode than the last
        command sent (the arm refuses commands that arrive after their episode ended, so it will
        never report them run; waiting for them would hold a swap, and with it the arm, forever)."""
        r = self.robot
        if r is None or not r.idle:
            return False
        return r.last_command_seq == self.cmd_seq or r.header.episode != self.last_command_episode

    def _command(
        self, wall_ns: int, kind: str, action: msg.Array | None, chunk_seq: int, due: float, now: float
    ) -> Publish:
        command = msg.Command(
            header=self._header(wall_ns),
            cmd_seq=self.cmd_seq,
            kind=kind,
            action=action,
            chunk_seq=chunk_seq,
            due=due,
            robot_time_s=now,
        )
        return Publish("command", command)

    def _origin(self) -> np.ndarray:
        """Where the next action will start: the arm's planning origin once it has run every
        command sent, else the goal of the last command sent (the arm is still on its way)."""
        if self.expected_origin is None or self._arm_done():
            return self.robot.planning_origin.numpy()
        return self.expected_origin

    def _planned_start(self, seq: int, due: float, action: np.ndarray) -> np.ndarray | None:
        """Where chunk `seq` planned its row due at `due` to start (its start plus the rows before
        it), or None when the action is not that row as sent (merged by the aggregation)."""
        plan = self._plans.get(seq)
        if plan is None:
            return None
        # Row i is due at t_obs + i dt + the execution offset (the scheduler's rule).
        i = int(round((due - plan.t_obs - self.settings.execution_offset_s) / plan.dt))
        if not (0 <= i < len(plan.actions) and np.array_equal(plan.actions[i], action)):
            return None
        return plan.start + plan.actions[:i, :3].sum(axis=0)

    def _at_boundary(self) -> bool:
        return self._arm_done() and (self.scheduler.queued == 0 or self.settings.swap_at == "action_boundary")

    def tick(self, mono: float, wall_ns: int) -> list[Output]:
        now = self.robot_now(mono)
        out: list[Output] = []
        if mono >= self._next_mounted:
            self._next_mounted = mono + MOUNTED_PERIOD_S
            out.append(self.mounted_message(wall_ns))
        if now is None or mono - self.robot_recv > self.settings.robot_state_timeout_s:
            self.state = "no_robot"
            return out + self._status(mono, wall_ns)
        if self.arm_disagrees and not self.swapping:
            self.swapping = True  # nothing runs until the arm's gripper is read back and mounted
            out.append(RESYNC)
        elif self.pending_swap is not None and (blocker := self.swap_blocker(self._pending_profile)):
            self.swap_waited_for = blocker  # the chunks run on until the policy releases or rises
            if mono - self._pending_since > SWAP_WAIT_MAX_S:
                out.append(
                    SwapExpired(self.pending_swap.request, f"waited {SWAP_WAIT_MAX_S:g} s for the {blocker}")
                )
                self.pending_swap = None
        elif self.pending_swap is not None and not self.swapping and self._at_boundary():
            self.pending_swap, self.swapping, swap = None, True, self.pending_swap
            out.append(swap)
        held_for_swap = (
            self.pending_swap is not None
            and self.settings.swap_at == "action_boundary"
            and not self.swap_blocker(self._pending_profile)
        )
        if self.swapping or held_for_swap:  # action_boundary: no further action of the old chunk starts
            self.state = "swapping"
            return out + self._status(mono, wall_ns)
        try:
            c = self.scheduler.tick(now)
        except SchedulerError:
            c = None
        if c is not None and c.kind == "execute":
            origin = self._origin()
            action, clamped = clamp_action(
                c.action,
                origin,
                self.settings.table_z_m + self.settings.eps_safe_m + self.profile.fingertip_below_tcp_m,
            )
            self.clamped += clamped
            planned = self._planned_start(int(c.seq), float(c.due), c.action)
            if clamped and planned is not None and np.linalg.norm(origin - planned) <= ON_PLAN_TOLERANCE_M:
                self.clamped_on_plan += 1
            if action is not None:
                self.expected_origin = origin + action[:3]
                self.cmd_seq += 1
                self.last_command_episode = self.episode
                self.state = "running"
                step = msg.Array.of(action)
                out.append(self._command(wall_ns, "execute", step, int(c.seq), float(c.due), now))
        elif c is not None and c.kind in ("hold", "stopped"):
            state = (
                "stopped"
                if c.kind == "stopped"
                else ("holding" if self.scheduler.stats().actions_executed else "waiting")
            )
            if state != self.state:
                out.append(self._command(wall_ns, c.kind, None, self.last_chunk_seq, now, now))
            self.state = state
        return out + self._status(mono, wall_ns)
