"""The grasp descent in the stack (`grasp.descent` in a launch profile): the policy node sends the
chunk `gadp eval --grasp-descent` would execute, one open step down inserted before the jaw first
closes, and the controller runs it as it runs any chunk (its final check included). Then the sim
refuses an episode of an object it does not ship."""

import json
import time

import numpy as np
import pytest
import yaml

from gadp_stack.bus import messages as msg
from gadp_stack.paths import OBJECT_DIR, PROFILE_DIR
from gadp_stack.policy.grasp_descent import OPEN_CHANNELS, closes_at
from stack_harness import BusWatch, new_namespace, start_run, stop_run

pytestmark = [pytest.mark.stack, pytest.mark.slow]  # the whole stack on real Zenoh, one episode

EPISODE_S = 150.0
N_ACTION_STEPS = 3  # the shipped checkpoint's chunk
SHIPPED_OBJECTS = [p.stem for p in OBJECT_DIR.glob("*.yaml")]


@pytest.fixture
def descent_profile(tmp_path):
    raw = yaml.safe_load((PROFILE_DIR / "sim.yaml").read_text())
    for key in ("checkpoint", "ggcnn"):
        raw[key] = str((PROFILE_DIR / raw[key]).resolve())
    raw["grasp"] = {"descent": True}
    raw["episode"] = {**raw["episode"], "object": "banana", "randomize": True}
    path = tmp_path / "descent.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_the_policy_node_sends_the_descent_and_the_episode_runs_it(descent_profile, tmp_path):
    ns = new_namespace("descent")
    watch = BusWatch(ns)
    # Two episodes: the sim still serves while the second runs, for the refused request below.
    proc = start_run(ns, tmp_path / "run", "--episodes", "2", profile=descent_profile)
    try:
        end = watch.wait_for(lambda: watch.of(msg.EpisodeEnd), EPISODE_S, "the first episode's end")[-1]
        chunks = [c for c in watch.of(msg.ActionChunk) if c.header.node == "policy"]
        longer = [c for c in chunks if len(c.actions.numpy()) == N_ACTION_STEPS + 1]
        assert longer, f"no chunk with a descent among {len(chunks)}"
        steps = {}
        for c in longer:  # the inserted row: open, straight down, before the close it serves
            actions = c.actions.numpy()
            j = closes_at(actions, closed=False)
            assert j is not None and j >= 1
            steps[c.header.seq] = actions[j - 1]
            assert tuple(actions[j - 1, 6:8]) == OPEN_CHANNELS and actions[j - 1, 2] < 0
        executed = [
            c
            for c in watch.of(msg.Command)
            if c.kind == "execute"
            and c.chunk_seq in steps
            and np.array_equal(c.action.numpy(), steps[c.chunk_seq])
        ]
        assert executed, "no descent step was executed"
        beats = [b.counters for b in watch.of(msg.Heartbeat) if b.header.node == "policy"]
        assert beats[-1].get("grasp_descents", 0) >= len(longer)
        outcome = json.loads(end.outcome_json)
        assert outcome["collisions"] == 0 and outcome["min_clearance_m"] >= 0.009
        # An object the sim does not ship is refused with its reason; the running episode goes on.
        watch.wait_for(
            lambda: [c for c in watch.of(msg.Command) if c.kind == "execute" and c.header.episode == 1],
            60,
            "the second episode running",
        )
        unknown = json.dumps({"episode": 5, "seed": 100000, "object": "mug"})
        replies = list(watch.session.get(watch.keys.episode_start, payload=unknown, timeout=10.0))
        assert [r.err.payload.to_string() for r in replies if r.ok is None] == [
            "object 'mug': not an object this sim ships (" + ", ".join(sorted(SHIPPED_OBJECTS)) + ")"
        ]
        second = watch.wait_for(
            lambda: [e for e in watch.of(msg.EpisodeEnd) if e.header.episode == 1],
            EPISODE_S,
            "the second end",
        )[-1]
        assert second.reason != "superseded"
    finally:
        stop_run(proc)
        watch.close()
        time.sleep(0.1)
