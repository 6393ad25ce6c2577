"""The two-host stack (tests/test_multihost.py's namespaces) over a link impaired with `tc netem`
(`gadp bench network`'s profiles: lossy, 30 +- 10 ms each way, 2 % loss, reordering; spiky, 200 ms
delay spikes) and, as the control, the clean link; one episode each, the link cut once in it.
Checked: the episode ends (with success over the lossy link), no command ran twice or out of
order, every action the bus log shows arrived stale was dropped and counted, nothing touched,
the arm held while the link was down and resumed after. Needs root, iproute2 and a kernel with
sch_netem: where `tc` refuses netem, the impaired profiles are skipped with tc's own error."""

from __future__ import annotations

import pytest

from gadp_stack.experiments.bench import network
from gadp_stack.experiments.two_hosts import NetemUnavailable

pytestmark = [pytest.mark.root, pytest.mark.stack, pytest.mark.slow]  # network namespaces, a stack in each

SEED = 170_299  # evaluation seeds (docs/seeds.md); the measurements use 170 200 on
# Past the queued rest of a chunk (up to 1.5 s) and the profile's max_starved_s (2 s): the
# controller stops, and resumes on the first fresh chunk after the heal.
OUTAGE_S = 4.0


@pytest.fixture(scope="module", params=list(network.LINK_PROFILES))
def run(request, tmp_path_factory):
    link = network.LINK_PROFILES[request.param]
    try:
        return network.measure(link, 1, SEED, OUTAGE_S, tmp_path_factory.mktemp(f"netem-{link.name}"))
    except NetemUnavailable as e:
        pytest.skip(f"{link.name}: {e}")


def test_the_episode_ends_with_success_over_the_lossy_link(run):
    (episode,) = run.episodes
    assert episode.reason in ("success", "max_actions", "reflex"), episode  # not the timeout
    if run.link.name == "lossy":
        assert episode.success, episode


def test_no_command_ran_twice_or_out_of_order(run):
    c = run.commands
    assert c.executed > 0
    assert (c.executed_twice, c.executed_out_of_order, c.duplicated) == (0, 0, 0), c


def test_every_action_that_arrived_stale_was_dropped_and_counted(run):
    s = run.staleness
    assert s.stale_executed == 0, s
    assert s.actions_stale >= s.stale_on_arrival, s


def test_nothing_touched(run):
    assert run.contacts == 0, run.episodes


def test_the_arm_held_while_the_link_was_down_and_resumed_after(run):
    (outage,) = run.outages
    assert outage.held and set(outage.states) <= {"holding", "stopped"}, outage
    assert outage.resumed_after_s is not None, outage
    assert run.holds.stops >= 1 and run.holds.recoveries >= 1, run.holds


def test_the_spiky_link_spiked(run):
    assert run.spikes > 0 if run.link.spike_every_s else run.spikes == 0
