"""The two-host stack on one machine: the robot host and the compute host of
configs/profiles/multihost.yaml as two network namespaces joined by a veth pair (scripts/netns.sh),
each running `gadp run --host H`; the link between them cut, healed or impaired with `tc netem`.
Shared by tests/test_multihost.py and `gadp bench network`. Needs root and iproute2."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import read_records
from gadp_stack.paths import REPO_ROOT
from gadp_stack.stack.recorder_node import BUS_LOG_NAME

MULTIHOST_PROFILE = REPO_ROOT / "configs" / "profiles" / "multihost.yaml"
NETNS_SCRIPT = REPO_ROOT / "scripts" / "netns.sh"
ROBOT_ENDPOINT = "tcp/10.77.0.2:7447"  # the robot host's address in the profile and netns.sh
PASSWORDS = {"robot": "robot-secret", "policy": "policy-secret", "operator": "operator-secret"}
NODES_UP_TIMEOUT_S = 90.0


class TwoHostsError(RuntimeError):
    """The two hosts could not be set up or did not do what was waited for."""


class TwoHostsUnavailable(TwoHostsError):
    """This machine cannot run the two hosts as asked: not root, no iproute2, or no netem."""


class NetemUnavailable(TwoHostsUnavailable):
    """`tc` refused the netem qdisc (a kernel without sch_netem); the message holds tc's own words."""


def netns(command: str, prefix: str, *args: str) -> None:
    """`bash scripts/netns.sh COMMAND PREFIX ARGS...` (up, down, cut, heal, netem, clear)."""
    subprocess.run(["bash", str(NETNS_SCRIPT), command, prefix, *args], check=True)


def apply_netem(prefix: str, netem_args: tuple[str, ...]) -> None:
    """`tc qdisc replace ... root netem ARGS` on both ends of the link; NetemUnavailable with tc's
    error when the kernel has no netem."""
    r = subprocess.run(
        ["bash", str(NETNS_SCRIPT), "netem", prefix, *netem_args], capture_output=True, text=True
    )
    if r.returncode != 0:
        why = r.stderr.strip()
        if "qdisc kind is unknown" in why:
            why += " (this kernel has no sch_netem: CONFIG_NET_SCH_NETEM)"
        raise NetemUnavailable(f"`netem {' '.join(netem_args)}` on the link: tc answered: {why}")


class Host:
    """One `gadp run --host H` inside a namespace, its output collected by a thread."""

    def __init__(self, ns: str, args: list[str], env: dict) -> None:
        self.lines: list[str] = []
        self.proc = subprocess.Popen(
            ["ip", "netns", "exec", ns, sys.executable, "-m", "gadp_stack.cli", *args],
            cwd=REPO_ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        threading.Thread(target=lambda: self.lines.extend(self.proc.stdout), daemon=True).start()

    def output(self) -> str:
        return "".join(self.lines)

    def has_line(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def wait_line(self, text: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.has_line(text):
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise TwoHostsError(f"no '{text}' within {timeout_s} s:\n{self.output()}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)


@dataclass
class TwoHosts:
    """The running pair: `prefix` names the namespaces (`prefix`a compute, `prefix`b robot)."""

    prefix: str
    namespace: str  # the stack's key namespace
    env: dict
    robot_dir: Path
    compute_dir: Path
    robot: Host
    compute: Host

    def run_in_compute_host(self, args: list[str], timeout_s: float) -> subprocess.CompletedProcess:
        """A process on the compute host's side of the link (the operator, an intruder)."""
        return subprocess.run(
            ["ip", "netns", "exec", self.prefix + "a", sys.executable, *args],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            env=self.env,
            cwd=REPO_ROOT,
        )


@contextmanager
def two_hosts(
    workdir: Path, episodes: int, profile: Path = MULTIHOST_PROFILE, netem: tuple[str, ...] = ()
) -> Iterator[TwoHosts]:
    """Both hosts up (the robot host's "all nodes up" seen), the robot host running `episodes`
    episodes, the link impaired by `netem` (tc netem's arguments; none: a clean link) from before
    the hosts start; on exit both are stopped and the namespaces removed."""
    if os.geteuid() != 0 or not shutil.which("ip"):
        raise TwoHostsUnavailable("the two-host stack needs root and iproute2 (ip netns)")
    prefix = "g" + uuid.uuid4().hex[:6]
    netns("up", prefix)
    users = workdir / "users.txt"
    users.write_text("".join(f"{user}:{password}\n" for user, password in PASSWORDS.items()))
    env = {
        **os.environ,
        "GADP_ZENOH_USERS": str(users),
        **{f"GADP_{user.upper()}_PASSWORD": password for user, password in PASSWORDS.items()},
    }
    namespace = "mh-" + uuid.uuid4().hex[:6]
    robot_dir, compute_dir = workdir / "robot", workdir / "compute"
    common = ["run", str(profile), "--namespace", namespace]
    hosts: list[Host] = []
    try:
        if netem:
            apply_netem(prefix, netem)
        robot = Host(
            prefix + "b",
            [*common, "--host", "robot", "--episodes", str(episodes), "--run-dir", str(robot_dir)],
            env,
        )
        hosts.append(robot)
        # No --duration: the compute host plans until the robot host's episodes end (stop()).
        compute = Host(prefix + "a", [*common, "--host", "compute", "--run-dir", str(compute_dir)], env)
        hosts.append(compute)
        robot.wait_line("all nodes up", NODES_UP_TIMEOUT_S)
        yield TwoHosts(prefix, namespace, env, robot_dir, compute_dir, robot, compute)
    finally:
        for h in hosts:
            h.stop()
        netns("down", prefix)


def bus_messages(run_dir: Path) -> Iterator[tuple[int, msg.Message]]:
    """(receive stamp ns, message) of a host's bus log, in the order the recorder wrote them
    (the rotated-out `bus.log.1` first, where there is one); records of another schema skipped."""
    for log in (run_dir / f"{BUS_LOG_NAME}.1", run_dir / BUS_LOG_NAME):
        if not log.exists():
            continue
        for stamp, _key, payload in read_records(log):
            try:
                yield stamp, msg.decode(payload)
            except msg.SchemaError:
                continue


def wait_for_first_command(run_dir: Path, timeout_s: float) -> None:
    """Until the host's bus log (flushed every 0.5 s) holds an executed command."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if (run_dir / BUS_LOG_NAME).exists() and any(
            isinstance(m, msg.Command) and m.kind == "execute" for _, m in bus_messages(run_dir)
        ):
            return
        time.sleep(0.5)
    raise TwoHostsError(f"no command ran on the robot host within {timeout_s} s of all nodes up")
