"""What an episode's outcome claims: the paper's success (picked, carried, released, at rest in the
bin), drops in transit, contacts and clearance watched at every physics step above whatever
surface lies below the fingers, randomised demonstration starts, and the self-filtered cloud."""

import json

import numpy as np
import pytest

from gadp_stack.bus import messages as msg
from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.expert import ScriptedExpert, run_episode
from gadp_stack.sim.motion import START_OFFSET_MAX_M, START_OFFSET_MIN_M
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.sim.task import PLACE_REST_S

pytestmark = pytest.mark.slow  # emulator episodes


@pytest.fixture(scope="module")
def sim():
    return PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False))


def test_a_placed_object_succeeds_only_after_resting_in_the_bin(sim):
    obs = sim.reset(seed=1)
    expert = ScriptedExpert(sim, np.random.default_rng(1))
    rest_when_released = None
    while (action := expert.act(obs)) is not None:
        obs = sim.step(action)
        if sim.stats.released and rest_when_released is None:
            rest_when_released = sim.stats.rest_in_bin_s
            assert not sim.success(), "success before the object came to rest"
    out = sim.outcome()
    assert (
        out["success"]
        and out["cause"] == "success"
        and out["lifted"]
        and out["released"]
        and not out["dropped"]
    )
    assert sim.stats.rest_in_bin_s >= PLACE_REST_S and rest_when_released < PLACE_REST_S


def test_opening_in_transit_away_from_the_bin_is_a_drop(sim):
    """The gripper opens while carrying, above the table: the object falls, the episode fails."""
    obs = sim.reset(seed=2)
    expert = ScriptedExpert(sim, np.random.default_rng(2))
    dropped_in_transit = False
    while (action := expert.act(obs)) is not None:
        if expert.phase == 4 and sim.stats.lifted and not dropped_in_transit:  # carrying towards the bin
            action = action.copy()
            action[6], action[7] = 1.0, 0.0  # open mid-carry
            dropped_in_transit = True
        obs = sim.step(action)
    out = sim.outcome()
    assert dropped_in_transit and out["lifted"] and not out["success"]
    assert out["cause"] == "drop", out


def test_a_closed_gripper_that_loses_the_object_drops_it(sim):
    """Lost from a closed hand is a drop wherever the object then lands (even in the bin)."""
    obs = sim.reset(seed=3)
    expert = ScriptedExpert(sim, np.random.default_rng(3))
    while not sim.stats.lifted and (action := expert.act(obs)) is not None:
        obs = sim.step(action)
    assert sim.stats.lifted
    # Teleport the object away from the closed fingers: the hand no longer holds it.
    a = sim.cell.object_qadr
    sim.data.qpos[a : a + 3] += [0.0, -0.2, 0.0]
    sim.step(np.array([0, 0, 0, 0, 0, 0, 0, 1.0]))
    assert sim.stats.dropped and sim.cause() == "drop" and not sim.success()


def test_clearance_is_measured_above_the_bin_floor_when_the_fingers_are_over_it(sim):
    sim.reset(seed=0)
    bin_x, bin_y = sim.config.scene.layout().bin_xy
    # Hover the fingers over the bin's floor, 3 cm above it: clearance is to the floor, not the table.
    target_z = sim.config.scene.spec.bin.wall_thickness_m + 0.03 + sim.profile.fingertip_below_tcp_m
    for _ in range(30):
        tcp = sim.planning_origin()
        sim.step(
            np.r_[
                np.clip([bin_x - tcp[0], bin_y - tcp[1], target_z - tcp[2]], -0.05, 0.05), 0, 0, 0, 1.0, 0.0
            ]
        )
    low = sim.fingertip_clearance()
    assert abs(low - 0.03) < 0.006, low
    assert sim.stats.min_clearance_m <= low + 1e-9


