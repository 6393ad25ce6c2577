"""The stack's extended mapping (`mapping.extended` in a launch profile): the perception and policy
nodes, on real Zenoh, give the policy what `gadp eval --extended-mapping` gives it (`PolicyRunner`):
G* of the wrist view re-projected for the gripper the controller announced, and a closed jaw's
width unscaled. A frame of a gripper not announced yet is skipped, never mapped as another's, and
so is a frame whose point cloud is not the kind the checkpoint was trained on."""

import time

import msgspec
import numpy as np
import pytest
import yaml

from gadp_stack.bus import messages as msg
from gadp_stack.bus.session import open_session
from gadp_stack.core import PROPRIO_WIDTH_COLUMN, GripperMapping, GripperProfile
from gadp_stack.paths import REPO_ROOT
from gadp_stack.policy.runner import PolicyRunner
from gadp_stack.seeds import EVALUATION_SEEDS
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.stack.perception_node import PerceptionNode
from gadp_stack.stack.policy_node import PolicyNode
from gadp_stack.stack.profile import load_profile
from stack_harness import new_namespace

pytestmark = [pytest.mark.stack, pytest.mark.slow]  # nodes on real Zenoh, emulator episodes

LONG_NARROW = REPO_ROOT / "tests" / "fixtures" / "grippers" / "extra-long-narrow.yaml"
MOUNT_WAIT_S = 10.0


@pytest.fixture
def extended_profile(tmp_path):
    raw = {
        "name": "extended",
        "namespace": new_namespace("extended"),
        "gripper": str(LONG_NARROW),
        "checkpoint": str(REPO_ROOT / "models" / "policy" / "cpu.safetensors"),
        "ggcnn": str(REPO_ROOT / "models" / "ggcnn" / "ggcnn.safetensors"),
        "mapping": {"extended": True},
    }
    path = tmp_path / "extended.yaml"
    path.write_text(yaml.safe_dump(raw))
    return load_profile(path)


def test_the_nodes_map_the_announced_grippers_view_and_closed_width_as_gadp_eval_does(
    extended_profile, tmp_path
):
    profile = GripperProfile.load(LONG_NARROW)
    sim = PandaSim(profile, SimConfig(scene=SceneConfig(randomize_object=True), self_filter=True))
    perception = PerceptionNode(extended_profile, "local", tmp_path)
    policy = PolicyNode(extended_profile, "local", tmp_path)
    announcer = open_session(extended_profile.spec.zenoh["local"])
    try:
        obs = sim.reset(EVALUATION_SEEDS.start)
        block, _ = sim.object_pose()
        for _ in range(6):  # over the block, where the wrist camera sees it whole and G* is not blank
            action = np.zeros(8)
            action[:3] = np.clip(np.array([block[0], block[1], 0.15]) - obs.tcp, -0.04, 0.04)
            action[6] = 1.0
            obs = sim.step(action)
        assert policy.policy.cfg.self_filter  # the shipped checkpoint reads the self-filtered cloud
        raw = msg.Frame(
            header=msg.header("sim", 1, profile.id, 0),
            event="action_end",
            sim_time_s=obs.time_s,
            camera_time_s=obs.camera_time_s,
            proprio=msg.Array.of(obs.proprio),
            planning_origin=msg.Array.of(sim.planning_origin()),
            point_cloud=msg.Array.of(obs.point_cloud.astype(np.float32)),
            wrist_depth=msg.Array.of(obs.wrist_depth.astype(np.float32)),
            idle=True,
            last_command_seq=0,
            gripper_closed=True,
        )
        assert perception.process(raw) is None  # a raw cloud, never fed to it as a filtered one
        assert perception.counter_totals()["refused:point_cloud_filter"] == 1
        frame = msgspec.structs.replace(
            raw,
            point_cloud=msg.Array.of(obs.point_cloud_self_filtered.astype(np.float32)),
            point_cloud_self_filtered=True,
        )
        assert perception.process(frame) is None  # no mount announced: nothing to map it by
        assert perception.counter_totals()["frames_before_mount"] == 1
        mounted = msg.GripperMounted(
            header=msg.header("controller", 1, profile.id, 0),
            name=profile.name,
            profile_yaml=LONG_NARROW.read_text(),
            source=str(LONG_NARROW),
        )
        deadline = time.monotonic() + MOUNT_WAIT_S
        while profile.id not in perception.mappings and time.monotonic() < deadline:
            announcer.put(perception.keys.gripper_mounted, msg.encode(mounted))
            time.sleep(0.1)
        observation = perception.process(frame)
        assert observation is not None and observation.gripper_closed

        runner = PolicyRunner(policy.policy, perception.pipeline, extended_mapping=True)
        mapping = GripperMapping(runner.base, profile)
        points, state, maps = runner._encode(obs, mapping, closed=True)
        assert np.array_equal(observation.grasp_map.numpy(), maps)
        assert np.array_equal(observation.points.numpy(), points)  # the self-filtered cloud's
        unshifted = perception.pipeline.maps(obs.wrist_depth[None], None)[0]
        assert maps.any() and not np.array_equal(maps, unshifted)  # the mapping moved G* here
        policy.mapping = mapping  # as `_sampler_for` sets it for the mounted gripper
        _, node_state, _ = policy._encode(observation)
        np.testing.assert_array_equal(node_state, state)
        assert node_state[PROPRIO_WIDTH_COLUMN] == pytest.approx(obs.proprio[PROPRIO_WIDTH_COLUMN])
    finally:
        announcer.close()
        perception.close()
        policy.close()
        sim.close()
