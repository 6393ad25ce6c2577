"""`gadp bench network`'s figures from a robot host's bus log: the analysis, on a bus log of real
messages written and read back as the recorder does, and the command's refusals before it starts
anything. The two hosts over netem themselves: tests/test_multihost_netem.py (root)."""

from __future__ import annotations

import numpy as np
import pytest

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import RecordWriter
from gadp_stack.cli import build_parser, main
from gadp_stack.experiments.bench import network
from gadp_stack.experiments.two_hosts import bus_messages
from gadp_stack.stack.recorder_node import BUS_LOG_NAME

PROFILE = "G0@test"
OFFSET_S = 0.25  # the scheduler's execution offset
T0 = 1_800_000_000 * 10**9  # wall ns of the first record
DT = 0.5


def _h(node: str, seq: int, stamp_ns: int, episode: int = 0) -> msg.Header:
    return msg.header(node, seq, PROFILE, episode, stamp_ns)


def _state(seq: int, stamp_ns: int, sim_time_s: float) -> msg.RobotState:
    z3 = msg.Array.of(np.zeros(3))
    return msg.RobotState(
        _h("sim", seq, stamp_ns), sim_time_s, msg.Array.of(np.zeros(7)), z3, z3, False, False, 0, False
    )


def _chunk(seq: int, sent_ns: int, t_obs: float, n: int = 3) -> msg.ActionChunk:
    a = msg.Array.of(np.zeros((n, 8), np.float32))
    return msg.ActionChunk(
        _h("policy", seq, sent_ns), seq, sent_ns, t_obs, DT, msg.Array.of(np.zeros(3)), a, a, "ok", 0.01, 0.0
    )


def _command(seq: int, stamp_ns: int, chunk_seq: int, due: float) -> msg.Command:
    return msg.Command(
        _h("controller", seq, stamp_ns), seq, "execute", msg.Array.of(np.zeros(8)), chunk_seq, due, due
    )


def _end(seq: int, stamp_ns: int, command: int) -> msg.Frame:
    z = msg.Array.of(np.zeros((1, 3), np.float32))
    return msg.Frame(
        _h("sim", seq, stamp_ns),
        "action_end",
        0.0,
        0.0,
        msg.Array.of(np.zeros(7)),
        msg.Array.of(np.zeros(3)),
        z,
        msg.Array.of(np.zeros((1, 1), np.float32)),
        False,
        command,
    )


def _status(
    seq: int, stamp_ns: int, state: str, episode: int, accepted: int, stale: int
) -> msg.ControllerStatus:
    return msg.ControllerStatus(
        _h("controller", seq, stamp_ns, episode), state, 0, 0, 0, accepted, 1, 0, stale, 0
    )


def _beat(pid: int, stamp_ns: int, counters: dict[str, int]) -> msg.Heartbeat:
    return msg.Heartbeat(_h("sim", 0, stamp_ns), pid, 1.0, 0, counters)


def _ms(ms: float) -> int:
    return int(ms * 1e6)


@pytest.fixture
def bus(tmp_path):
    """A bus log: the robot clock at 10.0 s at T0, running with the wall clock; chunk 1 sent at T0
    and received 40 ms later (its first action due at 10.25 s: fresh), chunk 2 for an observation
    at 9.0 s received 500 ms after its send at T0 + 1 s (robot clock 11.5 s: actions due 9.25 and
    9.75 stale, 10.25 too, all three), chunk 3 received 120 ms after its send; a command executed
    twice, one out of order, one that was a stale action; two episodes of controller status with
    two holds, a stop and two recoveries; a sim that restarted (two pids)."""
    records = [
        (T0, _state(1, T0, 10.0)),
        (T0 + _ms(40), _chunk(1, T0, 10.0)),
        (T0 + _ms(100), _status(1, T0 + _ms(100), "running", 0, 1, 0)),
        (T0 + _ms(300), _command(1, T0 + _ms(300), 1, 10.25)),
        (T0 + _ms(800), _end(1, T0 + _ms(800), 1)),
        (T0 + _ms(900), _status(2, T0 + _ms(900), "holding", 0, 1, 0)),
        (T0 + _ms(1400), _state(2, T0 + _ms(1400), 11.4)),
        (T0 + _ms(1500), _chunk(2, T0 + _ms(1000), 9.0)),
        (T0 + _ms(1510), _status(3, T0 + _ms(1510), "stopped", 0, 2, 3)),
        (T0 + _ms(1520), _command(2, T0 + _ms(1520), 2, 9.25)),  # a stale action run anyway
        (T0 + _ms(1600), _end(2, T0 + _ms(1600), 3)),
        (T0 + _ms(1700), _end(3, T0 + _ms(1700), 2)),  # out of order after 3
        (T0 + _ms(1800), _end(4, T0 + _ms(1800), 2)),  # twice
        (T0 + _ms(2000), _status(4, T0 + _ms(2000), "running", 0, 2, 3)),
        (T0 + _ms(2100), _beat(11, T0 + _ms(2100), {"commands_duplicated": 1, "commands_lost": 2})),
        (T0 + _ms(2200), _status(5, T0 + _ms(2200), "holding", 1, 1, 1)),  # episode 1: a new scheduler
        (T0 + _ms(2300), _status(6, T0 + _ms(2300), "running", 1, 1, 1)),
        (T0 + _ms(2380), _chunk(3, T0 + _ms(2260), 12.5)),
        (T0 + _ms(2400), _beat(12, T0 + _ms(2400), {"commands_reissued": 4, "commands_refused": 1})),
        (T0 + _ms(6000), _command(3, T0 + _ms(6000), 3, 12.75)),
    ]
    writer = RecordWriter(tmp_path / BUS_LOG_NAME)
    for stamp, m in records:
        writer.write(stamp, "gadp/test/key", msg.encode(m))
    writer.close()
    return list(bus_messages(tmp_path))


