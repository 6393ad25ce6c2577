"""`gadp driver check`: runs a driver in its own process and drives it through every clause of
the contract (`contract.CLAUSES`) over real Zenoh, in a namespace of its own, playing the
controller's and the supervisor's side. Returns a typed report, one result per clause."""

from __future__ import annotations

import tempfile
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gadp_stack.bus import messages as msg
from gadp_stack.driver.contract import CLAUSES, Clause
from gadp_stack.driver.probe import ClauseFailed, DriverProbe, DriverProcess
from gadp_stack.driver.target import load_driver_class
from gadp_stack.stack.profile import LaunchProfileError, load_profile

RECOVER_S = 3.0  # after a clause, the arm is given this long to finish what it was running


class DriverCheckError(ValueError):
    """Input the check cannot run with (names the option and the value)."""


@dataclass(frozen=True)
class ClauseResult:
    id: str
    name: str
    passed: bool
    detail: str
    seconds: float


@dataclass(frozen=True)
class DriverReport:
    driver: str
    profile: str
    namespace: str
    run_dir: str
    clauses: list[ClauseResult]
    passed: bool  # every clause
    failed: list[str]  # the broken clauses' names, in the contract's order


def _run_clause(probe: DriverProbe, clause: Clause) -> ClauseResult:
    t0 = time.monotonic()
    try:
        passed, detail = True, clause.check(probe)
    except ClauseFailed as e:
        passed, detail = False, str(e)
    except (ValueError, KeyError, IndexError, TypeError) as e:
        # A reply or a message the check could not read: the driver's doing, reported as such.
        passed, detail = False, f"{type(e).__name__}: {e}"
    return ClauseResult(clause.id, clause.name, passed, detail, round(time.monotonic() - t0, 2))


def _wait_up(probe: DriverProbe, driver: DriverProcess) -> str:
    """Empty once the driver holds its token and publishes state, else why not."""
    up = probe.wait_for(
        lambda: driver.exit_code is not None or (probe.alive and probe.of(msg.RobotState)),
        probe.startup_timeout_s,
    )
    if driver.exit_code is not None:
        return f"the driver exited with code {driver.exit_code} before it was up:\n{driver.log_tail()}"
    if up is None:
        return f"the driver was not up (token and state) within {probe.startup_timeout_s:g} s"
    return ""


def check_driver(
    target: str,
    profile_path: Path,
    host: str = "local",
    run_dir: Path | None = None,
    on_result: Callable[[ClauseResult], None] | None = None,
) -> DriverReport:
    """Starts `target` (module:Class or file.py:Class) with the launch profile's settings and runs
    every clause against it; raises DriverCheckError for input it cannot run with."""
    try:
        load_driver_class(target)
    except ValueError as e:  # DriverTargetError names the option
        raise DriverCheckError(str(e)) from e
    namespace = f"driver-check-{uuid.uuid4().hex[:8]}"  # never a running stack's
    try:
        profile = load_profile(profile_path, namespace=namespace)
    except LaunchProfileError as e:
        raise DriverCheckError(f"--profile: {e}") from e
    if host not in profile.spec.zenoh:
        raise DriverCheckError(
            f"--host {host}: the profile has zenoh sessions for {', '.join(profile.spec.zenoh)}"
        )
    run_dir = Path(tempfile.mkdtemp(prefix="driver-check-")) if run_dir is None else run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    driver = DriverProcess(target, profile, host, run_dir)
    probe = DriverProbe(profile, host, driver)
    results: list[ClauseResult] = []
    try:
        driver.start()
        not_up = _wait_up(probe, driver)
        for clause in CLAUSES:
            if not not_up and driver.exit_code is not None:
                not_up = f"the driver exited with code {driver.exit_code}:\n{driver.log_tail()}"
            result = (
                ClauseResult(clause.id, clause.name, False, not_up, 0.0)
                if not_up
                else _run_clause(probe, clause)
            )
            results.append(result)
            if on_result is not None:
                on_result(result)
            if not not_up:
                probe.wait_for(
                    lambda: [s for s in probe.of(msg.RobotState, time.monotonic() - 0.1) if s.idle], RECOVER_S
                )
    finally:
        driver.stop()
        probe.close()
    failed = [r.name for r in results if not r.passed]
    return DriverReport(target, str(profile.source), namespace, str(run_dir), results, not failed, failed)
