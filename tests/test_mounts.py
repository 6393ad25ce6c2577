"""Grippers on bent mounts (clocked, tilted, off the flange axis): the profile's mount, the SE(3)
mapping, the emulator's compensation (the mounted TCP frame held as G0's) and its ablation (the
paper's eq. 5 alone), and `gadp sim check`'s measurement of the built mount."""

import dataclasses
import json

import numpy as np
import pytest

from conftest import FIXTURES
from gadp_stack.core import GripperMapping, GripperProfile, ProfileError
from gadp_stack.paths import BASE_GRIPPER, REPO_ROOT
from gadp_stack.sim import check as sim_check
from gadp_stack.sim import scene as sim_scene
from gadp_stack.sim.check import BuildMismatchError, measure, verify_build
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.geometry import pad_centres
from gadp_stack.sim.scene import SceneConfig

MOUNTS = REPO_ROOT / "configs" / "grippers" / "mounts"


def bent(name: str) -> GripperProfile:
    return GripperProfile.load(MOUNTS / f"{name}.yaml")


def with_mount(mount: dict) -> str:
    """G3's profile YAML (JSON is YAML) with `mount`."""
    fields = json.loads(GripperProfile.load(REPO_ROOT / "configs/grippers/G3.yaml").to_json())
    return json.dumps({**fields, "mount": mount})


@pytest.mark.parametrize(
    ("mount", "field"),
    [
        ({"clock_deg": 116.0}, "mount.clock_deg"),
        ({"tilt_deg": float("inf")}, "mount.tilt_deg"),
        ({"offset_m": [0.05, 0.02]}, "mount.offset_m"),
        ({"twist_deg": 1.0}, "twist_deg"),
    ],
)
def test_a_bad_mount_is_refused_naming_the_field(mount, field):
    with pytest.raises(ProfileError, match=field.replace(".", r"\.")):
        GripperProfile.from_yaml(with_mount(mount), "bad.yaml")


def test_a_zero_mount_is_straight_and_keeps_eq5():
    zero = GripperProfile.from_yaml(with_mount({"clock_deg": 0.0}))
    base = GripperProfile.load(BASE_GRIPPER)
    assert zero.is_straight
    assert not GripperMapping(base, zero).maps_mount
    rows = np.array([[0.5, 0.0, 0.3, np.pi, 0.0, 0.2, 0.05]])
    straight = GripperProfile.load(REPO_ROOT / "configs/grippers/G3.yaml")
    assert np.array_equal(
        GripperMapping(base, zero).map_proprio(rows), GripperMapping(base, straight).map_proprio(rows)
    )


def test_the_mount_places_the_hand_and_its_tcp():
    tilt = bent("G3-tilt15")
    angle = np.radians(15.0)
    assert np.allclose(tilt.tcp_in_flange(), [0.0, -0.18 * np.sin(angle), 0.18 * np.cos(angle)])
    pos, quat = bent("G3-offset30").hand_in_flange()
    assert np.allclose(pos, [0.03, 0.0, 0.0]) and np.allclose(quat, [1.0, 0.0, 0.0, 0.0])
    _, quat = bent("G0-clock90").hand_in_flange()
    assert np.allclose(quat, [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])


def test_the_paper_mapping_alone_drops_the_mount():
    base, clocked = GripperProfile.load(BASE_GRIPPER), bent("G0-clock90")
    se3, paper = GripperMapping(base, clocked), GripperMapping(base, clocked, mount_in_se3=False)
    assert se3.maps_mount and not paper.maps_mount
    # The flange pointing down: eq. 5 leaves the yaw; SE(3) reads the hand's turned jaw.
    rows = np.array([[0.5, 0.0, 0.3, np.pi, 0.0, 0.0, 0.04]])
    assert paper.map_proprio(rows)[0, 5] == pytest.approx(0.0)
    # The flange's x, y axes are world x, -y (pointing down): the hand's x, turned +90 about the
    # flange's z (world -z), reads a yaw of -90 degrees.
    assert se3.map_proprio(rows)[0, 5] == pytest.approx(-np.pi / 2)


def jaw_and_reading(profile: GripperProfile, compensated: bool) -> tuple[np.ndarray, np.ndarray]:
    """The jaw's closing direction and the mapped proprio at the start pose."""
    sim = PandaSim(profile, SimConfig(render=False, scene=SceneConfig(mount_compensation=compensated)))
    left, right = pad_centres(sim.data, sim.cell.pads)
    reading = sim.cell.mapping.map_proprio(sim.observe(frames=False).proprio[None])[0]
    sim.close()
    return (right - left) / np.linalg.norm(right - left), reading


@pytest.mark.slow
@pytest.mark.parametrize(
    "path",
    [
        MOUNTS / "G0-clock90.yaml",
        MOUNTS / "G3-tilt15.yaml",
        MOUNTS / "G3-offset30.yaml",
        # Clocked the other way, tilted and off axis at once: the start posture must turn the
        # last joint the right way, which the IK's small-angle error cannot tell at a half turn.
        FIXTURES / "extra-mount-combined.yaml",
    ],
    ids=lambda p: p.stem,
)
def test_a_compensated_mount_starts_as_g0(path):
    g0_jaw, g0_reading = jaw_and_reading(GripperProfile.load(BASE_GRIPPER), True)
    jaw, reading = jaw_and_reading(GripperProfile.load(path), True)
    assert abs(jaw @ g0_jaw) > np.cos(np.radians(1.0)), "the jaw is turned back to G0's"
    assert np.linalg.norm(reading[:3] - g0_reading[:3]) < 1e-3, "the mounted TCP starts at G0's"
    # Within 0.3 mrad: a start posture that spread the turn over the arm read 2.7 mrad off.
    turn = np.angle(np.exp(1j * (reading[3:6] - g0_reading[3:6])))
    assert np.all(np.abs(turn) < 3e-4), "the policy reads G0's orientation"


