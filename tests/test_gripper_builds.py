"""Grippers nobody shipped: every profile the validator accepts builds a gripper that opens to its
max_width_m (measured in the compiled model, as `gadp sim check` does), or is refused with a typed
GripperBuildError naming the field. Fixtures: tests/fixtures/grippers/extra-*.yaml."""

import json
from types import SimpleNamespace

import mujoco
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from conftest import FIXTURES
from gadp_stack.core import GripperProfile, ProfileError, profile_json_schema
from gadp_stack.paths import gripper_profile_path
from gadp_stack.sim.check import measure, measure_closed, measure_squeeze, mismatches, tolerance_m
from gadp_stack.sim.grippers import (
    BUILDERS,
    FRANKA_FINGER_JOINT_Z_M,
    ROBOTIQ_GRIP_FORCE_MIN_N,
    GripperBuildError,
    build_gripper,
)

EXTRA = sorted(FIXTURES.glob("extra-*.yaml"))


def printed_profile(
    tcp: float,
    max_width: float,
    thickness: float,
    pad_length: float,
    pad_width: float,
    below_fraction: float = 0.5,
) -> GripperProfile:
    """A printed-fingertips profile laid out as configs/grippers/G*.yaml are: the fingertip reaches
    `below_fraction` of the pad below the TCP, finger.length_m follows from the TCP, and min_width_m
    is what the Franka hand's 4 cm stroke per finger can close to."""
    below = below_fraction * pad_length
    text = f"""
name: probe
kind: printed_fingertips
tcp_length_m: {tcp!r}
max_width_m: {max_width!r}
min_width_m: {max(0.0, max_width - 0.08)!r}
fingertip_below_tcp_m: {below!r}
finger: {{length_m: {tcp - FRANKA_FINGER_JOINT_Z_M + below!r}, thickness_m: {thickness!r},
          pad_length_m: {pad_length!r}, pad_width_m: {pad_width!r}}}
"""
    return GripperProfile.from_yaml(text, source="probe.yaml")


def describe(measurements) -> str:
    return ", ".join(
        f"{m.quantity}: profile {m.profile_m}, measured {m.measured_m:.5f}" for m in measurements
    )


def test_fixtures_span_the_intended_designs():
    profiles = {p.stem: GripperProfile.load(p) for p in EXTRA}
    assert sorted(profiles) == [
        "extra-2f85-long",
        "extra-long-narrow",
        "extra-mount-combined",
        "extra-short-wide",
    ]
    tcps = [p.tcp_length_m for p in profiles.values()]
    jaws = [p.max_width_m for p in profiles.values()]
    assert min(tcps) == 0.13 and max(tcps) == 0.26
    assert min(jaws) == 0.06 and 0.11 <= max(jaws) <= 0.115
    assert profiles["extra-2f85-long"].kind == "robotiq_2f85"
    assert not profiles["extra-mount-combined"].is_straight


@pytest.mark.slow
@pytest.mark.parametrize("path", EXTRA, ids=lambda p: p.stem)
def test_every_fixture_builds_and_measures_within_its_tolerance(path):
    profile = GripperProfile.load(path)
    measurements = measure(profile) + [measure_closed(profile)]
    assert not mismatches(profile, measurements), describe(measurements)


@pytest.mark.parametrize("path", [p for p in EXTRA if "2f85" not in p.stem], ids=lambda p: p.stem)
def test_franka_rest_pose_is_a_valid_closed_jaw(path):
    # mj_resetData restores qpos0: it must lie in the finger joints' range (the 0 mm jaw bug had the
    # long-narrow fingers' rest pose 1 cm below it, pads through each other).
    model = build_gripper(GripperProfile.load(path)).spec.compile()
    for name in ("finger_joint1", "finger_joint2"):
        joint = model.joint(name)
        low, high = model.jnt_range[joint.id]
        assert low <= model.qpos0[model.jnt_qposadr[joint.id]] <= high
        assert model.jnt_type[joint.id] == mujoco.mjtJoint.mjJNT_SLIDE


@pytest.mark.slow
def test_long_narrow_hand_opens_to_its_max_width_and_closes_to_its_min_width():
    profile = GripperProfile.load(FIXTURES / "extra-long-narrow.yaml")
    opened = {m.quantity: m for m in measure(profile)}["max_width_m"]
    closed = measure_closed(profile)
    assert abs(opened.error_m) <= tolerance_m(profile), describe([opened])
    assert abs(closed.error_m) <= tolerance_m(profile), describe([closed])


def test_a_finger_too_short_for_its_pad_is_refused_naming_the_field():
    # The pad (4 cm) would sit inside the Franka hand's housing, which reaches 7.6 mm below the
    # finger joint: the validator accepts it, the emulator cannot build it.
    profile = printed_profile(tcp=0.08, max_width=0.08, thickness=0.012, pad_length=0.04, pad_width=0.018)
    with pytest.raises(GripperBuildError) as info:
        build_gripper(profile)
    err = info.value
    assert (err.profile, err.field) == ("probe", "finger.length_m")
    assert err.value == pytest.approx(0.0416)
    assert "finger.length_m" in str(err) and "0.0416" in str(err) and "housing" in str(err)


def test_a_2f85_shorter_than_itself_is_refused_naming_the_field():
    text = (FIXTURES / "extra-2f85-long.yaml").read_text()
    text = text.replace("tcp_length_m: 0.214", "tcp_length_m: 0.12")
    with pytest.raises(GripperBuildError) as info:
        build_gripper(GripperProfile.from_yaml(text, source="short-2f85.yaml"))
    assert (info.value.field, info.value.value) == ("tcp_length_m", 0.12)


