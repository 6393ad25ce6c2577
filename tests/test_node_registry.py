"""The node registry: the one list the profile, the supervisor and the node entry point use."""

import ast
import subprocess
import sys
from types import SimpleNamespace
from unittest import mock

import pytest
from pydantic import ValidationError

from gadp_stack.paths import PROFILE_DIR, REPO_ROOT
from gadp_stack.stack import supervisor as supervisor_module
from gadp_stack.stack.node import Node
from gadp_stack.stack.profile import LaunchProfile, json_schema, load_profile
from gadp_stack.stack.registry import CRITICAL, NODE_NAMES, NODES

REQUIRED = {"name": "x", "gripper": "x", "checkpoint": "x", "ggcnn": "x"}


@pytest.fixture
def supervised(tmp_path, monkeypatch):
    """A supervisor of the shipped one-host profile with no Zenoh session and fake children, and
    the list of the commands it runs."""
    launched: list[list[str]] = []

    class Proc:
        pid = 1

        def __init__(self, cmd, **_):
            launched.append(cmd)

        def poll(self):
            return None  # running

    monkeypatch.setattr(supervisor_module, "open_session", mock.MagicMock())
    # The supervisor's own view of `subprocess` only: patching the module's Popen would also hand
    # Proc to whatever else starts a process meanwhile (ctypes' find_library, on torch's first import).
    fake = SimpleNamespace(**{name: getattr(subprocess, name) for name in subprocess.__all__})
    fake.Popen = Proc
    monkeypatch.setattr(supervisor_module, "subprocess", fake)
    return supervisor_module.Supervisor(load_profile(PROFILE_DIR / "sim.yaml"), "local", tmp_path), launched


def test_the_supervisor_starts_every_node_in_registry_order_through_the_package_entry_point(supervised):
    sup, launched = supervised
    sup.start_all()
    assert [cmd[1:4] for cmd in launched] == [["-m", "gadp_stack.stack", n] for n in NODE_NAMES]


def test_the_supervisor_stops_for_exactly_the_critical_nodes(supervised):
    sup, _ = supervised
    assert CRITICAL == ("sim", "controller")
    for name in NODE_NAMES:
        sup.children[name].failed = True
        assert sup.critical_failure() == (name if name in CRITICAL else None)
        sup.children[name].failed = False


@pytest.mark.parametrize("spacing_s, gives_up", [(10.0, True), (700.0, False)])
def test_a_node_is_given_up_only_after_max_restarts_within_the_window(
    supervised, monkeypatch, spacing_s, gives_up
):
    """The controller may be restarted twice within 600 s (the shipped profile): a third crash
    within the window gives it up; crashes further apart than the window are forgiven."""
    sup, _ = supervised
    clock = [1000.0]
    monkeypatch.setattr(supervisor_module.time, "monotonic", lambda: clock[0])

    class Killed:
        pid = 2

        def poll(self):
            return -9

    restart = sup.spec.node("controller").restart
    assert (restart.max_restarts, restart.window_s) == (2, 600.0)
    child = sup.children["controller"]
    for other in sup.children.values():
        other.done = other is not child  # this test watches the controller alone
    for _ in range(restart.max_restarts + 1):
        child.proc = Killed()
        sup.supervise()  # sees the exit
        clock[0] += spacing_s
        sup.supervise()  # restarts it after the backoff, unless given up
    assert child.failed is gives_up
    assert child.restarts == (restart.max_restarts if gives_up else restart.max_restarts + 1)


def test_the_profile_has_one_section_per_registered_node():
    processes = LaunchProfile.model_fields["processes"].annotation
    assert tuple(processes.model_fields) == NODE_NAMES
    assert set(json_schema()["$defs"]["Processes"]["properties"]) == set(NODE_NAMES)
    assert LaunchProfile(**REQUIRED).nodes_on("local") == list(NODE_NAMES)


@pytest.mark.parametrize("name", NODE_NAMES)
def test_a_profile_may_disable_only_the_nodes_that_are_not_critical(name):
    off = {**REQUIRED, "processes": {name: {"enabled": False}}}
    if name in CRITICAL:
        with pytest.raises(ValidationError, match=f"processes.{name}.enabled = false"):
            LaunchProfile(**off)
    else:
        assert name not in LaunchProfile(**off).nodes_on("local")


@pytest.mark.parametrize("entry", NODES, ids=lambda e: e.name)
def test_every_registered_class_is_the_node_it_is_registered_as(entry):
    cls = entry.load()
    assert issubclass(cls, Node) and cls is not Node and cls.name == entry.name


def _python(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=REPO_ROOT, timeout=120)


def test_an_unknown_node_is_refused_naming_it_and_the_valid_ones():
    r = _python("-m", "gadp_stack.stack", "bogus")
    assert r.returncode == 2 and "invalid choice: 'bogus'" in r.stderr
    for name in NODE_NAMES:
        assert name in r.stderr.split("invalid choice")[1]


def test_the_registry_profile_and_supervisor_load_no_node_module():
    r = _python("-c", "import sys, gadp_stack.stack.supervisor; print(*sys.modules, sep=chr(10))")
    assert r.returncode == 0, r.stderr
    loaded = set(r.stdout.splitlines())
    assert not {"torch", "mujoco"} & loaded
    assert not {e.target.partition(":")[0] for e in NODES} & loaded


def test_the_stack_package_has_no_import_cycle():
    package = REPO_ROOT / "python" / "gadp_stack" / "stack"
    modules = {f"gadp_stack.stack.{f.stem}": f for f in package.glob("*.py")}
    imports = {}
    for name, file in modules.items():
        found = set()
        for n in ast.walk(ast.parse(file.read_text())):  # imports inside functions count too
            if isinstance(n, ast.ImportFrom) and n.module:
                found.update([n.module, *(f"{n.module}.{a.name}" for a in n.names)])
            elif isinstance(n, ast.Import):
                found.update(a.name for a in n.names)
        imports[name] = found & modules.keys()

    def visit(name: str, path: tuple[str, ...]) -> None:
        assert name not in path, " -> ".join((*path, name))
        for dep in imports[name]:
            visit(dep, (*path, name))

    for name in modules:
        visit(name, ())
