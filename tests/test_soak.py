"""`gadp soak`, short: episodes back to back on the real stack while an outside client swaps the
gripper every 15 s and a node other than the sim is killed every 40 s (a swap that waits for the
release holds the soak's loop, so the kills leave room for one). Every episode ends with
a cause, every swap is mounted, the killed nodes come back, the arm's ledger has no lost or
duplicated command, no node logged a traceback, and the summary and plot are written."""

import json
import subprocess

import pytest

from gadp_stack.paths import REPO_ROOT
from stack_harness import GADP

pytestmark = [pytest.mark.stack, pytest.mark.slow]

MINUTES = 2.0
SWAP_EVERY_S = 15.0
KILL_EVERY_S = 40.0


def test_a_short_soak_survives_swaps_and_kills(tmp_path):
    out = tmp_path / "soak"
    r = subprocess.run(
        [*GADP, "soak", "configs/profiles/sim.yaml", "--minutes", str(MINUTES)]
        + ["--swap-every", str(SWAP_EVERY_S), "--kill-every", str(KILL_EVERY_S), "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=60 * MINUTES + 240,
        cwd=REPO_ROOT,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    summary = json.loads(r.stdout)
    assert summary == json.loads((out / "summary.json").read_text())
    print(f"soak {MINUTES} min: {summary}")
    assert summary["episodes"] >= 2
    assert sum(summary["causes"].values()) == summary["episodes"]
    assert set(summary["causes"]) <= {"success", "contact", "missed_grasp", "drop", "timeout"}
    # A swap deferred for the release holds the loop for up to ~20 s, so fewer than one per 15 s.
    assert summary["swaps"] >= 2 and summary["swaps_failed"] == 0
    events = json.loads((out / "events.json").read_text())
    killed = [k["node"] for k in events["kills"]]
    assert len(killed) == summary["kills"] >= 2
    for node in set(killed):
        assert summary["restarts"][node] == killed.count(node), (node, summary["restarts"])
    assert summary["restarts"]["sim"] == 0
    assert summary["command_ledger"]["commands_lost"] == 0
    assert summary["command_ledger"]["commands_duplicated"] == 0
    assert summary["tracebacks"] == 0
    assert (out / "rss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_profile_with_a_baseline_checkpoint_is_refused_before_the_stack_starts(tmp_path):
    from gadp_stack.experiments.soak import soak
    from gadp_stack.stack.profile import LaunchProfileError

    baseline = REPO_ROOT / "tests/fixtures/profiles/invalid-baseline-checkpoint.yaml"
    with pytest.raises(LaunchProfileError) as refused:
        soak(baseline, 1.0, 15.0, 40.0, tmp_path)
    assert refused.value.key == "checkpoint" and "gadp eval --method" in str(refused.value)
    assert not (tmp_path / "run.log").exists()  # refused before the stack's log was opened
