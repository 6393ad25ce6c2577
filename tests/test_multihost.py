"""Two hosts as network namespaces joined by veth (scripts/netns.sh): the robot host runs the sim,
perception, controller and recorder, the compute host the policy, each behind an in-process
Zenoh router with usrpwd authentication and access control (configs/profiles/multihost.yaml).
Checked: episodes run across the link, an operator with credentials hot-swaps the gripper, peers
without the right credentials cannot command the arm, cutting the link makes the controller
hold, and healing it resumes the episode. Needs root and iproute2 (scripts/setup.sh installs it)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid

import pytest

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import read_records
from gadp_stack.paths import REPO_ROOT

pytestmark = [pytest.mark.root, pytest.mark.stack, pytest.mark.slow]  # network namespaces, a stack in each

PROFILE = REPO_ROOT / "configs" / "profiles" / "multihost.yaml"
NETNS = ["bash", str(REPO_ROOT / "scripts" / "netns.sh")]
ROBOT_ENDPOINT = "tcp/10.77.0.2:7447"  # the robot host's address in the profile and netns.sh
CUT_S = 5.0
# The first command after all nodes are up: the compute host loads and traces the policy first.
FIRST_COMMAND_TIMEOUT_S = 60.0
# After the operator's swap, the rest of the first episode and the whole second one (each within
# the profile's 150 s episode timeout, 90 actions of 0.5 s when the policy keeps up).
ROBOT_EPISODES_TIMEOUT_S = 240.0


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

    def wait_line(self, text: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(text in line for line in self.lines):
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise AssertionError(f"no '{text}' within {timeout_s} s:\n{''.join(self.lines)}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def two_hosts(tmp_path_factory):
    assert os.geteuid() == 0 and shutil.which("ip"), "the multi-host test needs root and iproute2 (ip netns)"
    prefix = "g" + uuid.uuid4().hex[:6]
    subprocess.run([*NETNS, "up", prefix], check=True)
    tmp = tmp_path_factory.mktemp("multihost")
    users = tmp / "users.txt"
    users.write_text("robot:robot-secret\npolicy:policy-secret\noperator:operator-secret\n")
    env = {
        **os.environ,
        "GADP_ZENOH_USERS": str(users),
        "GADP_ROBOT_PASSWORD": "robot-secret",
        "GADP_POLICY_PASSWORD": "policy-secret",
        "GADP_OPERATOR_PASSWORD": "operator-secret",
    }
    namespace = "mh-" + uuid.uuid4().hex[:6]
    robot_dir = tmp / "robot"
    hosts = []
    facts: dict = {"robot_dir": robot_dir}
    try:
        robot = Host(
            prefix + "b",
            [
                "run",
                str(PROFILE),
                "--host",
                "robot",
                "--episodes",
                "2",
                "--namespace",
                namespace,
                "--run-dir",
                str(robot_dir),
            ],
            env,
        )
        compute = Host(
            prefix + "a",
            [
                "run",
                str(PROFILE),
                "--host",
                "compute",
                "--namespace",
                namespace,
                "--run-dir",
                str(tmp / "compute"),
            ],  # no --duration: the compute host plans until the robot host's episodes end (stop())
            env,
        )
        hosts = [robot, compute]
        robot.wait_line("all nodes up", 90)
        # The link is cut first, in the first episode's approach: the operator's swap below waits
        # for the release (gripper closed) or the clearance, which may take most of an episode.
        # The compute host's policy may need seconds more than the robot host to plan its first
        # chunk: cut only once the arm has run a command.
        _wait_for_first_command(robot_dir, FIRST_COMMAND_TIMEOUT_S)
        time.sleep(1.0)  # the episode is running
        facts["cut_ns"] = time.time_ns()
        subprocess.run([*NETNS, "cut", prefix], check=True)
        time.sleep(CUT_S)
        facts["heal_ns"] = time.time_ns()
        subprocess.run([*NETNS, "heal", prefix], check=True)
        time.sleep(3.0)  # the episode resumes
        intruder = subprocess.run(
            [
                "ip",
                "netns",
                "exec",
                prefix + "a",
                sys.executable,
                str(REPO_ROOT / "tests" / "netns_intruder.py"),
                ROBOT_ENDPOINT,
                namespace,
                "policy-secret",
            ],
            capture_output=True,
            text=True,
            timeout=60,
            env=env,
            cwd=REPO_ROOT,
        )
        assert intruder.returncode == 0, intruder.stderr
        facts["intruder"] = json.loads(intruder.stdout.strip().splitlines()[-1])
        facts["operator"] = subprocess.run(
            [
                "ip",
                "netns",
                "exec",
                prefix + "a",
                sys.executable,
                "-m",
                "gadp_stack.cli",
                "gripper",
                "set",
                "G3",
                "--profile",
                str(PROFILE),
                "--host",
                "operator",
                "--namespace",
                namespace,
            ],
            capture_output=True,
            text=True,
            timeout=60,
            env=env,
            cwd=REPO_ROOT,
        )
        facts["operator_obstacle"] = subprocess.run(
            [
                "ip",
                "netns",
                "exec",
                prefix + "a",
                sys.executable,
                "-m",
                "gadp_stack.cli",
                "obstacles",
                "add",
                "post",
                "--min",
                "0.7,0.3,0",
                "--max",
                "0.72,0.32,0.1",
                "--profile",
                str(PROFILE),
                "--host",
                "operator",
                "--namespace",
                namespace,
            ],
            capture_output=True,
            text=True,
            timeout=60,
            env=env,
            cwd=REPO_ROOT,
        )
        try:
            robot.proc.wait(ROBOT_EPISODES_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise AssertionError(
                f"the robot host's episodes outlasted {ROBOT_EPISODES_TIMEOUT_S} s after the swap:\n"
                + "".join(robot.lines)[-4000:]
                + "\ncompute host:\n"
                + "".join(compute.lines)[-2000:]
            ) from None
        facts["robot_output"] = "".join(robot.lines)
        yield facts
    finally:
        for h in hosts:
            h.stop()
        subprocess.run([*NETNS, "down", prefix], check=False)


def _wait_for_first_command(run_dir, timeout_s: float) -> None:
    """Until the robot host's bus log (flushed every 0.5 s) holds an executed command."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        log = run_dir / "bus.log"
        if log.exists() and any(isinstance(m, msg.Command) and m.kind == "execute" for _, m in _bus(run_dir)):
            return
        time.sleep(0.5)
    raise AssertionError(f"no command ran on the robot host within {timeout_s} s of all nodes up")


