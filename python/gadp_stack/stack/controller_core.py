"""The controller's logic, free of I/O: the Rust action-chunk scheduler on the robot clock, the
final limit clamp, starvation hold, gripper swaps at action or chunk boundaries, never while the
gripper is closed (it may hold an object: the swap waits for the release), in the phases of
`SwapPhase` (`swap_transition` is the one place they change). A tick clock that runs backwards is
a `ClockFault`: reported, and no action is sent after it. Every output is a pure function of the
input events and the clock readings passed in, so a journal of those events replays to
byte-identical commands (`gadp replay`)."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import msgspec
import numpy as np

from gadp_stack.bus import messages as msg
from gadp_stack.core import (
    ACTION_DIM,
    ActionScheduler,
    GripperProfile,
    ProfileError,
    SchedulerError,
)
from gadp_stack.stack.controller_settings import ControllerSettings
from gadp_stack.stack.keepout import HeldObstacles, KeepoutCheck
from gadp_stack.stack.limits import clamp_action
from gadp_stack.stack.swap_phases import RESYNC, SwapEvent, SwapOrder, SwapPhase, SwapRequest, SwapState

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
MOUNTED_PERIOD_S = 1.0  # late joiners (a restarted policy) learn the gripper and the obstacles within this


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


class ClockFault(msgspec.Struct, frozen=True):
    """The controller's tick clock ran backwards (`mono` below `last_mono`), or the robot clock
    read from the arm's state is not finite: a fault, not a reading to skip (journaled as the
    controller's output). From then on the core sends no action: the arm holds its last target,
    the status reports `stopped`, until the controller restarts."""

    mono: float
    last_mono: float
    robot_clock_s: float
    reason: str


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


# What the core emits: messages to publish, orders for the arm, and the faults it reports.
Output = Publish | SwapOrder | SwapExpired | ClockFault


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
        self.swap = SwapState()
        # The newest state, received while no swap order was with the arm, names another gripper
        # (e.g. the sim restarted): the next tick reads the arm's gripper back.
        self.arm_disagrees = False
        self.fault: ClockFault | None = None  # once set, no action runs
        self._last_tick_mono = -np.inf
        self.expected_origin: np.ndarray | None = None
        self._last_status: tuple | None = None
        self._next_status = -np.inf
        self._next_mounted = -np.inf
        self.obstacles = HeldObstacles(settings.obstacle_region_m)
        self.keepout = KeepoutCheck(settings.keepout_boxes_m, settings.table_z_m)
        self.keepout_refused = 0  # commands the final check refused: the hand would enter a box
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
            self.keepout_refused,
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
                    keepout_refused=self.keepout_refused,
                ),
            )
        ]

    def obstacles_message(self, wall_ns: int) -> Publish:
        held = self.obstacles
        boxes = [msg.ObstacleBox(o.name, o.min_m, o.max_m) for o in held.by_name.values()]
        return Publish(
            "obstacles", msg.Obstacles(header=self._header(wall_ns), revision=held.revision, boxes=boxes)
        )

    # -- events ------------------------------------------------------------------------------
    def request_obstacles(self, request: msg.ObstacleRequest, wall_ns: int) -> list[Output]:
        """Applies an `obstacles/set` request: the new set is published, and the policy's projection
        honours it from its next chunk, this controller's final check from its next command. A
        request it cannot take keeps the obstacles held and says why (`obstacles.refusal`)."""
        return [self.obstacles_message(wall_ns)] if self.obstacles.apply(request) else []

    def on_state(self, state: msg.RobotState, mono: float, wall_ns: int) -> list[Output]:
        if state.header.episode != self.episode:
            self.episode = state.header.episode
            self.scheduler = self._new_scheduler()
            self.expected_origin = None
        self.robot, self.robot_recv = state, mono
        # A restarted controller continues the arm's command numbering (the arm runs only newer ids).
        self.cmd_seq = max(self.cmd_seq, state.last_command_seq)
        self.arm_disagrees = state.header.profile_id != self.profile.id and not self.swap.in_flight
        return []

    def on_chunk(self, chunk: msg.ActionChunk, mono: float, wall_ns: int) -> list[Output]:
        self.last_chunk_seq = max(self.last_chunk_seq, chunk.header.seq)
        now = self.robot_now(mono)
        if (
            self.fault is not None
            or self.swap.in_flight
            or now is None
            or not self._robot_clock_readable(now)
            or chunk.header.episode != self.episode
        ):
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
            # Counted in the scheduler's stats: foreign profile, stale seq, non-finite... (never
            # the clock: checked above).
            pass
        return self._status(mono, wall_ns, force=True)

    def _robot_clock_readable(self, now: float) -> bool:
        """The scheduler can take `now`: a finite reading not behind the last one it took. The
        robot clock is extrapolated from the newest state, so a state from an arm that fell
        behind the wall clock (a slow render, a swap) sets it back a little: the scheduler then
        waits, taking no chunk and starting no action, until the robot clock passes its last
        reading again. A clock that is not finite is a fault (`tick` reports it)."""
        return np.isfinite(now) and now >= self.scheduler.clock_s

    def request_swap(self, profile_yaml: str, source: str, request_id: str, mono: float) -> None:
        """A validated profile to mount at the next boundary; a newer request replaces a waiting one."""
        order = SwapOrder(profile_yaml, source, request_id)
        self.swap.step(
            SwapEvent.REQUEST, SwapRequest(order, GripperProfile.from_yaml(profile_yaml, source), mono)
        )

    def swap_blocker(self, new: GripperProfile) -> str:
        """Why a swap to `new` cannot go now: `release` while the gripper is closed (it may hold
        an object), `clearance` while the new fingertips would come lower than the swap floor;
        empty when it can (or the arm has not reported yet)."""
        if self.robot is None:
            return ""
        if self.holding():
            return "release"
        tcp_z = float(self.robot.tcp.numpy()[2])
        # The new hand arrives as the flange holds it now, before the arm turns a bent mount back:
        # on a flange tilted back by the old hand's mount, its fingers reach as deep as its
        # straight bound under that tilt (`on_axis_bound`; a straight hand on an untilted flange
        # is itself). The flange stands the old hand's length above its TCP, less what the old
        # mount's offset drops under its tilt.
        old_tilt = self.profile.mount_tilt_deg
        bound = new.on_axis_bound(old_tilt)
        drop = np.hypot(*self.profile.mount_offset_m) * abs(np.sin(np.radians(old_tilt)))
        flange_z = tcp_z + self.profile.tcp_length_m - drop
        tips_z = flange_z - bound.tcp_length_m - bound.fingertip_below_tcp_m
        return "clearance" if tips_z < self.settings.swap_floor_z_m else ""

    def holding(self) -> bool:
        """The arm reports its gripper closed: it may hold an object, which new fingers would
        drop, so a swap waits until the policy opens the gripper."""
        return self.robot is not None and self.robot.gripper_closed

    def swap_done(self, ok: bool, profile_yaml: str, source: str, mono: float, wall_ns: int) -> list[Output]:
        """The arm reports the swap: mount the new profile (clearing the queue) or keep the old one."""
        self.swap.step(SwapEvent.REPLY)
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

    def _clock_fault(self, mono: float, now: float | None) -> ClockFault | None:
        """A tick clock that ran backwards, or a robot clock that is not finite: the fault."""
        clock = float("nan") if now is None else now
        if mono < self._last_tick_mono:
            return ClockFault(mono, self._last_tick_mono, clock, "the tick clock ran backwards")
        if now is not None and not np.isfinite(now):
            return ClockFault(mono, self._last_tick_mono, clock, "the robot clock is not finite")
        return None

    def _stop_for_fault(self, fault: ClockFault, mono: float, wall_ns: int) -> list[Output]:
        """Reports `fault` and stops: no action is sent from here on, so the arm holds its last
        target (no command carries the broken clock's reading)."""
        self.fault, self.state = fault, "stopped"
        return [fault, *self._status(mono, wall_ns, force=True)]

    def _advance_swap(self, mono: float) -> list[Output]:
        """One tick of the swap: read the arm's gripper back when it disagrees, let a waiting
        request wait for (or give up on) the release or the clearance, or order it at its
        boundary."""
        swap = self.swap
        if self.arm_disagrees and not swap.in_flight:
            swap.step(SwapEvent.RESYNC)  # nothing runs until the arm's gripper is read back and mounted
            return [RESYNC]
        request = swap.request
        if request is not None and (blocker := self.swap_blocker(request.profile)):
            swap.waited_for = blocker  # the chunks run on until the policy releases or rises
            if mono - request.since > SWAP_WAIT_MAX_S:
                swap.step(SwapEvent.EXPIRE)
                return [SwapExpired(request.order.request, f"waited {SWAP_WAIT_MAX_S:g} s for the {blocker}")]
            return []
        if swap.phase is SwapPhase.WAITING and self._at_boundary():
            swap.step(SwapEvent.ORDER)
            return [request.order]
        return []

    def tick(self, mono: float, wall_ns: int) -> list[Output]:
        now = self.robot_now(mono)
        out: list[Output] = []
        if mono >= self._next_mounted:
            self._next_mounted = mono + MOUNTED_PERIOD_S
            out.append(self.mounted_message(wall_ns))
            if self.settings.obstacle_region_m is not None:
                out.append(self.obstacles_message(wall_ns))
        if self.fault is not None:
            return out + self._status(mono, wall_ns)
        if (fault := self._clock_fault(mono, now)) is not None:
            return out + self._stop_for_fault(fault, mono, wall_ns)
        self._last_tick_mono = mono
        if now is None or mono - self.robot_recv > self.settings.robot_state_timeout_s:
            self.state = "no_robot"
            return out + self._status(mono, wall_ns)
        out += self._advance_swap(mono)
        request = self.swap.request
        held_for_swap = (
            request is not None
            and self.settings.swap_at == "action_boundary"
            and not self.swap_blocker(request.profile)
        )
        if self.swap.in_flight or held_for_swap:  # action_boundary: no further action of the old chunk starts
            self.state = "swapping"
            return out + self._status(mono, wall_ns)
        # The robot clock behind the scheduler's last reading: wait (see `_robot_clock_readable`).
        c = self.scheduler.tick(now) if self._robot_clock_readable(now) else None
        if c is not None and c.kind == "execute":
            origin = self._origin()
            action, clamped = clamp_action(
                c.action,
                origin,
                self.settings.table_z_m + self.settings.eps_safe_m + self.profile.fingertip_below_tcp_m,
                self.settings.bounds,
            )
            self.clamped += clamped
            planned = self._planned_start(int(c.seq), float(c.due), c.action)
            if clamped and planned is not None and np.linalg.norm(origin - planned) <= ON_PLAN_TOLERANCE_M:
                self.clamped_on_plan += 1
            if action is not None and not self.keepout.clear(self.profile, self.obstacles, origin, action):
                # Never sent: the arm holds where it is, and the next chunk is planned around the box.
                self.keepout_refused += 1
                action = None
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
