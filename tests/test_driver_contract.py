"""The driver contract (docs/driver.md, `gadp driver check`): the emulator's node passes every
clause over real Zenoh; the broken fixture (tests/fixtures/drivers/broken_driver.py) fails exactly
the clauses it breaks, each named, and passes the others; bad input exits 2, naming the option."""

from __future__ import annotations

import json

import pytest

from conftest import run_gadp
from gadp_stack.cli import main
from gadp_stack.driver.check import check_driver
from gadp_stack.driver.contract import CLAUSES
from gadp_stack.paths import REPO_ROOT
from stack_harness import SIM_PROFILE

FIXTURE = "tests/fixtures/drivers/broken_driver.py"
CHECK_TIMEOUT_S = 240  # about 50 s of clauses and two driver start-ups, on a loaded machine


def test_the_clauses_are_numbered_in_order_and_named_once():
    assert [c.id for c in CLAUSES] == [f"D{i:02d}" for i in range(1, len(CLAUSES) + 1)]
    assert len({c.name for c in CLAUSES}) == len(CLAUSES)


def test_the_doc_states_every_clause_with_its_check():
    doc = (REPO_ROOT / "docs" / "driver.md").read_text()
    for c in CLAUSES:
        assert f"**{c.id} `{c.name}`**" in doc, c.id
        assert f"`{c.check.__name__}`" in doc, c.check.__name__


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--driver", "no_such_module:Driver"], "--driver no_such_module:Driver: cannot import"),
        (["--driver", "gadp_stack.stack.sim_node"], "expected module:Class"),
        (["--driver", "no/such/driver.py:Driver"], "--driver no/such/driver.py:Driver: no such file"),
        (["--driver", "gadp_stack.stack.controller_node:ControllerNode"], "its node name is 'controller'"),
        (["--driver", "gadp_stack.stack.node:Inbox"], "Inbox is not a subclass of"),
        (["--profile", "no/such/profile.yaml"], "--profile: no/such/profile.yaml: <file>: cannot read"),
        (["--host", "mars"], "--host mars: the profile has zenoh sessions for local"),
    ],
)
def test_bad_input_exits_2_naming_the_option(args, named, capsys):
    assert main(["driver", "check", *args]) == 2
    assert named in capsys.readouterr().err


def _report(*args: str) -> tuple[int, dict]:
    done = run_gadp("driver", "check", "--json", *args, timeout_s=CHECK_TIMEOUT_S)
    assert done.stdout, done.stderr
    return done.returncode, json.loads(done.stdout)


@pytest.mark.slow
@pytest.mark.stack
def test_the_emulator_node_passes_every_clause(tmp_path):
    code, report = _report("--run-dir", str(tmp_path))
    failed = {c["name"]: c["detail"] for c in report["clauses"] if not c["passed"]}
    assert failed == {}, (tmp_path / "driver.log").read_text()[-3000:]
    assert code == 0 and report["passed"]
    assert [c["id"] for c in report["clauses"]] == [c.id for c in CLAUSES]


@pytest.mark.slow
@pytest.mark.stack
def test_the_broken_driver_fails_exactly_the_clauses_it_breaks(tmp_path):
    from fixtures.drivers.broken_driver import BROKEN_CLAUSES

    code, report = _report("--driver", f"{FIXTURE}:BrokenDriver", "--run-dir", str(tmp_path))
    assert code == 1
    assert report["failed"] == list(BROKEN_CLAUSES), report["clauses"]
    details = {c["name"]: c["detail"] for c in report["clauses"]}
    assert "states while idle" in details["state-rate"]
    assert "a command for another episode: the arm ran it" in details["foreign"]
    assert "unexecuted_commands []" in details["episode-end"]


@pytest.mark.slow
@pytest.mark.stack
def test_a_driver_that_never_comes_up_fails_every_clause_saying_why(tmp_path):
    report = check_driver(f"{FIXTURE}:DriverThatNeverComesUp", SIM_PROFILE, run_dir=tmp_path)
    assert not report.passed and report.failed == [c.name for c in CLAUSES]
    for result in report.clauses:
        assert "the driver exited with code 1 before it was up" in result.detail
        assert "ConnectionError: the arm at 192.0.2.1 does not answer" in result.detail
