"""The phases of a gripper swap in the controller (`SwapPhase`), the events that move it
(`SwapEvent`), and the one function that says where each event leads (`swap_transition`); a
`SwapState` holds the phase with the request waiting. Pure logic, no I/O, no clock."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import msgspec

from gadp_stack.core import GripperProfile


class SwapOrder(msgspec.Struct, frozen=True):
    """Mount `yaml` on the arm for `request` (journaled as the controller's output); with no
    YAML, read the mounted gripper back instead."""

    yaml: str
    source: str
    request: str


RESYNC = SwapOrder(yaml="", source="", request="resync")


class SwapPhase(Enum):
    """Where a gripper swap stands (`swap_transition` moves between them)."""

    IDLE = "idle"  # nothing to swap: the mounted gripper is the arm's, no request waits
    WAITING = "waiting"  # a request waits for its boundary, the release or the clearance
    ORDERED = "ordered"  # a swap order is with the arm: no action runs until it answers
    RESYNCING = "resyncing"  # the arm reports another gripper: it is read back, no action runs


class SwapEvent(Enum):
    """What moves a swap from one phase to another."""

    REQUEST = "request"  # a validated profile to mount (it replaces a waiting one)
    ORDER = "order"  # the waiting request's boundary came and nothing blocks it: it goes out
    EXPIRE = "expire"  # the waiting request waited SWAP_WAIT_MAX_S for the release or clearance
    RESYNC = "resync"  # the arm's state names another gripper than the mounted one
    REPLY = "reply"  # the arm answered an order (mounted, refused, or no answer in time)


IN_FLIGHT = (SwapPhase.ORDERED, SwapPhase.RESYNCING)  # the phases in which the arm has an order


class SwapRefused(RuntimeError):
    """A swap event that its phase does not allow (the core's guards never send one)."""


def swap_transition(phase: SwapPhase, event: SwapEvent, request_waits: bool) -> SwapPhase:
    """The phase after `event` in `phase`; `request_waits`: a request is waiting (before the
    event). Refused (SwapRefused): an order with no request waiting or one already with the arm,
    a resync while an order is with the arm (it answers with what it mounted), an expiry with no
    request waiting; and any event in a state `SwapState` never holds (a request waiting in IDLE,
    none in WAITING)."""
    if (phase is SwapPhase.IDLE and request_waits) or (phase is SwapPhase.WAITING and not request_waits):
        waits = "a request" if request_waits else "no request"
        raise SwapRefused(f"swap event {event.value} refused in phase {phase.value} ({waits} waiting)")
    if event is SwapEvent.REQUEST:
        # A request while an order is with the arm waits for its answer.
        return phase if phase in IN_FLIGHT else SwapPhase.WAITING
    if event is SwapEvent.ORDER and phase is SwapPhase.WAITING:
        return SwapPhase.ORDERED
    if event is SwapEvent.RESYNC and phase not in IN_FLIGHT:
        return SwapPhase.RESYNCING  # a waiting request waits on, for after the read-back
    if event is SwapEvent.EXPIRE and request_waits:
        # Expired while an order is with the arm: the order still runs, the request is dropped.
        return phase if phase in IN_FLIGHT else SwapPhase.IDLE
    if event is SwapEvent.REPLY:
        if phase not in IN_FLIGHT:
            return phase  # a late answer (after the node stopped waiting): still what the arm has
        return SwapPhase.WAITING if request_waits else SwapPhase.IDLE
    raise SwapRefused(f"swap event {event.value} refused in phase {phase.value}")


@dataclass(frozen=True)
class SwapRequest:
    """A validated profile waiting to be mounted, since `since` (local monotonic clock)."""

    order: SwapOrder
    profile: GripperProfile
    since: float


class SwapState:
    """The swap's phase, the request waiting (if any) and what it waited for; changed only
    through `step`."""

    def __init__(self) -> None:
        self.phase = SwapPhase.IDLE
        self.request: SwapRequest | None = None
        self.waited_for = ""  # what the waiting (or last) request waited for beyond its boundary

    @property
    def in_flight(self) -> bool:
        """An order (or a read-back) is with the arm: no action runs."""
        return self.phase in IN_FLIGHT

    def step(self, event: SwapEvent, request: SwapRequest | None = None) -> SwapPhase:
        """Applies `event` (with its `request` for REQUEST); refused events change nothing."""
        self.phase = swap_transition(self.phase, event, self.request is not None)
        if event is SwapEvent.REQUEST:
            self.request, self.waited_for = request, ""
        elif event in (SwapEvent.ORDER, SwapEvent.EXPIRE):
            self.request = None
        return self.phase
