"""Two hosts as network namespaces joined by veth (scripts/netns.sh): the robot host runs the sim,
perception, controller and recorder, the compute host the policy, each behind an in-process
Zenoh router with usrpwd authentication and access control (configs/profiles/multihost.yaml).
Checked: episodes run across the link, an operator with credentials hot-swaps the gripper, peers
without the right credentials cannot command the arm, cutting the link makes the controller
hold, and healing it resumes the episode. Needs root and iproute2 (scripts/setup.sh installs it)."""

from __future__ import annotations

import json
import subprocess
import time

import pytest

from gadp_stack.bus import messages as msg
from gadp_stack.experiments import two_hosts as netns_hosts
from gadp_stack.experiments.two_hosts import MULTIHOST_PROFILE, ROBOT_ENDPOINT, TwoHostsError, netns
from gadp_stack.paths import REPO_ROOT

pytestmark = [pytest.mark.root, pytest.mark.stack, pytest.mark.slow]  # network namespaces, a stack in each

CUT_S = 5.0
# The first command after all nodes are up: the compute host loads and traces the policy first.
FIRST_COMMAND_TIMEOUT_S = 60.0
# After the operator's swap, the rest of the first episode and the whole second one (each within
# the profile's 150 s episode timeout, 90 actions of 0.5 s when the policy keeps up).
ROBOT_EPISODES_TIMEOUT_S = 240.0


@pytest.fixture(scope="module")
def two_hosts(tmp_path_factory):
    with netns_hosts.two_hosts(tmp_path_factory.mktemp("multihost"), episodes=2) as hosts:
        robot, compute, prefix, namespace = hosts.robot, hosts.compute, hosts.prefix, hosts.namespace
        facts: dict = {"robot_dir": hosts.robot_dir}
        # The link is cut first, in the first episode's approach: the operator's swap below waits
        # for the release (gripper closed) or the clearance, which may take most of an episode.
        # The compute host's policy may need seconds more than the robot host to plan its first
        # chunk: cut only once the arm has run a command.
        netns_hosts.wait_for_first_command(hosts.robot_dir, FIRST_COMMAND_TIMEOUT_S)
        time.sleep(1.0)  # the episode is running
        facts["cut_ns"] = time.time_ns()
        netns("cut", prefix)
        time.sleep(CUT_S)
        facts["heal_ns"] = time.time_ns()
        netns("heal", prefix)
        time.sleep(3.0)  # the episode resumes
        intruder = hosts.run_in_compute_host(
            [str(REPO_ROOT / "tests" / "netns_intruder.py"), ROBOT_ENDPOINT, namespace, "policy-secret"], 60
        )
        assert intruder.returncode == 0, intruder.stderr
        facts["intruder"] = json.loads(intruder.stdout.strip().splitlines()[-1])
        operator = ["--profile", str(MULTIHOST_PROFILE), "--host", "operator", "--namespace", namespace]
        facts["operator"] = hosts.run_in_compute_host(
            ["-m", "gadp_stack.cli", "gripper", "set", "G3", *operator], 60
        )
        facts["operator_obstacle"] = hosts.run_in_compute_host(
            [
                "-m",
                "gadp_stack.cli",
                "obstacles",
                "add",
                "post",
                "--min",
                "0.7,0.3,0",
                "--max",
                "0.72,0.32,0.1",
            ]
            + operator,
            60,
        )
        try:
            robot.proc.wait(ROBOT_EPISODES_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise TwoHostsError(
                f"the robot host's episodes outlasted {ROBOT_EPISODES_TIMEOUT_S} s after the swap:\n"
                + robot.output()[-4000:]
                + "\ncompute host:\n"
                + compute.output()[-2000:]
            ) from None
        facts["robot_output"] = robot.output()
        yield facts


def test_episode_runs_across_hosts(two_hosts):
    outcomes = json.loads((two_hosts["robot_dir"] / "outcomes.json").read_text())["outcomes"]
    assert len(outcomes) == 2, two_hosts["robot_output"]
    reasons = [o["reason"] for o in outcomes]
    assert set(reasons) <= {"success", "max_actions", "reflex"}, two_hosts["robot_output"]
    chunks = [
        m for _, m in netns_hosts.bus_messages(two_hosts["robot_dir"]) if isinstance(m, msg.ActionChunk)
    ]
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
    intruding = [
        m for _, m in netns_hosts.bus_messages(two_hosts["robot_dir"]) if m.header.node == "intruder"
    ]
    assert not intruding, "a command from a peer without command rights reached the robot host"


def test_cut_link_holds_and_healing_resumes(two_hosts):
    cut, heal = two_hosts["cut_ns"], two_hosts["heal_ns"]
    events = list(netns_hosts.bus_messages(two_hosts["robot_dir"]))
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
