"""`gadp view RUN --web` in a real browser: Debian's Chromium (scripts/setup.sh installs it),
headless and driven by Playwright, opens the address the command prints, and rerun's web viewer
there must have received the run's recording over its gRPC proxy. The recording the viewer holds
(what its "save recording" writes) is read back with `rerun rrd print`: it must carry the run's
recording id and every row of every entity of the file."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from conftest import free_ports, gadp_env
from gadp_stack.paths import REPO_ROOT
from gadp_stack.stack.recorder_node import RERUN_NAME, chunk_path, open_recording

pytestmark = [pytest.mark.browser, pytest.mark.stack]  # Chromium against a gadp view server

RERUN = Path(sys.executable).parent / "rerun"
STEPS = 25
START_TIMEOUT_S = 30.0
# Generous: the viewer's wasm (tens of MB) compiles on a software-rendered, possibly busy machine.
APP_START_TIMEOUT_S = 120.0
RECEIVE_TIMEOUT_S = 30.0
BROWSER_TIMEOUT_S = APP_START_TIMEOUT_S + RECEIVE_TIMEOUT_S + 90.0  # and Chromium's start
BROWSER_SCRIPT = Path(__file__).with_name("browser_viewer.py")
CHUNK_LINE = re.compile(r"with (\d+) rows .* - (/\S+) - data columns")
RECORDING_ID = re.compile(r'StoreId\(\s*Recording,\s*"[^"]*",\s*"([^"]*)"')


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    """A run folder whose recording is written as the recorder writes one (its stream without a
    footer, its entity paths, archetypes and timeline), small enough to load at once."""
    run = tmp_path / "run-view-web"
    run.mkdir()
    rec = open_recording(rr, run / RERUN_NAME, run.name)
    rec.log(
        "world/table",
        rr.Boxes3D(centers=[[0.5, 0.0, -0.005]], half_sizes=[[0.5, 0.6, 0.005]], fill_mode="solid"),
        static=True,
    )
    start = np.array([0.5, 0.0, 0.3])
    for step in range(STEPS):
        rec.set_time("robot_time", duration=0.02 * step)
        tcp = start - [0.0, 0.0, 0.004 * step]
        rec.log("world/tcp", rr.Points3D([tcp], radii=0.006, colors=[[40, 200, 40]]))
        rec.log("safety/fingertip_above_table_m", rr.Scalars(float(tcp[2] - 0.1)))
    actions = np.tile([0.0, 0.01, -0.002, 0.0, 0.0, 0.0, 0.0], (8, 1))
    rec.log("world/chunk/projected", rr.LineStrips3D([chunk_path(start, actions)], radii=0.002))
    rec.log("episodes", rr.TextLog("episode 0: success"))
    rec.flush()
    return run


def recording_contents(rrd: Path) -> tuple[str, Counter]:
    """The recording id of an .rrd and its row count per entity, from `rerun rrd print`."""
    printed = subprocess.run(
        [str(RERUN), "rrd", "print", str(rrd)], capture_output=True, text=True, check=True, timeout=60
    ).stdout
    ids = set(RECORDING_ID.findall(printed))
    assert len(ids) == 1, f"{rrd}: one recording expected, found {ids}"
    rows: Counter = Counter()
    for count, entity in CHUNK_LINE.findall(printed):
        rows[entity] += int(count)
    return ids.pop(), rows


@pytest.fixture
def web_viewer(run_dir: Path, tmp_path: Path):
    """`gadp view RUN --web` on free ports, once its page answers; yields the address it printed.
    Stopped as Ctrl-C stops it, in its own process group (rerun's children go with it)."""
    log = tmp_path / "view.log"
    port, grpc_port = free_ports(2)
    command = [sys.executable, "-m", "gadp_stack.cli", "view", str(run_dir), "--web"]
    command += ["--port", str(port), "--grpc-port", str(grpc_port)]
    with log.open("w") as out:
        viewer = subprocess.Popen(
            command,
            stdout=out,
            stderr=subprocess.STDOUT,
            cwd=REPO_ROOT,
            env=gadp_env(),
            start_new_session=True,
        )
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        url = None
        while url is None and time.monotonic() < deadline and viewer.poll() is None:
            printed = re.search(r"web viewer: (\S+)", log.read_text())
            if printed is not None:
                try:
                    urllib.request.urlopen(printed.group(1), timeout=2).close()
                    url = printed.group(1)
                except OSError:
                    pass  # printed before rerun starts: its server is not listening yet
            time.sleep(0.3)
        assert url is not None, f"gadp view --web served no page:\n{log.read_text()}"
        yield url
    finally:
        with contextlib.suppress(ProcessLookupError):  # a viewer that exited took its group along
            os.killpg(viewer.pid, signal.SIGINT)
        try:
            viewer.wait(timeout=10)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(viewer.pid, signal.SIGKILL)
            viewer.wait()


def test_web_viewer_in_a_browser_receives_the_whole_recording(run_dir, web_viewer, tmp_path):
    recording_id, file_rows = recording_contents(run_dir / RERUN_NAME)
    assert recording_id == run_dir.name and file_rows["/world/tcp"] == STEPS
    held = tmp_path / "held-by-viewer.rrd"
    command = [sys.executable, str(BROWSER_SCRIPT), web_viewer, str(held)]
    command += [str(APP_START_TIMEOUT_S), str(RECEIVE_TIMEOUT_S)]
    # Its own process and group: a hang in Playwright's driver is killed with them.
    browser = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        out, err = browser.communicate(timeout=BROWSER_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(browser.pid, signal.SIGKILL)
        out, err = browser.communicate()
        pytest.fail(f"the browser check did not finish in {BROWSER_TIMEOUT_S:.0f} s:\n{err[-3000:]}")
    assert browser.returncode == 0, err[-4000:]
    report = json.loads(out.strip().splitlines()[-1])
    assert report["snapshots"] > 0 and held.is_file(), f"the viewer held no recording: {report}"
    held_id, held_rows = recording_contents(held)
    assert held_rows == file_rows, f"the viewer holds {dict(held_rows)}, the file {dict(file_rows)}"
    assert held_id == recording_id
    assert not report["panicked"]
    assert not report["page_errors"], report["page_errors"]
