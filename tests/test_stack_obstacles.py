"""Run-time obstacles in the running stack: a wall the emulator builds between the object and the
bin, which the stack learns of only when `gadp obstacles add` tells the controller mid-episode.
The policy's projection keeps the hand out of it from its next chunk, the controller's final check
from its next command; malformed and outside-the-cell requests are refused with the reason and the
obstacles held stay; a controller journal with the requests in it replays byte-identical."""

import json
import subprocess
import time

import pytest
import yaml

from gadp_stack.bus import messages as msg
from gadp_stack.paths import PROFILE_DIR, REPO_ROOT
from gadp_stack.stack.replay import replay_journal
from stack_harness import CLI_START_S, GADP, BusWatch, new_namespace, start_run, stop_run

pytestmark = [pytest.mark.stack, pytest.mark.slow]  # the whole stack on real Zenoh, one episode

EPISODE_S = 150.0
# Between the object's region (y <= -0.02) and the bin (y >= 0.1), as tall as a shelf's side.
WALL_MIN, WALL_MAX = [0.36, 0.06, 0.0], [0.64, 0.08, 0.14]


@pytest.fixture
def walled_profile(tmp_path):
    raw = yaml.safe_load((PROFILE_DIR / "sim.yaml").read_text())
    for key in ("checkpoint", "ggcnn"):
        raw[key] = str((PROFILE_DIR / raw[key]).resolve())
    raw["emulator"] = {"obstacles": [{"name": "wall", "min_m": WALL_MIN, "max_m": WALL_MAX}]}
    path = tmp_path / "walled.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _query(watch: BusWatch, payload: bytes) -> tuple[bool, str]:
    replies = list(watch.session.get(watch.keys.obstacles_set, payload=payload, timeout=10.0))
    assert len(replies) == 1
    r = replies[0]
    return (True, r.ok.payload.to_string()) if r.ok is not None else (False, r.err.payload.to_string())


def test_a_wall_added_mid_episode_is_kept_out_of_and_bad_requests_change_nothing(walled_profile, tmp_path):
    ns = new_namespace("obstacles")
    watch = BusWatch(ns)
    run_dir = tmp_path / "run"
    proc = start_run(ns, run_dir, profile=walled_profile)
    try:
        watch.wait_for(
            lambda: [c for c in watch.of(msg.Command) if c.kind == "execute"], 90, "the first command"
        )
        added = subprocess.run(
            [*GADP, "obstacles", "add", "wall", "--min", ",".join(map(str, WALL_MIN)), "--max",
             ",".join(map(str, WALL_MAX)), "--profile", str(walled_profile), "--namespace", ns],
            capture_output=True, text=True, cwd=REPO_ROOT, timeout=CLI_START_S + 20,
        )  # fmt: skip
        assert added.returncode == 0, added.stderr
        assert added.stdout.strip() == "obstacles held (revision 1): wall"
        t_added = time.monotonic()
        for payload, says in (
            (b"{", "bad ObstacleRequest request"),
            (json.dumps({"op": "add", "name": "w", "min_m": [0.0, 0, 0], "max_m": [0.1, 0.1, 0.1]}).encode(),
             "outside the arm's target box"),
            (json.dumps({"op": "remove", "name": "shelf"}).encode(), "no such obstacle"),
            (json.dumps({"op": "add", "name": "w", "min_m": [0.4, 0, 0]}).encode(), "max_m is missing"),
        ):  # fmt: skip
            ok, text = _query(watch, payload)
            assert not ok and says in text, text
        after_refusals = time.monotonic()
        held = watch.wait_for(lambda: watch.of(msg.Obstacles, after_refusals), 5, "the next announcement")
        assert [(b.name, list(b.min_m), list(b.max_m)) for b in held[-1].boxes] == [
            ("wall", WALL_MIN, WALL_MAX)
        ]
        end = watch.wait_for(lambda: watch.of(msg.EpisodeEnd), EPISODE_S, "the episode's end")[-1]
        outcome = json.loads(end.outcome_json)
        assert outcome["contacts"]["obstacle"] == 0 and outcome["collisions"] == 0, outcome
        policy = [b.counters for b in watch.of(msg.Heartbeat, since=t_added) if b.header.node == "policy"]
        assert policy[-1].get("obstacle_updates", 0) >= 1
        chunks_after = [
            c for c in watch.of(msg.ActionChunk, since=t_added + 1.0) if c.header.node == "policy"
        ]
        assert chunks_after, "no chunk planned after the wall was added"
    finally:
        stop_run(proc)
        watch.close()
    report = replay_journal(run_dir / "controller.journal")
    assert report.identical, report.summary()
