"""The controller core's swap phases (one transition function, the refused moves included) and
its clocks: a tick clock that runs backwards or a robot clock that is not finite is a fault that
stops the controller; a robot clock set back by a newer state only waits."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from gadp_stack.bus import messages as msg
from gadp_stack.stack.controller_core import ClockFault, Publish
from gadp_stack.stack.swap_phases import (
    RESYNC,
    SwapEvent,
    SwapOrder,
    SwapPhase,
    SwapRefused,
    SwapState,
    swap_transition,
)
from test_controller_core import G3_YAML, PERIOD, Rig, step

IDLE, WAITING, ORDERED, RESYNCING = SwapPhase
REQUEST, ORDER, EXPIRE, RESYNC_EVENT, REPLY = SwapEvent

# Every (phase, event, a request waits) is in exactly one of ALLOWED (-> the phase after) and
# REFUSED (swap_transition raises SwapRefused): a change to swap_transition fails one of these.
ALLOWED = {
    (IDLE, REQUEST, False): WAITING,
    (WAITING, REQUEST, True): WAITING,  # a newer request replaces the waiting one
    (ORDERED, REQUEST, False): ORDERED,  # it waits for the arm's answer
    (ORDERED, REQUEST, True): ORDERED,  # it replaces the one that came meanwhile
    (RESYNCING, REQUEST, False): RESYNCING,
    (RESYNCING, REQUEST, True): RESYNCING,
    (WAITING, ORDER, True): ORDERED,
    (IDLE, RESYNC_EVENT, False): RESYNCING,
    (WAITING, RESYNC_EVENT, True): RESYNCING,  # the request waits on, for after the read-back
    (WAITING, EXPIRE, True): IDLE,
    (ORDERED, EXPIRE, True): ORDERED,  # the order runs on, the request behind it is dropped
    (RESYNCING, EXPIRE, True): RESYNCING,  # the read-back runs on, the request is dropped
    (ORDERED, REPLY, False): IDLE,
    (ORDERED, REPLY, True): WAITING,  # the request that came meanwhile waits for its boundary
    (RESYNCING, REPLY, False): IDLE,
    (RESYNCING, REPLY, True): WAITING,
    (IDLE, REPLY, False): IDLE,  # a late answer, after the node stopped waiting
    (WAITING, REPLY, True): WAITING,  # a late answer: the waiting request waits on
}
# States SwapState never holds, by construction: IDLE means no request waits, WAITING that one does
# (a request always goes to WAITING or behind an order; an order or an expiry takes it away). Every
# event in them is refused.
IMPOSSIBLE = {(IDLE, event, True) for event in SwapEvent} | {(WAITING, event, False) for event in SwapEvent}
REFUSED = IMPOSSIBLE | {
    (IDLE, ORDER, False),  # nothing to order
    (ORDERED, ORDER, False),  # an order is already with the arm
    (ORDERED, ORDER, True),
    (RESYNCING, ORDER, False),
    (RESYNCING, ORDER, True),
    (ORDERED, RESYNC_EVENT, False),  # the arm answers with what it mounted
    (ORDERED, RESYNC_EVENT, True),
    (RESYNCING, RESYNC_EVENT, False),
    (RESYNCING, RESYNC_EVENT, True),
    (IDLE, EXPIRE, False),  # nothing waits
    (ORDERED, EXPIRE, False),
    (RESYNCING, EXPIRE, False),
}
EVERY = list(itertools.product(SwapPhase, SwapEvent, (False, True)))


def test_the_swap_table_names_every_combination_once():
    assert not set(ALLOWED) & REFUSED
    assert set(ALLOWED) | REFUSED == set(EVERY) and len(EVERY) == 40


@pytest.mark.parametrize(("phase", "event", "waits"), EVERY)
def test_each_swap_transition(phase, event, waits):
    if (phase, event, waits) in REFUSED:
        with pytest.raises(SwapRefused, match=f"{event.value} refused in phase {phase.value}"):
            swap_transition(phase, event, waits)
    else:
        assert swap_transition(phase, event, waits) is ALLOWED[phase, event, waits]


def test_a_refused_step_leaves_the_swap_as_it_was():
    swap = SwapState()
    swap.step(RESYNC_EVENT)
    with pytest.raises(SwapRefused):
        swap.step(ORDER)
    assert swap.phase is RESYNCING and swap.request is None and swap.in_flight


def test_a_request_during_a_swap_waits_for_the_answer_then_its_boundary():
    rig = Rig()
    rig.run(0.05)
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.run(PERIOD)
    assert rig.core.swap.phase is ORDERED
    g0_yaml = rig.core.profile_yaml
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=g0_yaml, source="G0.yaml")))
    rig.run(0.2)
    assert rig.core.swap.phase is ORDERED and sum(isinstance(o, SwapOrder) for o in rig.outputs) == 1
    reply = {"ok": True, "yaml": G3_YAML, "source": "G3.yaml", "error": "", "request": "r"}
    rig.event("swap_reply", json.dumps(reply).encode())
    assert rig.core.swap.phase is WAITING and rig.core.profile.name == "G3"
    rig.arm_profile = rig.core.profile.id  # the arm has G3 on now
    rig.run(PERIOD)
    orders = [o for o in rig.outputs if isinstance(o, SwapOrder)]
    assert len(orders) == 2 and orders[1].source == "G0.yaml" and rig.core.swap.phase is ORDERED


def test_an_arm_reporting_another_gripper_is_read_back_and_a_waiting_request_waits_on():
    rig = Rig()
    rig.gripper_closed = True  # the request waits for the release
    rig.run(0.05)
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.run(0.1)
    assert rig.core.swap.phase is WAITING
    rig.state(profile_id="G9@deadbeef")  # the sim restarted with another gripper
    rig.event("tick")
    assert RESYNC in rig.outputs
    assert rig.core.swap.phase is RESYNCING and rig.core.swap.request is not None


def _ticks(rig: Rig, n: int) -> None:
    for _ in range(n):
        rig.mono += PERIOD
        rig.sim_time += PERIOD
        rig.state()
        rig.event("tick")


def test_a_tick_clock_that_runs_backwards_stops_the_controller_and_no_action_runs():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 4))
    rig.run(0.2)
    assert len(rig.executed()) == 1
    rig.mono -= 1.0  # the monotonic clock ran backwards
    rig.event("tick")
    faults = [o for o in rig.outputs if isinstance(o, ClockFault)]
    assert len(faults) == 1 and "backwards" in faults[0].reason
    assert faults[0].last_mono - faults[0].mono == pytest.approx(1.0)
    assert rig.core.state == "stopped"
    statuses = [o.message for o in rig.outputs if isinstance(o, Publish) and o.key == "controller_status"]
    assert statuses[-1].state == "stopped"
    rig.mono += 2.0  # the clock comes back: the fault holds
    rig.chunk(2, np.stack([step()] * 4))
    _ticks(rig, 100)
    assert len(rig.executed()) == 1, "an action ran after the clock fault"
    assert sum(isinstance(o, ClockFault) for o in rig.outputs) == 1
    assert all(np.isfinite(c.due) and np.isfinite(c.robot_time_s) for c in rig.commands)


def test_a_robot_clock_that_is_not_finite_is_a_fault():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 4))
    rig.run(0.2)
    rig.sim_time = float("nan")
    rig.state()
    rig.event("tick")
    faults = [o for o in rig.outputs if isinstance(o, ClockFault)]
    assert len(faults) == 1 and "not finite" in faults[0].reason
    rig.sim_time = 1.0
    _ticks(rig, 100)
    assert len(rig.executed()) == 1 and rig.core.state == "stopped"


def test_a_robot_clock_set_back_by_a_newer_state_waits_without_a_fault():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 3))
    rig.run(0.2)
    assert len(rig.executed()) == 1
    clock = rig.core.scheduler.clock_s
    rig.sim_time -= 0.1  # the arm fell behind the wall clock: its state sets the robot clock back
    rig.state()
    rig.chunk(2, np.stack([step()] * 3))  # arrives while the robot clock is behind: not taken
    assert rig.core.scheduler.stats().chunks_accepted == 1
    rig.event("tick")
    assert rig.core.scheduler.clock_s == clock and rig.core.state == "running"
    rig.run(1.2)  # the robot clock passes its last reading again: chunk 1 runs on
    assert len(rig.executed()) == 3 and rig.core.fault is None


def test_a_journal_holding_a_clock_fault_replays_byte_identical(tmp_path):
    from gadp_stack.stack.replay import replay_journal
    from test_controller_core import JOURNAL_NAME

    rig = Rig(tmp_path)
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 4))
    rig.run(0.2)
    rig.mono -= 1.0
    rig.event("tick")
    _ticks(rig, 10)
    rig.journal.close()
    report = replay_journal(tmp_path / JOURNAL_NAME)
    assert report.identical and report.outputs > 0
