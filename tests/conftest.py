"""Shared fixtures of the Python test suite."""

import contextlib
import os
import socket
import subprocess
import sys
from pathlib import Path

# Headless rendering; set before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "grippers"


def gadp_env(columns: int | None = 250) -> dict[str, str]:
    """The environment of a `gadp` subprocess: this checkout's package (PYTHONPATH: the venv's
    editable install may point at another checkout); `columns` None is a pipe (no COLUMNS, no
    terminal)."""
    env = {"PATH": "", "PYTHONPATH": str(REPO_ROOT / "python")}
    if columns is not None:
        env["COLUMNS"] = str(columns)
    return env


def run_gadp(*args: str, columns: int | None = 250, timeout_s: float = 300) -> subprocess.CompletedProcess:
    """`gadp ARGS` in a subprocess, waited for (see gadp_env)."""
    return subprocess.run(
        [sys.executable, "-m", "gadp_stack.cli", *args],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env=gadp_env(columns),
        timeout=timeout_s,
    )


def free_ports(n: int) -> list[int]:
    """`n` distinct TCP ports free on the loopback now (the OS's picks, all held until each is
    known, so no two are the same), for servers a test starts."""
    with contextlib.ExitStack() as held:
        sockets = [held.enter_context(socket.socket()) for _ in range(n)]
        for s in sockets:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in sockets]


def free_port() -> int:
    """A TCP port free on the loopback now (the OS's pick), for a server a test starts."""
    return free_ports(1)[0]


def expected_field(path: Path) -> str:
    """The field an invalid fixture must be refused for (its `# expect-field:` header)."""
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect-field: "), f"{path} lacks its header"
    return first.removeprefix("# expect-field: ")


@pytest.fixture(scope="session")
def profiles() -> dict[str, GripperProfile]:
    return {p.stem: GripperProfile.load(p) for p in sorted(GRIPPER_DIR.glob("G*.yaml"))}