def test_a_table_contact_is_counted_and_a_hard_one_fires_the_reflex(sim):
    sim.reset(seed=0)
    for _ in range(12):
        sim.step(np.array([0, 0, -0.05, 0, 0, 0, 1.0, 0.0]))
        if sim.stats.reflex:
            break
    out = sim.outcome()
    assert out["contacts"]["table"] >= 1 and out["collisions"] >= 1 and out["reflex"]
    assert out["cause"] == "contact" and out["min_clearance_m"] <= 0.0
    # The stack's sim node sends it as JSON in EpisodeEnd: plain Python numbers only.
    assert json.loads(msg.to_json(out)) == out and out["peak_table_force_n"] > 0


def test_randomised_starts_depend_on_the_seed_and_stay_in_their_box():
    sim = PandaSim(
        GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False, randomize_start=True)
    )
    home = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False)).reset(0).tcp
    starts = []
    for seed in (5, 6, 5):
        obs = sim.reset(seed)
        offset = np.array(sim.stats.start_offset_m)
        assert np.all(offset >= START_OFFSET_MIN_M) and np.all(offset <= START_OFFSET_MAX_M)
        np.testing.assert_allclose(obs.tcp, home + offset, atol=0.004)  # the IK reached the offset start
        starts.append(obs.tcp)
    np.testing.assert_allclose(starts[0], starts[2])
    assert np.linalg.norm(starts[0] - starts[1]) > 0.005
    assert run_episode(sim, 5)["success"], "the expert still does the task from a random start"


def test_the_self_filtered_cloud_drops_the_robot_and_keeps_the_object():
    sim = PandaSim(
        GripperProfile.load(GRIPPER_DIR / "G1.yaml"),
        SimConfig(self_filter=True, scene=SceneConfig(front_size=(120, 160), wrist_size=(60, 80))),
    )
    obs = sim.reset(seed=0)
    raw, filtered = obs.point_cloud, obs.point_cloud_self_filtered
    # Above the bin's 6 cm walls and the 5 cm block, only the arm and the hand are in the cell.
    assert np.sum(raw[:, 2] > 0.1) > 100 and np.sum(filtered[:, 2] > 0.1) == 0
    pos, _ = sim.object_pose()
    on_block = lambda pc: np.sum(np.linalg.norm(pc[:, :2] - pos[:2], axis=1) < 0.03)  # noqa: E731
    assert on_block(raw) > 20 and on_block(filtered) > 20


@pytest.mark.parametrize("name", ["G1", "G4"])
def test_every_gripper_starts_with_its_tcp_where_g0s_starts(name):
    """Home is a TCP pose: a shorter or longer gripper starts where G0's fingers start, so the
    policy's first mapped proprio is the demonstrations' home."""
    g0 = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(render=False)).reset(0)
    mounted = PandaSim(GripperProfile.load(GRIPPER_DIR / f"{name}.yaml"), SimConfig(render=False))
    obs = mounted.reset(0)
    np.testing.assert_allclose(obs.tcp, g0.tcp, atol=0.004)
    mapped = mounted.cell.mapping.map_proprio(obs.proprio[None])[0]
    np.testing.assert_allclose(mapped[:3], g0.proprio[:3], atol=0.004)


def test_the_grasp_height_is_the_tcp_s_where_the_closed_jaw_first_touched_the_object(sim):
    """The expert grasps the 5 cm block at its centre height (2.5 - 2.8 cm)."""
    out = run_episode(sim, seed=4)
    assert out["success"]
    assert 0.024 <= out["grasp_height_m"] <= 0.029, out["grasp_height_m"]


def test_a_jaw_that_never_closes_on_the_object_records_no_grasp_height(sim):
    obs = sim.reset(seed=5)
    for _ in range(3):
        obs = sim.step(np.array([0.0, 0.0, 0.02, 0, 0, 0, 0, 1.0]))  # closed, rising, far from it
    assert sim.outcome()["grasp_height_m"] is None and obs.tcp[2] > 0.3
