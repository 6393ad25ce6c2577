"""The shipped checkpoint does the task: closed loop in the emulator, randomised object poses from
evaluation seeds (never trained on), two grippers. Short, but it fails if the policy stops working:
the two episodes are ones the shipped policy succeeds on in `gadp eval --randomize` (README); its
success rate over many episodes is the evaluation's figure, not this test's."""

import copy
import dataclasses

import numpy as np
import pytest

from gadp_stack.core import (
    PROPRIO_WIDTH_COLUMN,
    PROPRIO_YAW_COLUMN,
    GripperMapping,
    GripperProfile,
)
from gadp_stack.experiments.evaluate import trained_seeds
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.paths import GGCNN_WEIGHTS, REPO_ROOT, gripper_profile_path
from gadp_stack.policy.checkpoint import load_policy
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.policy.runner import PolicyRunner
from gadp_stack.policy.wrist_view import shifted_depth
from gadp_stack.seeds import EVALUATION_SEEDS
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig

pytestmark = pytest.mark.slow  # closed-loop emulator episodes

CHECKPOINT = REPO_ROOT / "models" / "policy" / "cpu.safetensors"


@pytest.fixture
def one_torch_thread():
    """As in `gadp eval`'s workers: the episode is then the one the evaluation logged."""
    from gadp_stack.torch_runtime import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("gripper, seed", [("G0", EVALUATION_SEEDS.start), ("G1", EVALUATION_SEEDS.start)])
def test_the_shipped_policy_picks_and_places_a_randomly_placed_block(gripper, seed, one_torch_thread):
    assert seed not in trained_seeds(CHECKPOINT)
    policy = load_policy(CHECKPOINT)
    runner = PolicyRunner(policy, ObservationPipeline(policy.cfg, GraspPredictor(GGCNN_WEIGHTS)))
    sim = PandaSim(
        GripperProfile.load(gripper_profile_path(gripper)),
        SimConfig(
            self_filter=policy.cfg.self_filter, wrist_rgb=False, scene=SceneConfig(randomize_object=True)
        ),
    )
    try:
        outcome = runner.rollout(sim, seed)
    finally:
        sim.close()
    assert outcome["success"], outcome
    assert (
        outcome["collisions"] == 0 and outcome["min_clearance_m"] >= policy.cfg.projection.eps_safe_m - 0.001
    )
    # The safety trace: one row per action, never below the per-physics-step minimum.
    trace = outcome["trace"]
    assert len(trace["t_s"]) == len(trace["tcp_z_m"]) == len(trace["clearance_m"]) == outcome["actions"]
    assert min(trace["clearance_m"]) >= round(outcome["min_clearance_m"], 4) - 1e-4
    assert all(b > a for a, b in zip(trace["t_s"][:-1], trace["t_s"][1:], strict=True))


def test_a_checkpoint_of_the_self_filtered_cloud_refuses_an_emulator_without_it():
    policy = load_policy(CHECKPOINT)
    assert policy.cfg.self_filter  # the shipped checkpoint was trained on the self-filtered cloud
    runner = PolicyRunner(policy, ObservationPipeline(policy.cfg, GraspPredictor(GGCNN_WEIGHTS)))
    sim = PandaSim(GripperProfile.load(gripper_profile_path("G0")), SimConfig(wrist_rgb=False))
    try:
        with pytest.raises(ValueError, match="self-filtered point cloud"):
            runner.rollout(sim, EVALUATION_SEEDS.start, max_actions=1)
    finally:
        sim.close()


def test_grippers_share_one_trace_and_plan_as_with_their_own(one_torch_thread):
    """A runner traces its networks for the first gripper it mounts and shares them with the next:
    the second gripper's episode is the one a runner traced for it alone gives."""
    policy = load_policy(CHECKPOINT)

    def runner() -> PolicyRunner:
        return PolicyRunner(policy, ObservationPipeline(policy.cfg, GraspPredictor(GGCNN_WEIGHTS)))

    def episode(runner: PolicyRunner, gripper: str) -> dict:
        sim = PandaSim(
            GripperProfile.load(gripper_profile_path(gripper)),
            SimConfig(
                self_filter=policy.cfg.self_filter, wrist_rgb=False, scene=SceneConfig(randomize_object=True)
            ),
        )
        try:
            outcome = runner.rollout(sim, EVALUATION_SEEDS.start, max_actions=6)
        finally:
            sim.close()
        return {k: v for k, v in outcome.items() if k != "mean_projection_ms"}

    shared = runner()
    episode(shared, "G0")
    after_g0 = episode(shared, "G1")
    g0, g1 = (shared._samplers[GripperProfile.load(gripper_profile_path(g)).id] for g in ("G0", "G1"))
    assert g1._traced is g0._traced is not None
    assert after_g0 == episode(runner(), "G1")


