"""`gadp eval --ray ADDRESS` and `--matrix`: episodes run as Ray tasks on a Ray cluster (a local
head started here, as a user's cluster would be) give the records local workers give; the matrix
runs each row at both poses, resumably, with the command of each cell and its results page."""

from __future__ import annotations

import dataclasses
import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from conftest import free_port
from gadp_stack.experiments import matrix
from gadp_stack.experiments.evaluate import evaluate
from gadp_stack.experiments.matrix import MatrixRow, run_matrix
from gadp_stack.experiments.spec import EvalSpec
from gadp_stack.policy.config import shipped_checkpoint

pytestmark = pytest.mark.slow  # a Ray head and evaluation runs

RAY = Path(sys.executable).with_name("ray")
START_TIMEOUT_S = 120.0


@pytest.fixture
def ray_head(monkeypatch):
    """A Ray head on loopback, in its own process group (stopped with it, whatever else runs Ray),
    with token authentication as Ray 2.61 has it by default: the driver holds the cluster's token."""
    port = free_port()
    token = secrets.token_hex(16)
    monkeypatch.setenv("RAY_AUTH_MODE", "token")
    monkeypatch.setenv("RAY_AUTH_TOKEN", token)
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's socket paths must stay short
    head = subprocess.Popen(
        [str(RAY), "start", "--head", f"--port={port}", "--node-ip-address=127.0.0.1", "--num-cpus=2"]
        + ["--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={temp}", "--block"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=os.environ.copy(),
        start_new_session=True,
    )
    deadline = time.monotonic() + START_TIMEOUT_S
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            break
        except OSError:
            assert head.poll() is None, "ray start --head exited"
            assert time.monotonic() < deadline, f"no Ray head on port {port} after {START_TIMEOUT_S} s"
            time.sleep(0.5)
    yield f"127.0.0.1:{port}"
    os.killpg(head.pid, signal.SIGTERM)
    head.wait(timeout=60)


TIMINGS = ("wall_s", "mean_projection_ms")  # measured, not simulated


def _records(out: Path) -> list[dict]:
    episodes = json.loads((out / "episodes.json").read_text())["episodes"]
    return [{k: v for k, v in e.items() if k not in TIMINGS} for e in episodes]


def test_episodes_run_as_ray_tasks_give_the_records_local_workers_give(tmp_path, ray_head):
    spec = EvalSpec(shipped_checkpoint("ours"), tmp_path / "ray", ("G0",), ("block",), 1, randomize=True)
    evaluate(dataclasses.replace(spec, ray_address=ray_head))
    evaluate(dataclasses.replace(spec, out=tmp_path / "local", workers=1))
    ray_records = _records(tmp_path / "ray")
    assert len(ray_records) == 1 and ray_records == _records(tmp_path / "local")


def test_the_matrix_runs_each_row_at_both_poses_and_names_what_it_skipped(tmp_path, monkeypatch):
    ghost = MatrixRow("ghost", "dp3")
    monkeypatch.setitem(matrix.MATRICES, "paper", (ghost, MatrixRow("ours", "ours")))
    real = matrix.shipped_checkpoint
    monkeypatch.setattr(
        matrix, "shipped_checkpoint", lambda m: tmp_path / "absent.safetensors" if m == "dp3" else real(m)
    )
    cells = run_matrix("paper", tmp_path / "m", ["G0"], ["block"], 1, workers=1)
    assert [(c.row.name, c.pose, c.skipped is None) for c in cells] == [
        ("ghost", "fixed", False),
        ("ghost", "randomised", False),
        ("ours", "fixed", True),
        ("ours", "randomised", True),
    ]
    assert "absent.safetensors is not shipped" in cells[0].skipped
    randomised = tmp_path / "m" / "04-ours-randomised"
    command = (randomised / "command.txt").read_text()
    assert command.startswith("gadp eval --method ours --randomize --grippers G0 --objects block --trials 1")
    protocol = json.loads((randomised / "episodes.json").read_text())["protocol"]
    assert protocol["pose"] == "randomised" and protocol["method"] == "ours"
    page = (tmp_path / "m" / "RESULTS.md").read_text()
    assert "## 03-ours-fixed" in page and "## 04-ours-randomised" in page
    # Resumed: nothing is run again, and the records stay.
    before = (randomised / "episodes.jsonl").read_text()
    run_matrix("paper", tmp_path / "m", ["G0"], ["block"], 1, workers=1)
    assert (randomised / "episodes.jsonl").read_text() == before
