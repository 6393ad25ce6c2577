"""`gadp bench operator` reads the figures `gadp gripper set` prints: the swap's own report."""

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from conftest import run_gadp
from gadp_stack.bus import messages as msg
from gadp_stack.experiments.bench.operator import reported_s
from gadp_stack.stack.operator import swap_report

SECONDS = st.floats(0.0, 120.0, allow_nan=False)


@given(SECONDS, SECONDS, st.one_of(st.none(), SECONDS), st.sampled_from(["action_boundary", "release"]))
def test_the_bench_reads_the_last_time_the_swap_reports(mounted, waited, first_chunk, boundary):
    answer = msg.GripperSwapped(
        profile_id="G3@0123abcd",
        name="G3 (long) 2F",
        elapsed_s=mounted,
        boundary=boundary,
        boundary_wait_s=waited,
        swap_s=0.08,
    )
    line = swap_report(answer, mounted, first_chunk)
    want = round(first_chunk if first_chunk is not None else mounted, 3)
    assert reported_s(f"progress line\n{line}\n") == want


def test_a_call_that_reports_no_mount_has_no_reported_time():
    assert reported_s("") is None
    assert reported_s("no controller answered on gadp/gripper/set within 3.0 s") is None


@pytest.mark.stack
def test_the_bench_swaps_a_running_stack_and_reports_each_call():
    """Two swaps on a live stack: each call mounts its gripper (exit 0), reports its time, and its
    wall time holds that report (no figure is asserted: speed is the bench's to show)."""
    r = run_gadp("bench", "operator", "--swaps", "2", "--json", timeout_s=600)
    assert r.returncode == 0, r.stderr
    bench = json.loads(r.stdout)
    assert [c["gripper"] for c in bench["calls"]] == ["G3", "G0"]
    for call in bench["calls"]:
        assert call["exit_code"] == 0
        assert 0 < call["reported_s"] < call["wall_s"]
    assert bench["beyond_max_s"] >= bench["beyond_p50_s"] > 0
    assert bench["interpreter_p50_s"] > 0
