"""The emulator refuses a gripper profile that does not describe the hand it builds
(`sim.check.verify_build`): beyond the profile's tolerance, naming the profile, the field, the
values and the tolerance. It measures the nominal hand, built without the scene's calibration
errors, against the profile's values: the errors the scene asks for are deliberate deviations the
emulator adds on top, never refused, but the hand must be buildable with them (a pad shortened to
nothing is a GripperBuildError). Both refusals pickle with their fields (a worker's refusal)."""

import pickle
import re

import pytest

from gadp_stack.core import GripperProfile
from gadp_stack.paths import gripper_profile_path
from gadp_stack.sim.check import BuildMismatchError, verify_build
from gadp_stack.sim.grippers import GripperBuildError
from gadp_stack.sim.scene import SceneConfig


@pytest.mark.slow
def test_a_profile_whose_fingertip_reach_is_13_mm_short_of_the_built_hand_is_refused():
    # The 2F-85's reach measured with the jaw open (18.8 mm) instead of the deepest over its stroke
    # (32 mm): the projection would keep the fingertips 13 mm too low, 0.3 mm above the table.
    path = gripper_profile_path("G5")
    text = re.sub(r"fingertip_below_tcp_m: 0\.032\b", "fingertip_below_tcp_m: 0.019", path.read_text())
    short = GripperProfile.from_yaml(text, source="short-G5.yaml")
    assert short.fingertip_below_tcp_m == 0.019
    with pytest.raises(BuildMismatchError) as refused:
        verify_build(short, SceneConfig(), source="short-G5.yaml")
    e = refused.value
    assert e.field == "fingertip_below_tcp_m" and e.profile_m == 0.019
    assert e.measured_m == pytest.approx(0.032, abs=0.001) and e.tolerance_m == 0.001
    message = str(e)
    for part in ("G5", short.id, "short-G5.yaml", "fingertip_below_tcp_m", "0.0190", "0.032", "1.0 mm"):
        assert part in message, message
    assert isinstance(e, ValueError)


@pytest.mark.slow
def test_a_2f85_profile_without_its_follower_links_reach_is_refused():
    # Without `reach.finger_m` the pads and fingers' thickness give 53.6 mm; the follower links the
    # emulator builds stand 75 mm from the axis open, and the projection would let them meet a wall.
    text = gripper_profile_path("G5").read_text()
    text = re.sub(r"\n  finger_m: [0-9.]+", "", text)
    derived = GripperProfile.from_yaml(text, source="derived-G5.yaml")
    assert derived.footprint_radius_m == pytest.approx(0.0536, abs=1e-4)
    with pytest.raises(BuildMismatchError) as refused:
        verify_build(derived, SceneConfig(), source="derived-G5.yaml")
    assert refused.value.field == "reach.finger_m"
    assert refused.value.measured_m == pytest.approx(0.075, abs=0.001)


@pytest.mark.slow
@pytest.mark.parametrize("height", ["0.05", "0.02"], ids=["higher", "lower"])
def test_a_stated_body_reach_is_one_sided(height):
    # A body stated nearer the TCP than the built one is conservative and passes; one stated
    # further up than it stands would let it meet a box, and is refused.
    text = (
        gripper_profile_path("G5")
        .read_text()
        .replace("body_above_tcp_m: 0.0409", f"body_above_tcp_m: {height}")
    )
    profile = GripperProfile.from_yaml(text, source=f"G5-body-{height}.yaml")
    if height == "0.02":
        verify_build(profile, SceneConfig())
        return
    with pytest.raises(BuildMismatchError) as refused:
        verify_build(profile, SceneConfig())
    assert refused.value.field == "reach.body_above_tcp_m"


@pytest.mark.slow
def test_a_shipped_profile_passes():
    verify_build(GripperProfile.load(gripper_profile_path("G0")), SceneConfig())


@pytest.mark.slow
@pytest.mark.parametrize(
    "scene",
    [SceneConfig(fingertip_reach_error_m=0.005), SceneConfig(tcp_length_error_m=0.01)],
    ids=["fingertip-reach-error", "tcp-length-error"],
)
def test_a_calibration_error_the_scene_asks_for_passes(scene):
    # The reach error builds fingertips 5 mm longer than the profile says, on purpose; the TCP
    # error moves only the TCP the arm believes in, never the hand.
    verify_build(GripperProfile.load(gripper_profile_path("G0")), scene)


def test_a_calibration_error_the_hand_cannot_be_built_with_is_refused():
    # An 8 mm pad shortened by 9 mm is no pad.
    text = gripper_profile_path("G1").read_text().replace("pad_length_m: 0.017", "pad_length_m: 0.008")
    text = text.replace("fingertip_below_tcp_m: 0.0085", "fingertip_below_tcp_m: 0.004")
    with pytest.raises(GripperBuildError, match="fingertip_reach_error_m"):
        verify_build(GripperProfile.from_yaml(text), SceneConfig(fingertip_reach_error_m=-0.009))


def test_the_refusals_pickle_with_their_fields_and_message():
    mismatch = BuildMismatchError(
        "Robotiq 2F-85 (G5, short-G5.yaml)", "fingertip_below_tcp_m", 0.019, 0.032, 0.001
    )
    build = GripperBuildError("G1", "fingertip_reach_error_m", -0.009, "the pad is shortened to nothing")
    for e, fields in (
        (mismatch, ("profile", "field", "profile_m", "measured_m", "tolerance_m")),
        (build, ("profile", "field", "value", "reason")),
    ):
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e) and back.args == e.args
        assert all(getattr(back, f) == getattr(e, f) for f in fields)