def test_the_extended_mapping_reads_the_closed_jaw_unscaled_and_the_view_from_g0s_camera():
    """With a 6 cm jaw (alpha = 4/3): open, the policy reads the paper's mapped width either way;
    closed, the extended mapping reads the jaw's own width (the object's, as G0 would measure it).
    Its wrist input is G* of the view re-projected to where G0's camera would sit."""
    policy = load_policy(CHECKPOINT)
    pipeline = ObservationPipeline(policy.cfg, GraspPredictor(GGCNN_WEIGHTS))
    paper, extended = PolicyRunner(policy, pipeline), PolicyRunner(policy, pipeline, extended_mapping=True)
    profile = GripperProfile.load(REPO_ROOT / "tests" / "fixtures" / "grippers" / "extra-long-narrow.yaml")
    sim = PandaSim(profile, SimConfig(self_filter=True, scene=SceneConfig(randomize_object=True)))
    try:
        obs = sim.reset(EVALUATION_SEEDS.start)
        mapping = GripperMapping(paper.base, profile)
        w = PROPRIO_WIDTH_COLUMN
        width = obs.proprio[w]
        assert mapping.width_scale == pytest.approx(0.08 / 0.06)
        shifted = shifted_depth(obs.wrist_depth, -mapping.height_offset_m)
        assert not np.array_equal(shifted, obs.wrist_depth)  # the view does move
        for closed in (False, True):
            _, state_paper, maps_paper = paper._encode(obs, mapping, closed)
            _, state_ext, maps_ext = extended._encode(obs, mapping, closed)
            assert state_paper[w] == pytest.approx(mapping.width_scale * width, rel=1e-6)
            assert state_ext[w] == pytest.approx(width if closed else mapping.width_scale * width, rel=1e-6)
            assert (state_ext[:w] == state_paper[:w]).all()
            assert (maps_ext == pipeline.maps(shifted[None], None, None)[0]).all()
        unmapped = copy.copy(policy)
        unmapped.cfg = dataclasses.replace(policy.cfg, use_mapping=False)
        with pytest.raises(ValueError, match="mapping on"):
            PolicyRunner(unmapped, pipeline, extended_mapping=True)
    finally:
        sim.close()


def test_the_jaw_alignment_turns_the_tool_to_the_blocks_yaw_and_the_policy_sees_it_unturned(one_torch_thread):
    """A 6 cm jaw on a block turned more than 0.15 rad: before the jaw closes, the tool turns to
    the block's yaw (within the wrist camera's 2-3 mm pixels' worth); the policy's proprio yaw
    stays the home yaw throughout, and its own rotation outputs are not executed."""
    policy = load_policy(CHECKPOINT)
    pipeline = ObservationPipeline(policy.cfg, GraspPredictor(GGCNN_WEIGHTS))
    runner = PolicyRunner(policy, pipeline, extended_mapping=True, align_jaw=True)
    profile = GripperProfile.load(REPO_ROOT / "tests" / "fixtures" / "grippers" / "extra-long-narrow.yaml")
    held = PandaSim(profile, SimConfig(self_filter=True, scene=SceneConfig(randomize_object=True)))
    with pytest.raises(ValueError, match="tool_yaw"):
        runner.rollout(held, EVALUATION_SEEDS.start, max_actions=1)
    held.close()
    sim = PandaSim(
        profile, SimConfig(tool_yaw=True, self_filter=True, scene=SceneConfig(randomize_object=True))
    )
    try:

        def block_yaw(seed: int) -> float:
            sim.reset(seed)
            return sim.stats.object_pose[2]

        seed = next(s for s in EVALUATION_SEEDS if abs(block_yaw(s)) > 0.15)
        turned = block_yaw(seed)
        home_yaw = sim.reset(seed).proprio[PROPRIO_YAW_COLUMN]
        seen, encode = [], runner._encode
        runner._encode = lambda *a: seen.append(encode(*a)) or seen[-1]
        executed, step = [], sim.step
        sim.step = lambda action, **kw: executed.append(action) or step(action, **kw)
        runner.rollout(sim, seed, max_actions=15)
        assert sim.tool_yaw == pytest.approx(turned, abs=0.06)
        assert all(state[PROPRIO_YAW_COLUMN] == pytest.approx(home_yaw, abs=0.01) for _, state, _ in seen)
        assert all(a[3] == 0.0 and a[4] == 0.0 for a in executed)  # roll and pitch: none of the policy's
        # The turn is the alignment's, as the arm bounds each action's.
        yaw_step = sim.config.scene.spec.arm.limits.yaw_step_rad
        bounded = [np.clip(a[5], -yaw_step, yaw_step) for a in executed]
        assert sum(bounded) == pytest.approx(sim.tool_yaw)
    finally:
        sim.close()
    no_gstar = copy.copy(policy)
    no_gstar.cfg = dataclasses.replace(policy.cfg, wrist_input="rgb")
    with pytest.raises(ValueError, match="G\\*"):
        PolicyRunner(no_gstar, pipeline, align_jaw=True)