def _bus(run_dir):
    for stamp, _key, payload in read_records(run_dir / "bus.log"):
        try:
            yield stamp, msg.decode(payload)
        except msg.SchemaError:
            continue


def test_episode_runs_across_hosts(two_hosts):
    outcomes = json.loads((two_hosts["robot_dir"] / "outcomes.json").read_text())["outcomes"]
    assert len(outcomes) == 2, two_hosts["robot_output"]
    reasons = [o["reason"] for o in outcomes]
    assert set(reasons) <= {"success", "max_actions", "reflex"}, two_hosts["robot_output"]
    chunks = [m for _, m in _bus(two_hosts["robot_dir"]) if isinstance(m, msg.ActionChunk)]
    assert len(chunks) > 5 and {c.header.node for c in chunks} == {"policy"}


def test_operator_with_credentials_swaps_the_gripper(two_hosts):
    op = two_hosts["operator"]
    assert op.returncode == 0, op.stderr + op.stdout
    assert "mounted G3" in op.stdout


def test_operator_with_credentials_sets_an_obstacle(two_hosts):
    op = two_hosts["operator_obstacle"]
    assert op.returncode == 0, op.stderr + op.stdout
    assert op.stdout.strip() == "obstacles held (revision 1): post"


def test_peers_without_the_right_credentials_cannot_command_the_arm(two_hosts):
    i = two_hosts["intruder"]
    assert i["no_credentials"]["peers"] == 0 and i["wrong_password"]["peers"] == 0
    assert i["policy"]["peers"] == 1, "the policy's credentials should open a session"
    for who in ("no_credentials", "wrong_password", "policy"):
        assert i[who]["gripper_set_replies"] == 0 and i[who]["sim_replies"] == 0, who
        assert i[who]["obstacles_set_replies"] == 0, who
    intruding = [m for _, m in _bus(two_hosts["robot_dir"]) if m.header.node == "intruder"]
    assert not intruding, "a command from a peer without command rights reached the robot host"


def test_cut_link_holds_and_healing_resumes(two_hosts):
    cut, heal = two_hosts["cut_ns"], two_hosts["heal_ns"]
    events = list(_bus(two_hosts["robot_dir"]))
    # The queue may hold the rest of a chunk (3 actions of 0.5 s) when the link goes.
    settle = cut + int(2.0e9)
    during = [
        m for t, m in events if settle < t < heal and isinstance(m, msg.Command) and m.kind == "execute"
    ]
    assert not during, f"commands ran while the policy was unreachable: {[c.cmd_seq for c in during]}"
    states = {m.state for t, m in events if settle < t < heal and isinstance(m, msg.ControllerStatus)}
    assert states and states <= {"holding", "stopped"}
    after = [t for t, m in events if t > heal and isinstance(m, msg.Command) and m.kind == "execute"]
    assert after, "the episode did not resume after the link healed"
    print(f"first command {(after[0] - heal) / 1e9:.2f} s after the link healed")