def _analyse(bus, windows=()):
    outcome = {
        "episode": 0,
        "seed": 170200,
        "success": True,
        "reason": "success",
        "cause": "success",
        "collisions": 0,
    }
    return network.analyse(
        network.LINK_PROFILES["lossy"],
        170200,
        3.0,
        [{**outcome, "actions": 40, "wall_s": 25.0}],
        bus,
        list(windows),
        OFFSET_S,
        0,
    )


def test_the_bus_log_reads_back_every_message(bus):
    assert len(bus) == 20 and isinstance(bus[1][1], msg.ActionChunk)


def test_executed_commands_twice_and_out_of_order_and_the_sims_ledger_over_its_processes(bus):
    c = _analyse(bus).commands
    assert (c.executed, c.executed_twice, c.executed_out_of_order) == (4, 1, 1)
    assert (c.duplicated, c.lost, c.reissued, c.refused) == (1, 2, 4, 1)


def test_stale_on_arrival_from_the_robot_clock_and_the_controllers_totals_per_episode(bus):
    s = _analyse(bus).staleness
    # Chunk 2 reached the robot host at robot clock 11.5 s: all three actions (9.25, 9.75, 10.25) due.
    assert (s.chunks, s.stale_on_arrival, s.stale_chunks, s.stale_executed) == (3, 3, 1, 1)
    # Episode 0's last status (2 accepted, 3 stale, 1 refused) plus episode 1's (1, 1, 1).
    assert (s.chunks_accepted, s.actions_stale, s.chunks_refused) == (3, 4, 2)


def test_holds_stops_and_recoveries_from_the_controllers_states(bus):
    # Episode 0: running at 0.1 s, holding at 0.9 s, stopped, running again at 2.0 s: 1.1 s.
    assert _analyse(bus).holds == network.Holds(holds=2, stops=1, recoveries=2, longest_s=pytest.approx(1.1))


def test_chunk_latency_from_the_policys_send_to_the_robot_hosts_receipt(bus):
    lat = _analyse(bus).chunk_latency
    assert (lat.samples, lat.p50_ms, lat.max_ms) == (3, 120.0, 500.0)


def test_an_outage_held_when_no_command_ran_past_the_settle_and_resumed_at_the_next(bus):
    cut, heal = T0 + _ms(2500), T0 + _ms(5500)
    o = _analyse(bus, [(0, cut, heal)]).outages[0]
    assert o.held and o.cut_s == pytest.approx(3.0) and o.resumed_after_s == pytest.approx(0.5)
    moving = _analyse(bus, [(0, T0 - _ms(2100), T0 + _ms(1000))]).outages[0]  # a command at T0 + 0.3 s
    assert not moving.held


@pytest.mark.parametrize("link", network.LINK_PROFILES)
def test_the_cli_offers_each_of_the_benchs_link_profiles(link):
    args = build_parser().parse_args(["bench", "network", "--link", link, "--seed", "170200", "--out", "o"])
    assert args.link == link


@pytest.mark.parametrize(
    "args, field",
    [
        (["--seed", "99999"], "seeds 99999..99999"),
        (["--seed", "170200", "--outage-s", "1.5"], "outage_s = 1.5"),
    ],
)
def test_the_bench_refuses_before_it_starts_anything(tmp_path, capsys, args, field):
    argv = ["bench", "network", "--link", "lossy", "--episodes", "1", "--out", str(tmp_path / "out"), *args]
    assert main(argv) == 2
    assert field in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