def test_every_kind_the_core_accepts_has_a_builder():
    kinds = json.loads(profile_json_schema())["$defs"]["GripperKind"]["oneOf"]
    assert set(BUILDERS) == {k["const"] for k in kinds}


def test_a_kind_without_a_builder_is_refused_naming_the_field():
    # The core refuses unknown kinds, so a stand-in profile plays a kind the simulator lacks.
    with pytest.raises(GripperBuildError) as info:
        build_gripper(SimpleNamespace(name="probe", kind="suction"))
    assert (info.value.profile, info.value.field, info.value.value) == ("probe", "kind", "suction")
    assert "robotiq_2f85" in str(info.value)


# Corners of the validator's ranges, the bug case first; hypothesis adds drawn cases on top.
@pytest.mark.slow
@settings(max_examples=8, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@example(tcp=0.26, max_width=0.06, thickness=0.012, pad_length=0.017, pad_width=0.018, below_fraction=0.5)
@example(tcp=0.40, max_width=0.01, thickness=0.1, pad_length=0.1, pad_width=0.1, below_fraction=0.5)
@example(tcp=0.40, max_width=0.25, thickness=0.1, pad_length=0.1, pad_width=0.1, below_fraction=0.5)
@example(tcp=0.30, max_width=0.0801, thickness=0.001, pad_length=0.001, pad_width=0.001, below_fraction=0.5)
@example(tcp=0.06, max_width=0.03, thickness=0.05, pad_length=0.1, pad_width=0.05, below_fraction=0.5)
@given(
    tcp=st.floats(0.05, 0.40),
    max_width=st.floats(0.01, 0.25),
    thickness=st.floats(0.001, 0.1),
    pad_length=st.floats(0.001, 0.1),
    pad_width=st.floats(0.001, 0.1),
    below_fraction=st.sampled_from([0.5, 0.0, 1.0]),
)
def test_every_accepted_printed_profile_opens_to_its_max_width_or_is_refused(
    tcp,
    max_width,
    thickness,
    pad_length,
    pad_width,
    below_fraction,
):
    try:
        profile = printed_profile(tcp, max_width, thickness, pad_length, pad_width, below_fraction)
    except ProfileError:
        assume(False)  # outside what `gadp profiles check` accepts
    try:
        build_gripper(profile)
    except GripperBuildError as err:
        assert err.field in str(err) and err.field.startswith(("finger.", "tcp_length_m", "max_width_m"))
        return
    measured = {m.quantity: m for m in measure(profile)}
    jaw = [measured["max_width_m"], measure_closed(profile)]
    assert not mismatches(profile, jaw), describe(jaw)
    if below_fraction == 0.5:  # the TCP then lies at the pad centres, where the emulator measures it
        assert not mismatches(profile, list(measured.values())), describe(measured.values())


@pytest.mark.slow
@pytest.mark.parametrize("name", ["G0", "G1", "G5"])  # one of each kind
def test_a_fingertip_reach_error_builds_fingertips_that_much_lower(name):
    import dataclasses

    from gadp_stack.paths import gripper_profile_path
    from gadp_stack.sim.check import CALIBRATION_SCENE, stroke_reach
    from gadp_stack.sim.config import SimConfig
    from gadp_stack.sim.env import PandaSim

    profile = GripperProfile.load(gripper_profile_path(name))

    def reach(error_m: float) -> float:
        scene = dataclasses.replace(CALIBRATION_SCENE, fingertip_reach_error_m=error_m)
        sim = PandaSim(profile, SimConfig(render=False, scene=scene))
        tcp = sim.data.site_xpos[sim.cell.tcp_site].copy()
        return max(r.below_m for r in stroke_reach(sim, tcp))

    nominal = reach(0.0)
    assert reach(0.005) == pytest.approx(nominal + 0.005, abs=2e-4)
    # Shorter pads: the lowest point rises by the error, or less where another finger part
    # (the 2F-85's linkage) then hangs lowest.
    assert nominal - 0.005 - 2e-4 <= reach(-0.005) < nominal


def test_a_fingertip_reach_error_out_of_range_is_refused_naming_the_field():
    from gadp_stack.paths import gripper_profile_path
    from gadp_stack.sim.grippers import FINGERTIP_REACH_ERROR_MAX_M

    profile = GripperProfile.load(gripper_profile_path("G1"))
    with pytest.raises(GripperBuildError) as info:
        build_gripper(profile, fingertip_reach_error_m=FINGERTIP_REACH_ERROR_MAX_M + 0.001)
    assert (info.value.profile, info.value.field) == ("G1", "fingertip_reach_error_m")


@pytest.mark.slow
def test_the_2f85_squeezes_within_its_datasheet_range_at_its_low_end_and_no_less_than_the_franka():
    left, right = measure_squeeze(GripperProfile.load(gripper_profile_path("G5")))
    assert abs(left - right) < 0.05 * left  # the jaw is centred on the block
    assert ROBOTIQ_GRIP_FORCE_MIN_N <= left <= 1.5 * ROBOTIQ_GRIP_FORCE_MIN_N
    franka = measure_squeeze(GripperProfile.load(gripper_profile_path("G0")))
    assert 0.0 < min(franka) and max(franka) < left
