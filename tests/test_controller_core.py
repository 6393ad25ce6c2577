"""The controller's logic without processes: timing on the robot clock, starvation hold, the
final limit clamp, gripper swaps at chunk boundaries, and journal replay."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import RecordWriter
from gadp_stack.cell_profile import default_cell
from gadp_stack.core import GripperProfile, Projector, SafetyConstraints
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.stack import limits
from gadp_stack.stack.controller_core import (
    RESYNC,
    SWAP_WAIT_MAX_S,
    ClockFault,
    ControllerCore,
    ControllerSettings,
    JournalStart,
    Publish,
    SwapExpired,
    SwapOrder,
)
from gadp_stack.stack.controller_node import JOURNAL_NAME, replay_event, swap_record
from gadp_stack.stack.replay import replay_journal

PERIOD = 0.02
SETTINGS = ControllerSettings(
    tick_period_s=PERIOD,
    execution_offset_s=0.1,
    max_starved_ticks=10,
    aggregation="latest_only",
    resume_on_fresh_chunk=True,
    swap_at="chunk_boundary",
    robot_state_timeout_s=0.5,
    table_z_m=0.0,
    eps_safe_m=0.01,
    swap_floor_z_m=0.07,  # the bin's 6 cm walls + eps_safe
)
G0_YAML = (GRIPPER_DIR / "G0.yaml").read_text()
BOUNDS = limits.CommandBounds.of(default_cell())
G3_YAML = (GRIPPER_DIR / "G3.yaml").read_text()
ORIGIN = np.array([0.5, 0.0, 0.2])


class Rig:
    """A core driven as the node drives it, journaling inputs and outputs the same way."""

    def __init__(self, tmp_path=None, settings=SETTINGS) -> None:
        self.core = ControllerCore(settings, G0_YAML, "G0.yaml")
        self.mono = 100.0
        self.sim_time = 0.0
        self.idle = True
        self.gripper_closed = False
        self.last_cmd = 0
        self.episode = 0
        self.origin = ORIGIN
        self.arm_profile: str | None = None
        self.commands: list[msg.Command] = []
        self.outputs: list = []
        self.journal = None
        if tmp_path is not None:
            import msgspec

            self.journal = RecordWriter(tmp_path / JOURNAL_NAME)
            self.journal.write(
                "init",
                0.0,
                0,
                msgspec.json.encode(JournalStart(dataclasses.asdict(settings), G0_YAML, "G0.yaml")),
            )

    def event(self, kind: str, payload: bytes = b"") -> list:
        wall = int(self.mono * 1e9)
        if self.journal:
            self.journal.write(kind, self.mono, wall, payload)
        out = replay_event(self.core, kind, self.mono, wall, payload)
        for o in out:
            if self.journal:
                self.journal.write(*_journaled(o, self.mono, wall))
            if isinstance(o, Publish) and o.key == "command":
                self.commands.append(o.message)
                if o.message.kind == "execute":
                    self.last_cmd = o.message.cmd_seq
        self.outputs.extend(out)
        return out

    def state(self, profile_id: str | None = None) -> None:
        pid = profile_id or self.arm_profile or self.core.profile.id
        s = msg.RobotState(
            header=msg.header("sim", 1, pid, self.episode),
            sim_time_s=self.sim_time,
            proprio=msg.Array.of(np.zeros(7)),
            tcp=msg.Array.of(self.origin),
            planning_origin=msg.Array.of(self.origin),
            gripper_closed=self.gripper_closed,
            idle=self.idle,
            last_command_seq=self.last_cmd,
            reflex=False,
        )
        self.event("state", msg.encode(s))

    def chunk(
        self,
        seq: int,
        actions: np.ndarray,
        profile_id: str | None = None,
        t_obs: float | None = None,
        start_tcp: np.ndarray = ORIGIN,
    ) -> None:
        pid = profile_id or self.core.profile.id
        h = msg.Header(node="policy", seq=seq, stamp_ns=0, profile_id=pid, episode=self.episode)
        a = msg.Array.of(np.asarray(actions, dtype=np.float64))
        c = msg.ActionChunk(
            header=h,
            obs_seq=1,
            obs_stamp_ns=0,
            t_obs=self.sim_time if t_obs is None else t_obs,
            dt=0.5,
            start_tcp=msg.Array.of(start_tcp),
            actions=a,
            denoised=a,
            projection_status="unchanged",
            compute_s=0.0,
            wait_s=0.0,
        )
        self.event("chunk", msg.encode(c))

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / PERIOD))):
            self.mono += PERIOD
            self.sim_time += PERIOD
            self.state()
            self.event("tick")

    def executed(self) -> list[msg.Command]:
        return [c for c in self.commands if c.kind == "execute"]


def _journaled(o, mono: float, wall: int) -> tuple:
    """An output as the controller node journals it."""
    import msgspec

    if isinstance(o, SwapOrder):
        return "out:swap", mono, wall, swap_record(o)
    if isinstance(o, SwapExpired):
        return "out:swap_expired", mono, wall, msgspec.json.encode(o)
    if isinstance(o, ClockFault):
        return "out:clock_fault", mono, wall, msgspec.json.encode(o)
    return "out:" + o.key, mono, wall, msg.encode(o.message)


def step(dz: float = -0.01, close: bool = False) -> np.ndarray:
    return np.array([0.0, 0.0, dz, 0.0, 0.0, 0.0, 0.0 if close else 1.0, 1.0 if close else 0.0])


def test_waits_for_the_first_chunk_then_runs_it_on_the_robot_clock():
    rig = Rig()
    rig.run(0.2)
    assert rig.core.state == "waiting" and not rig.executed()
    t_obs = rig.sim_time
    rig.chunk(1, np.stack([step()] * 3))
    rig.run(0.09)
    assert not rig.executed(), "ran before the execution offset"
    rig.run(0.04)
    assert len(rig.executed()) == 1
    rig.run(1.0)
    cmds = rig.executed()
    assert len(cmds) == 3
    assert [c.due for c in cmds] == pytest.approx([t_obs + 0.1 + 0.5 * i for i in range(3)])
    assert all(0.0 <= c.robot_time_s - c.due < PERIOD + 1e-9 for c in cmds)


def test_starvation_holds_then_stops_and_a_fresh_chunk_resumes():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step()]))
    rig.run(0.7)
    assert rig.core.state == "holding"
    rig.run(PERIOD * SETTINGS.max_starved_ticks)
    assert rig.core.state == "stopped"
    assert [c.kind for c in rig.commands] == ["hold", "execute", "hold", "stopped"]
    rig.chunk(2, np.stack([step()]))
    rig.run(0.2)
    assert rig.core.state == "running" and len(rig.executed()) == 2


def test_chunk_for_another_gripper_is_refused():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step()]), profile_id="G9@deadbeef")
    rig.run(1.0)
    assert not rig.executed()
    assert rig.core.scheduler.stats().chunks_refused == 1


def test_no_robot_state_means_no_command():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 3))
    for _ in range(100):  # the arm falls silent: ticks without states
        rig.mono += PERIOD
        rig.event("tick")
    assert rig.core.state == "no_robot"
    # Action 0 ran within the input timeout; action 1 (due 0.5 s later) did not.
    assert len(rig.executed()) == 1


def test_swap_waits_for_the_chunk_boundary_and_old_chunks_are_refused():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 3))
    rig.run(0.2)
    rig.idle = False
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.run(0.8)
    assert not any(isinstance(o, SwapOrder) for o in rig.outputs), "swapped in the middle of a chunk"
    rig.run(0.6)
    rig.idle = True  # the arm finished the chunk's last action
    rig.run(0.1)
    swaps = [o for o in rig.outputs if isinstance(o, SwapOrder)]
    assert len(swaps) == 1 and len(rig.executed()) == 3
    assert rig.core.state == "swapping"
    old_id = rig.core.profile.id
    rig.chunk(2, np.stack([step()]), profile_id=old_id)  # in flight during the swap: refused
    import json

    rig.event(
        "swap_reply",
        json.dumps({"ok": True, "yaml": G3_YAML, "source": "G3.yaml", "error": "", "request": "r"}).encode(),
    )
    g3 = GripperProfile.from_yaml(G3_YAML, "G3.yaml").id
    assert rig.core.profile.id == g3
    assert any(
        isinstance(o, Publish) and isinstance(o.message, msg.GripperMounted) and o.message.name == "G3"
        for o in rig.outputs
    )
    rig.chunk(3, np.stack([step()]), profile_id=old_id)
    rig.run(0.7)
    assert len(rig.executed()) == 3, "a chunk planned for the old gripper ran"
    rig.chunk(4, np.stack([step()]))
    rig.run(0.3)
    cmds = rig.executed()
    assert len(cmds) == 4 and cmds[-1].header.profile_id == g3


def test_action_boundary_swap_goes_after_the_running_action():
    from dataclasses import replace

    rig = Rig(settings=replace(SETTINGS, swap_at="action_boundary"))
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 3))
    rig.run(0.15)
    assert len(rig.executed()) == 1
    rig.idle = False
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.run(0.4)  # the action is still running
    assert not any(isinstance(o, SwapOrder) for o in rig.outputs)
    rig.idle = True
    rig.run(0.6)
    assert len([o for o in rig.outputs if isinstance(o, SwapOrder)]) == 1
    assert len(rig.executed()) == 1, "an action of the old gripper's chunk started after the swap request"


@pytest.mark.parametrize("swap_at", ["chunk_boundary", "action_boundary"])
def test_a_swap_waits_while_the_gripper_is_closed_and_the_chunks_run_on(swap_at):
    """A closed gripper may hold an object that new fingers would drop: the swap waits for the
    release (the policy keeps running its chunks meanwhile), then goes at the next boundary."""
    from dataclasses import replace

    rig = Rig(settings=replace(SETTINGS, swap_at=swap_at))
    rig.gripper_closed = True
    rig.run(0.05)
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.chunk(1, np.stack([step()] * 3))
    rig.run(2.0)
    assert not any(isinstance(o, SwapOrder) for o in rig.outputs), "swapped while the gripper was closed"
    assert len(rig.executed()) == 3, "the chunks stopped while the swap waited"
    assert rig.core.swap.waited_for == "release"
    rig.gripper_closed = False  # the policy released the object
    rig.run(0.3)
    assert len([o for o in rig.outputs if isinstance(o, SwapOrder)]) == 1


def test_a_swap_waits_until_the_longer_gripper_s_fingertips_clear_the_surfaces():
    """G0 -> G1 lowers the fingertips by 3.5 cm with no projection to check them: with G0's tips
    6 cm up (TCP at 7 cm) G1's would come to 2.6 cm, below the bin walls' 7 cm floor; the swap
    waits while the policy runs on, and goes once the arm has risen."""
    g1_yaml = (GRIPPER_DIR / "G1.yaml").read_text()
    rig = Rig()
    rig.origin = np.array([0.5, 0.0, 0.07])
    rig.run(0.05)
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=g1_yaml, source="G1.yaml")))
    rig.chunk(1, np.stack([step(dz=0.02)] * 2))
    rig.run(1.2)
    assert not any(isinstance(o, SwapOrder) for o in rig.outputs), "swapped into the surfaces"
    assert len(rig.executed()) == 2 and rig.core.swap.waited_for == "clearance"
    rig.origin = np.array([0.5, 0.0, 0.12])  # tips would be at 7.65 cm now
    rig.run(0.3)
    assert len([o for o in rig.outputs if isinstance(o, SwapOrder)]) == 1


def test_a_swap_out_of_a_tilted_mount_counts_the_flange_s_tilt():
    """Out of G3 tilted 15 degrees (held straight, so the flange is tilted back 15), a straight G3
    arrives tilted 15: its fingers reach 198.3 mm below the flange, not the 188.5 of a hand
    pointing down. With the TCP at 8.3 cm its tips would come to 6.5 cm, under the 7 cm floor."""
    rig = Rig()
    tilted = (GRIPPER_DIR / "mounts" / "G3-tilt15.yaml").read_text()
    rig.core = ControllerCore(SETTINGS, tilted, "G3-tilt15.yaml")
    straight_g3 = GripperProfile.from_yaml(G3_YAML, "G3.yaml")
    rig.origin = np.array([0.5, 0.0, 0.083])
    rig.state()
    assert rig.core.swap_blocker(straight_g3) == "clearance"
    rig.origin = np.array([0.5, 0.0, 0.095])
    rig.state()
    assert rig.core.swap_blocker(straight_g3) == ""


def test_a_swap_that_waits_too_long_for_the_release_is_refused_and_replays(tmp_path):
    rig = Rig(tmp_path)
    rig.gripper_closed = True  # e.g. a missed grasp the policy never opens again
    rig.run(0.05)
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.run(SWAP_WAIT_MAX_S + 1.0)
    expired = [o for o in rig.outputs if isinstance(o, SwapExpired)]
    assert len(expired) == 1 and "release" in expired[0].reason
    assert rig.core.swap.request is None and not any(isinstance(o, SwapOrder) for o in rig.outputs)
    rig.gripper_closed = False
    rig.run(1.0)
    assert not any(isinstance(o, SwapOrder) for o in rig.outputs), "an expired swap went after all"
    rig.journal.close()
    assert replay_journal(tmp_path / JOURNAL_NAME).identical


def test_a_swap_goes_in_the_next_episode_when_the_arm_refused_the_last_command():
    """Soak: a command sent as the episode ended is refused by the arm, which then never reports
    it run; a swap waiting for the arm to have run every command must not hold the arm forever."""
    from dataclasses import replace

    rig = Rig(settings=replace(SETTINGS, swap_at="action_boundary"))
    rig.run(0.05)
    rig.chunk(1, np.stack([step()]))
    rig.run(0.2)
    assert len(rig.executed()) == 1
    rig.last_cmd = 0  # the arm refused it: its episode had ended
    rig.episode = 1  # the next episode begins
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.run(0.3)
    assert len([o for o in rig.outputs if isinstance(o, SwapOrder)]) == 1


def test_failed_swap_keeps_the_mounted_gripper():
    import json

    rig = Rig()
    rig.run(0.05)
    before = rig.core.profile.id
    rig.event("swap_request", msg.to_json(msg.GripperRequest(profile_yaml=G3_YAML, source="G3.yaml")))
    rig.run(0.05)
    rig.event(
        "swap_reply",
        json.dumps(
            {"ok": False, "yaml": G3_YAML, "source": "G3.yaml", "error": "mujoco said no", "request": "r"}
        ).encode(),
    )
    assert rig.core.profile.id == before and not rig.core.swap.in_flight
    rig.chunk(1, np.stack([step()]))
    rig.run(0.3)
    assert len(rig.executed()) == 1


finite = st.floats(-10, 10, allow_nan=False)
wild = st.one_of(
    finite, st.just(float("nan")), st.just(float("inf")), st.just(-float("inf")), st.floats(-1e6, 1e6)
)


@settings(max_examples=300)
@given(hnp.arrays(np.float64, 8, elements=wild), hnp.arrays(np.float64, 3, elements=st.floats(-1, 1)))
def test_clamp_never_lets_a_bad_action_through(action, origin):
    floor = 0.02
    out, changed = limits.clamp_action(action, origin, floor, BOUNDS)
    if not np.all(np.isfinite(action)):
        assert out is None and changed
        return
    assert np.all(np.isfinite(out))
    assert np.all(np.abs(out[3:6]) <= BOUNDS.rotation_step_rad)
    goal = origin + out[:3]
    assert np.all(goal >= np.maximum(np.array(BOUNDS.workspace_min_m), [-np.inf, -np.inf, floor]) - 1e-12)
    assert np.all(goal <= np.array(BOUNDS.workspace_max_m) + 1e-12)
    inside = (
        np.all(origin >= np.array(BOUNDS.workspace_min_m))
        and np.all(origin <= np.array(BOUNDS.workspace_max_m))
        and origin[2] >= floor
    )
    if inside:
        assert np.all(np.abs(out[:3]) <= BOUNDS.step_m + 1e-12)


@given(hnp.arrays(np.float64, 8, elements=st.floats(-0.01, 0.01)))
def test_clamp_leaves_a_safe_action_alone(action):
    action[6:8] = [0.0, 1.0]
    out, changed = limits.clamp_action(action, ORIGIN, 0.02, BOUNDS)
    assert not changed and np.array_equal(out, action)


BIN_WALLS = [((0.57, 0.1, 0.0), (0.58, 0.3, 0.06)), ((0.38, 0.1, 0.0), (0.39, 0.3, 0.06))]


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(["G0", "G1", "G4", "G5"]),
    hnp.arrays(np.float64, 3, elements=st.floats(0, 1)),
    hnp.arrays(np.float64, (4, 3), elements=st.floats(-0.12, 0.12)),
)
def test_a_chunk_the_projection_certified_passes_the_final_check_unchanged(name, where, deltas):
    profile = GripperProfile.load(GRIPPER_DIR / f"{name}.yaml")
    constraints = SafetyConstraints.for_arm(default_cell(), 0.0, 0.01, BIN_WALLS)
    floor = constraints.table_z + constraints.eps_safe + profile.fingertip_below_tcp_m
    lo = np.maximum(np.array(BOUNDS.workspace_min_m), [-np.inf, -np.inf, floor + 0.06])  # above the walls
    origin = lo + where * (np.array(BOUNDS.workspace_max_m) - lo)
    safe, result = Projector(profile, constraints).project(origin, deltas)
    assert result.status in ("unchanged", "solved")
    for step in safe:
        action = np.concatenate([step, np.zeros(3), [0.0, 1.0]])
        out, changed = limits.clamp_action(action, origin, floor, BOUNDS)
        assert not changed, (step, origin)
        origin = origin + out[:3]


def test_commands_stay_in_limits_for_a_wild_chunk():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.array([[0.0, 0.0, -1.0, 0, 0, 0, 0, 1], [5.0, -5.0, 0.3, 9, 9, 9, 7, -7]]))
    rig.run(1.2)
    cmds = rig.executed()
    assert len(cmds) == 2
    floor = SETTINGS.table_z_m + SETTINGS.eps_safe_m + rig.core.profile.fingertip_below_tcp_m
    for c in cmds:
        a = c.action.numpy()
        assert np.all(np.abs(a[:3]) <= BOUNDS.step_m + 1e-12) and (ORIGIN + a[:3])[2] >= floor - 1e-12
    assert rig.core.clamped == 2
    # The first started where the chunk planned it; once it was clamped, the second started
    # elsewhere than planned.
    assert rig.core.clamped_on_plan == 1


def test_a_clamp_of_a_later_row_equal_to_an_earlier_one_is_counted_on_plan():
    """Five equal rows of -4 cm from 20 cm: the fifth would end below the floor and is clamped
    where the chunk planned it (16 cm below its start), though it equals the first row."""
    rig = Rig()
    rig.idle = False  # the arm reports its first origin throughout: the controller chains goals
    rig.run(0.05)
    rig.chunk(1, np.stack([step(dz=-0.04)] * 5))
    rig.run(3.0)
    assert len(rig.executed()) == 5
    assert rig.core.clamped == 1 and rig.core.clamped_on_plan == 1


def test_a_clamp_from_an_origin_the_arm_rebased_is_not_counted_against_the_projection():
    """A contact pushed the TCP 12 cm from where the chunk was planned from: the clamps change
    its commands, but none of them starts on the path the projection certified."""
    rig = Rig()
    rig.origin = ORIGIN + np.array([0.0, 0.0, -0.12])
    rig.run(0.05)
    rig.chunk(1, np.stack([step(dz=-0.07)] * 2), start_tcp=ORIGIN)
    rig.run(1.2)
    assert len(rig.executed()) == 2
    assert rig.core.clamped == 2 and rig.core.clamped_on_plan == 0


def test_non_finite_chunk_never_becomes_a_command():
    rig = Rig()
    rig.run(0.05)
    rig.chunk(1, np.stack([step(), step() * np.nan]))
    rig.run(1.2)
    assert not rig.executed()


def test_journal_replays_byte_identical_and_detects_tampering(tmp_path):
    rig = Rig(tmp_path)
    rig.run(0.05)
    rig.chunk(1, np.stack([step()] * 3))
    rig.run(1.8)
    rig.chunk(2, np.stack([step(close=True)] * 2), t_obs=rig.sim_time - 0.1)
    rig.run(1.5)
    rig.journal.close()
    report = replay_journal(tmp_path / JOURNAL_NAME)
    assert report.identical, report.summary()
    assert report.commands == len(rig.commands) and report.commands >= 5

    from gadp_stack.bus.recordlog import read_records

    records = list(read_records(tmp_path / JOURNAL_NAME))
    i = next(k for k, r in enumerate(records) if r[0] == "chunk")
    chunk = msg.decode(records[i][3])
    bumped = msg.encode(
        msg.ActionChunk(
            **{
                **{f: getattr(chunk, f) for f in chunk.__struct_fields__},
                "actions": msg.Array.of(chunk.actions.numpy() * 0.5),
            }
        )
    )
    tampered = tmp_path / "tampered" / JOURNAL_NAME
    w = RecordWriter(tampered)
    for r in records:
        w.write(*(r if r is not records[i] else [r[0], r[1], r[2], bumped]))
    w.close()
    assert not replay_journal(tampered).identical


def test_clamp_plans_from_where_the_arm_will_be_not_where_it_started():
    """While an action runs the arm reports the start of that action as its planning origin;
    the next action must be clamped from the end of the running one."""
    rig = Rig()
    rig.origin = np.array([0.5, 0.0, 0.10])
    rig.run(0.05)
    rig.idle = False  # from here the arm is busy and keeps reporting the same origin
    rig.chunk(1, np.stack([step(dz=-0.04)] * 3))
    rig.run(1.5)
    cmds = rig.executed()
    assert len(cmds) == 3
    floor = SETTINGS.table_z_m + SETTINGS.eps_safe_m + rig.core.profile.fingertip_below_tcp_m
    final_z = 0.10 + sum(c.action.numpy()[2] for c in cmds)
    assert final_z >= floor - 1e-12, f"the chunk ends {floor - final_z:.3f} m below the floor"
    assert cmds[0].action.numpy()[2] == pytest.approx(-0.04) and cmds[-1].action.numpy()[2] > -0.04


def test_a_restarted_controller_continues_the_arms_command_numbers():
    rig = Rig()
    rig.last_cmd = 40  # the arm ran 40 commands of the previous controller
    rig.run(0.05)
    rig.chunk(1, np.stack([step()]))
    rig.run(0.2)
    assert [c.cmd_seq for c in rig.executed()] == [41]


def test_an_arm_reporting_another_gripper_is_read_back_before_anything_runs():
    import json

    rig = Rig()
    g3 = GripperProfile.from_yaml(G3_YAML, "G3.yaml").id
    rig.arm_profile = g3  # e.g. the sim restarted with another gripper than the controller had
    rig.run(0.05)
    resync = [o for o in rig.outputs if isinstance(o, SwapOrder)]
    assert len(resync) == 1 and resync[0] == RESYNC
    rig.chunk(1, np.stack([step()]))
    rig.run(0.3)
    assert not rig.executed()
    rig.event(
        "swap_reply",
        json.dumps(
            {"ok": True, "yaml": G3_YAML, "source": "G3.yaml", "error": "", "request": "resync"}
        ).encode(),
    )
    assert rig.core.profile.id == g3
    rig.chunk(2, np.stack([step()]))
    rig.run(0.3)
    assert len(rig.executed()) == 1 and rig.executed()[0].header.profile_id == g3


def test_replay_of_a_restarted_controller_and_a_cut_tail(tmp_path):
    first = Rig(tmp_path)
    first.run(0.05)
    first.chunk(1, np.stack([step()] * 2))
    first.run(1.2)
    first.journal.close()
    second = Rig(tmp_path)  # appends a second init, as a restarted controller does
    second.last_cmd = first.last_cmd
    second.run(0.05)
    second.chunk(2, np.stack([step()]))
    second.run(0.3)
    second.journal.close()
    report = replay_journal(tmp_path / JOURNAL_NAME)
    assert report.identical, report.summary()
    assert report.commands == len(first.executed()) + len(second.executed()) + sum(
        c.kind != "execute" for c in first.commands + second.commands
    )

    from gadp_stack.bus.recordlog import read_records

    records = list(read_records(tmp_path / JOURNAL_NAME))
    last_input = max(i for i, r in enumerate(records) if not r[0].startswith("out:"))
    cut = tmp_path / "cut" / JOURNAL_NAME
    w = RecordWriter(cut)
    for r in records[: last_input + 1]:  # killed after journaling the input, before its outputs
        w.write(*r)
    w.close()
    assert replay_journal(cut).identical
