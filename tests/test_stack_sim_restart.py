"""kill -9 of the sim (the arm) mid-episode, after a gripper swap: the episode is reported failed
at once, the restarted sim comes back with the launch profile's gripper, the controller sees the
arm report another gripper than its own, reads it back and mounts it before anything runs, and
the next episode runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest

from gadp_stack.bus import messages as msg
from gadp_stack.paths import REPO_ROOT
from stack_harness import CLI_START_S, GADP, SWAP_TIMEOUT_S, BusWatch, new_namespace, start_run, stop_run

pytestmark = [pytest.mark.stack, pytest.mark.slow]


def test_sim_killed_after_a_swap(tmp_path):
    ns = new_namespace("simkill")
    watch = BusWatch(ns)
    proc = start_run(ns, tmp_path, "--episodes", "2")
    try:
        watch.wait_for(
            lambda: [c for c in watch.of(msg.Command) if c.kind == "execute" and c.header.episode == 0],
            120,
            "episode 0 running",
        )
        swap = subprocess.run(
            [*GADP, "gripper", "set", "G3", "--namespace", ns, "--timeout", str(SWAP_TIMEOUT_S)],
            capture_output=True,
            text=True,
            timeout=SWAP_TIMEOUT_S + CLI_START_S,
            cwd=REPO_ROOT,
        )
        assert swap.returncode == 0, swap.stderr
        sim_pid = [b.pid for b in watch.of(msg.Heartbeat) if b.header.node == "sim"][-1]
        t_kill = time.monotonic()
        os.kill(sim_pid, signal.SIGKILL)
        watch.wait_for(
            lambda: [m for m in watch.of(msg.GripperMounted, t_kill) if m.name == "G0"],
            90,
            "the controller re-mounting G0",
        )
        watch.wait_for(
            lambda: [
                c for c in watch.of(msg.Command, t_kill) if c.kind == "execute" and c.header.episode == 1
            ],
            120,
            "episode 1 running",
        )
        # No command went out between the kill and the re-mount for the wrong gripper.
        g0_id = [m for m in watch.of(msg.GripperMounted, t_kill) if m.name == "G0"][0].header.profile_id
        after = [c for c in watch.of(msg.Command, t_kill) if c.kind == "execute"]
        assert after and all(c.header.profile_id == g0_id for c in after if c.header.episode == 1)
        out = stop_run(proc)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        watch.close()
    outcomes = json.loads((tmp_path / "outcomes.json").read_text())
    assert outcomes["outcomes"][0]["reason"] == "sim restarted", out
    assert outcomes["restarts"]["sim"] == 1
