"""Run-time obstacles in the controller: `obstacles/set` requests taken or refused (the obstacles
held stay), the final check that never sends a command whose path would put the hand into a box,
the set published for the policy, and journal replay of it all."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gadp_stack.bus import messages as msg
from gadp_stack.cell_profile import default_cell, spec_of
from gadp_stack.obstacles import MAX_RUNTIME_OBSTACLES, target_box
from gadp_stack.stack.controller_core import Publish
from gadp_stack.stack.replay import replay_journal
from test_controller_core import SETTINGS, Rig, step

# Obstacles taken anywhere in the Panda cell's target box; no fixed box (the bin) checked, so that
# only the run-time ones act.
TAKES = dataclasses.replace(SETTINGS, obstacle_region_m=target_box(spec_of(default_cell())))
# A box whose top is 2 cm under G0's fingertips (1 cm below its TCP) at the rig's origin, z 0.2 m.
UNDER = msg.ObstacleRequest(op="add", name="plate", min_m=[0.4, -0.1, 0.0], max_m=[0.6, 0.1, 0.17])


def request(rig: Rig, r: msg.ObstacleRequest) -> list:
    return rig.event("obstacle_request", msg.to_json(r))


def published(out: list) -> list[msg.Obstacles]:
    return [o.message for o in out if isinstance(o, Publish) and o.key == "obstacles"]


def test_a_box_is_added_replaced_removed_and_cleared_each_change_published():
    rig = Rig(settings=TAKES)
    (first,) = published(request(rig, UNDER))
    assert first.revision == 1 and [b.name for b in first.boxes] == ["plate"]
    moved = msg.ObstacleRequest(op="add", name="plate", min_m=[0.4, -0.1, 0.0], max_m=[0.6, 0.1, 0.03])
    (second,) = published(request(rig, moved))
    assert second.revision == 2 and second.boxes[0].max_m == (0.6, 0.1, 0.03)
    request(rig, msg.ObstacleRequest(op="add", name="post", min_m=[0.3, 0.2, 0.0], max_m=[0.32, 0.22, 0.2]))
    (third,) = published(request(rig, msg.ObstacleRequest(op="remove", name="plate")))
    assert [b.name for b in third.boxes] == ["post"]
    (fourth,) = published(request(rig, msg.ObstacleRequest(op="clear")))
    assert fourth.boxes == [] and fourth.revision == 5


@pytest.mark.parametrize(
    ("bad", "says"),
    [
        (msg.ObstacleRequest(op="add", name="w", min_m=[0.4, 0.0, 0.0]), "max_m is missing"),
        (msg.ObstacleRequest(op="add", name="w", min_m=[0.4, 0.0], max_m=[0.5, 0.1, 0.1]), "min_m"),
        (msg.ObstacleRequest(op="add", name="w", min_m=[0.0, 0.0, 0.0], max_m=[0.5, 0.1, 0.1]), "target box"),
        (msg.ObstacleRequest(op="add", name="w", min_m=[0.5, 0.0, 0.0], max_m=[0.4, 0.1, 0.1]), "x from"),
        (msg.ObstacleRequest(op="add", name="w w", min_m=[0.4, 0.0, 0.0], max_m=[0.5, 0.1, 0.1]), "name"),
        (msg.ObstacleRequest(op="remove", name="nothing"), "no such obstacle"),
    ],
)
def test_a_request_it_cannot_take_is_refused_with_the_reason_and_the_held_obstacles_stay(bad, says):
    rig = Rig(settings=TAKES)
    request(rig, UNDER)
    held = dict(rig.core.obstacles.by_name)
    assert published(request(rig, bad)) == []
    assert says in rig.core.obstacles.refusal
    assert rig.core.obstacles.by_name == held and rig.core.obstacles.revision == 1


def test_a_number_beyond_a_double_never_reaches_the_controller():
    # The node decodes every request before it journals it: JSON's 1e999 is refused there (a NaN
    # cannot be written in JSON at all; the core refuses both anyway, `obstacles.check_obstacle`).
    raw = b'{"op": "add", "name": "w", "min_m": [0.4, 0, 0], "max_m": [0.5, 0.1, 1e999]}'
    with pytest.raises(msg.SchemaError, match=r"max_m\[2\]"):
        msg.from_json(raw, msg.ObstacleRequest, "obstacles/set")


def test_more_obstacles_than_the_limit_are_refused():
    rig = Rig(settings=TAKES)
    for i in range(MAX_RUNTIME_OBSTACLES + 1):
        x = 0.3 + 0.02 * i
        request(
            rig, msg.ObstacleRequest(op="add", name=f"p{i}", min_m=[x, 0.3, 0.0], max_m=[x + 0.01, 0.31, 0.1])
        )
    assert len(rig.core.obstacles.by_name) == MAX_RUNTIME_OBSTACLES
    assert f"{MAX_RUNTIME_OBSTACLES} obstacles held" in rig.core.obstacles.refusal


def test_a_controller_without_an_obstacle_region_takes_none():
    rig = Rig()  # settings as a journal from before run-time obstacles
    assert published(request(rig, UNDER)) == [] and "takes no obstacles" in rig.core.obstacles.refusal
    rig.run(1.0)
    assert not [o for o in rig.outputs if isinstance(o, Publish) and o.key == "obstacles"]


def test_the_final_check_never_sends_a_command_into_an_obstacle_added_after_its_chunk():
    # The chunk was planned (and projected) before the plate was there: a 4 cm step down from the
    # origin (where the rig's arm stays) puts G0's fingertips 2 cm into it. The controller sends
    # none of them; the step up, and a small step down that stays over the plate, still run.
    rig = Rig(settings=TAKES)
    rig.run(0.05)
    rig.chunk(1, np.stack([step(-0.04)] * 3 + [step(0.02), step(-0.005)]))
    request(rig, UNDER)
    rig.run(3.0)
    executed = [c.action.numpy()[2] for c in rig.executed()]
    assert executed == pytest.approx([0.02, -0.005])
    assert rig.core.keepout_refused == 3
    statuses = [o.message for o in rig.outputs if isinstance(o, Publish) and o.key == "controller_status"]
    assert statuses[-1].keepout_refused == rig.core.keepout_refused


def test_the_obstacles_are_announced_every_second_for_late_joiners():
    rig = Rig(settings=TAKES)
    request(rig, UNDER)
    rig.run(2.1)
    announced = [o.message for o in rig.outputs if isinstance(o, Publish) and o.key == "obstacles"]
    assert len(announced) >= 3 and all(a.boxes == announced[0].boxes for a in announced)


def test_a_journal_with_obstacle_requests_replays_byte_identical(tmp_path):
    rig = Rig(tmp_path, settings=TAKES)
    rig.run(0.05)
    rig.chunk(1, np.stack([step(-0.04)] * 3))
    request(rig, UNDER)
    request(rig, msg.ObstacleRequest(op="remove", name="nothing"))  # refused live, and in replay
    rig.run(2.0)
    request(rig, msg.ObstacleRequest(op="clear"))
    rig.chunk(2, np.stack([step(-0.04)] * 2))
    rig.run(1.5)
    rig.journal.close()
    report = replay_journal(tmp_path / "controller.journal")
    assert report.identical, report.summary()
    assert rig.core.keepout_refused >= 1


def test_a_restarted_controller_takes_up_the_obstacles_its_journal_holds_and_replays(tmp_path):
    from gadp_stack.stack.controller_core import ControllerCore
    from gadp_stack.stack.controller_node import _obstacle_requests

    rig = Rig(tmp_path, settings=TAKES)
    request(rig, UNDER)
    request(rig, msg.ObstacleRequest(op="remove", name="nothing"))  # refused: changes nothing again
    request(rig, msg.ObstacleRequest(op="add", name="post", min_m=[0.3, 0.2, 0.0], max_m=[0.32, 0.22, 0.2]))
    rig.journal.close()
    journal = tmp_path / "controller.journal"
    restarted = ControllerCore(TAKES, rig.core.profile_yaml, rig.core.profile_source)
    for payload in _obstacle_requests(journal):
        restarted.request_obstacles(msg.from_json(payload, msg.ObstacleRequest), 0)
    assert restarted.obstacles.by_name == rig.core.obstacles.by_name
    assert sorted(restarted.obstacles.by_name) == ["plate", "post"]
    assert _obstacle_requests(tmp_path / "none.journal") == []
    # A second restart reads only what the last controller journaled (its restored requests are
    # journaled after its `init`), never the first controller's again: no request is doubled.
    import msgspec

    from gadp_stack.bus.recordlog import RecordWriter
    from gadp_stack.stack.controller_core import JournalStart

    held = _obstacle_requests(journal)
    again = RecordWriter(journal)
    again.write("init", 0.0, 0, msgspec.json.encode(JournalStart(dataclasses.asdict(TAKES), "", "")))
    for payload in held:
        again.write("obstacle_request", 0.0, 0, payload)
    again.close()
    assert _obstacle_requests(journal) == held
