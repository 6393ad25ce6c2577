"""Shared fixtures of the Python test suite."""

import contextlib
import importlib.abc
import importlib.machinery
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

# Headless rendering; set before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT
from gadp_stack.stack.registry import NODE_NAMES

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "grippers"


# The tiers (pyproject.toml's markers): a test that starts what a mark names carries the mark, so
# that `make check` (none of them) never runs it. Cheap to see at the call: the command line of a
# process the test starts, and the emulator (PandaSim) built in the test's own process.
GADP_COMMANDS_MARKED = {
    "run": "stack",  # starts the stack's nodes
    "soak": "stack",
    "view": "stack",  # a viewer server, with rerun's own processes
    "bench stack": "stack",
    "bench operator": "stack",
    "driver check": "stack",  # starts a driver node
    "collect": "slow",  # emulator episodes
    "eval": "slow",
    "sim": "slow",
    "bench sim": "slow",
    "bench policy": "slow",  # benches: long runs
    "bench projection": "slow",
    "grasp-stability": "slow",
    "train": "slow",  # training
    "train-grasp": "slow",
}


def marks_needed(args) -> list[tuple[str, str]]:
    """The (mark, what) pairs a process started with `args` needs its test to carry."""
    argv = [str(a) for a in ([args] if isinstance(args, str | os.PathLike) else args)]
    words = " ".join(argv).split()
    needed = []
    if any(Path(w).name == "netns.sh" for w in words) or words[:2] in (["ip", "netns"], ["tc", "qdisc"]):
        needed.append(("root", "network namespaces"))
    if any(Path(w).name in ("chromium", "browser_viewer.py") for w in words):
        needed.append(("browser", "a browser"))
    if "gadp_stack.stack" in words and set(words[words.index("gadp_stack.stack") + 1 :][:1]) & set(
        NODE_NAMES
    ):
        needed.append(("stack", "a stack node"))
    if "gadp_stack.cli" in words:
        command = [w for w in words[words.index("gadp_stack.cli") + 1 :] if not w.startswith("-")][:2]
        for key in (" ".join(command), command[0] if command else ""):
            if key in GADP_COMMANDS_MARKED:
                needed.append((GADP_COMMANDS_MARKED[key], f"gadp {key}"))
                break
    return needed


@contextlib.contextmanager
def tier_guard(item: pytest.Item):
    """Fails a test that starts a stack, a browser or network namespaces, or builds the emulator
    (a PandaSim: for an episode or to measure a hand), without the mark that keeps it out of
    `make check`; held over the test's setup (its fixtures, of any scope) and its call."""
    marks = {m.name for m in item.iter_markers()}

    class MarkedPopen(subprocess.Popen):
        def __init__(self, args, *rest, **options):
            for mark, what in marks_needed(args):
                if mark not in marks:
                    pytest.fail(f"{item.nodeid} starts {what} ({args}) without @pytest.mark.{mark}", False)
            super().__init__(args, *rest, **options)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(subprocess, "Popen", MarkedPopen)
        RUNNING.append((item.nodeid, marks))
        try:
            yield
        finally:
            RUNNING.pop()


# The test whose setup or call runs now, (node id, marks): what the emulator's guard reads.
RUNNING: list[tuple[str, set[str]]] = []
EMULATOR = "gadp_stack.sim.env"


def guard_emulator(env) -> None:
    """Makes building a PandaSim fail the running test unless it is marked slow (once, for the
    whole session: the guard reads RUNNING)."""
    build = env.PandaSim.__init__

    def guarded(self, *args, **options):
        if RUNNING and "slow" not in RUNNING[-1][1]:
            pytest.fail(f"{RUNNING[-1][0]} builds the emulator (PandaSim) without @pytest.mark.slow", False)
        build(self, *args, **options)

    env.PandaSim.__init__ = guarded


class EmulatorImport(importlib.abc.MetaPathFinder):
    """Guards the emulator as it is first imported, whenever that is (a test module, a fixture,
    or a test's own lazy import), without importing it (and mujoco) into a run that never does."""

    def find_spec(self, fullname, path, target=None):
        if fullname != EMULATOR:
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is not None and spec.loader is not None:
            exec_module = spec.loader.exec_module

            def exec_and_guard(module):
                exec_module(module)
                guard_emulator(module)

            spec.loader.exec_module = exec_and_guard
        return spec


if EMULATOR in sys.modules:
    guard_emulator(sys.modules[EMULATOR])
else:
    sys.meta_path.insert(0, EmulatorImport())


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    with tier_guard(item):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    with tier_guard(item):
        return (yield)


def gadp_env(columns: int | None = 250) -> dict[str, str]:
    """The environment of a `gadp` subprocess: this checkout's package (PYTHONPATH: the venv's
    editable install may point at another checkout); `columns` None is a pipe (no COLUMNS, no
    terminal)."""
    env = {"PATH": "", "PYTHONPATH": str(REPO_ROOT / "python")}
    if columns is not None:
        env["COLUMNS"] = str(columns)
    return env


def refused_field(path: Path) -> str:
    """The field an invalid profile fixture's `# refused-field:` header says the core refuses."""
    return re.search(r"^# refused-field: (\S+)$", path.read_text(), re.M).group(1)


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