def start_joints(profile: GripperProfile) -> np.ndarray:
    sim = PandaSim(profile, SimConfig(render=False))
    q = sim.data.qpos[:7].copy()
    sim.close()
    return q


@pytest.mark.slow
def test_a_clocked_hand_is_turned_back_by_the_last_joint_alone():
    g0, clocked = start_joints(GripperProfile.load(BASE_GRIPPER)), start_joints(bent("G0-clock90"))
    assert np.allclose(clocked[:6], g0[:6], atol=2e-3), "the other joints stay in G0's posture"
    assert abs(abs(clocked[6] - g0[6]) - np.pi / 2) < 2e-3


@pytest.mark.slow
def test_the_ablation_leaves_the_clocked_jaw_turned():
    g0_jaw, _ = jaw_and_reading(GripperProfile.load(BASE_GRIPPER), True)
    jaw, _ = jaw_and_reading(bent("G0-clock90"), False)
    assert abs(jaw @ g0_jaw) < np.sin(np.radians(1.0)), "the jaw closes across G0's"


@pytest.mark.slow
def test_sim_check_measures_the_built_mount():
    measured = {m.quantity: m for m in measure(bent("G3-tilt15"))}
    tcp = [measured[f"mount: TCP in the flange frame [{i}]"].measured_m for i in range(3)]
    assert np.allclose(tcp, bent("G3-tilt15").tcp_in_flange(), atol=1e-4)
    assert all(m.within(1e-3) for m in measured.values())


@pytest.mark.slow
def test_sim_check_refuses_a_mount_built_otherwise(monkeypatch):
    """The emulator made to build every hand straight: the tilted profile no longer describes it."""
    real = sim_scene.mount_gripper

    def straight(spec, gripper, *args):
        flat = GripperProfile.from_yaml(sim_check.straight_json(gripper.profile))
        real(spec, dataclasses.replace(gripper, profile=flat), *args)

    monkeypatch.setattr(sim_scene, "mount_gripper", straight)
    with pytest.raises(BuildMismatchError, match="mount"):
        verify_build(bent("G3-tilt15"), SceneConfig())


def test_the_paper_mapping_ablation_builds_its_scenes_uncompensated(tmp_path):
    from gadp_stack.experiments.evaluate import scene_for
    from gadp_stack.experiments.spec import EvalSpec
    from gadp_stack.policy.config import shipped_checkpoint

    def spec(ablation: str) -> EvalSpec:
        return EvalSpec(shipped_checkpoint("ours"), tmp_path, ("G0",), ("block",), 1, ablation=ablation)

    assert scene_for(spec("none"), "block").mount_compensation
    assert not scene_for(spec("paper-mapping"), "block").mount_compensation


@pytest.mark.slow
def test_a_swap_to_a_bent_mount_turns_it_back():
    """Swapped in mid-episode, a clocked hand is turned back to G0's jaw direction while held."""
    g0_jaw, _ = jaw_and_reading(GripperProfile.load(BASE_GRIPPER), True)
    sim = PandaSim(GripperProfile.load(BASE_GRIPPER), SimConfig(render=False))
    sim.swap_gripper(bent("G0-clock90"))
    tcp = sim.observe(frames=False).tcp
    for _ in range(200):  # 2 s of servo ticks holding the target
        sim.hold_tick()
    left, right = pad_centres(sim.data, sim.cell.pads)
    assert abs((right - left) / np.linalg.norm(right - left) @ g0_jaw) > np.cos(np.radians(1.0))
    assert np.linalg.norm(sim.observe(frames=False).tcp - tcp) < 2e-3, "turned about the mounted TCP"
    g0 = start_joints(GripperProfile.load(BASE_GRIPPER))
    assert np.allclose(sim.data.qpos[:6], g0[:6], atol=5e-3), "pulled to the mount's turned home"
    sim.close()


@pytest.mark.slow
def test_a_pose_the_arm_cannot_hold_is_refused():
    """A TCP frame turned half a turn (the tool pointing up): the IK's small-angle error vanishes
    there, so it does not move, and the whole angle refuses the pose."""
    from gadp_stack.sim.motion import MountUnreachableError, ik_to_pose

    sim = PandaSim(GripperProfile.load(BASE_GRIPPER), SimConfig(render=False))
    up = np.diag([1.0, -1.0, -1.0]) @ sim.controller.orientation
    with pytest.raises(MountUnreachableError, match="G0: the arm cannot hold the mounted TCP"):
        ik_to_pose(sim.controller, sim.model, sim.data, np.zeros(3), up, 0.0, "G0")
    sim.close()


@pytest.mark.slow
@pytest.mark.parametrize("clock", [-115.0, 115.0])
def test_the_clocking_limits_are_reachable(clock):
    """`MOUNT_CLOCK_MAX_DEG` either way: the arm turns the hand back (the start IK refuses none)."""
    jaw_and_reading(GripperProfile.from_yaml(with_mount({"clock_deg": clock, "tilt_deg": 30.0})), True)
