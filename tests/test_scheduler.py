"""The action-chunk scheduler through the Python API."""

import numpy as np
import pytest

from gadp_stack.core import ActionScheduler, SchedulerError, aggregation_names


def test_registry_names():
    assert aggregation_names()[:4] == ["latest_only", "weighted_average", "average", "conservative"]
    with pytest.raises(SchedulerError, match="latest_only"):
        ActionScheduler("G0@x", aggregation="median")


def test_stale_actions_are_dropped_and_the_rest_run_in_order(profiles):
    pid = profiles["G0"].id
    s = ActionScheduler(pid, action_dim=3)
    actions = np.arange(12, dtype=float).reshape(4, 3)
    report = s.submit(seq=1, t_obs=0.0, dt=0.5, profile_id=pid, actions=actions, now=0.3)
    assert (report.queued, report.stale, report.merged, report.superseded) == (3, 1, 0, 0)
    assert s.tick(0.4).kind == "wait"
    cmd = s.tick(0.5)
    assert cmd.kind == "execute" and cmd.due == 0.5 and cmd.seq == 1
    np.testing.assert_array_equal(cmd.action, actions[1])
    assert cmd.action.dtype == np.float64


def test_chunks_for_another_gripper_are_refused(profiles):
    s = ActionScheduler(profiles["G0"].id, action_dim=3)
    with pytest.raises(SchedulerError, match="G3@"):
        s.submit(1, 0.0, 0.5, profiles["G3"].id, np.zeros((2, 3)), 0.1)
    s.mount_profile(profiles["G3"].id)
    assert s.submit(2, 0.0, 0.5, profiles["G3"].id, np.zeros((2, 3)), 0.1).queued == 1


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_never_reach_the_queue(profiles, bad):
    pid = profiles["G0"].id
    s = ActionScheduler(pid, action_dim=3)
    actions = np.zeros((3, 3))
    actions[2, 1] = bad
    with pytest.raises(SchedulerError, match="action 2 element 1"):
        s.submit(1, 0.0, 0.5, pid, actions, 0.1)
    assert s.queued == 0
    assert s.tick(0.2).kind == "hold"


def test_starvation_stops_until_resume(profiles):
    pid = profiles["G0"].id
    s = ActionScheduler(pid, action_dim=3, max_starved_ticks=2)
    assert s.tick(0.0).kind == "hold", "waiting for the first chunk"
    s.submit(1, 0.0, 0.5, pid, np.zeros((2, 3)), 0.1)
    assert s.tick(0.5).kind == "execute"
    assert s.tick(1.0).kind == "hold"
    assert s.tick(1.01).kind == "stopped"
    assert s.is_stopped and s.tick(1.02).kind == "stopped"
    s.resume(1.03)
    assert not s.is_stopped
    assert s.stats().stops == 1


def test_wrong_action_width_is_refused(profiles):
    pid = profiles["G0"].id
    s = ActionScheduler(pid, action_dim=7)
    with pytest.raises(SchedulerError, match=r"\(N, 7\)"):
        s.submit(1, 0.0, 0.5, pid, np.zeros((2, 3)), 0.1)
