"""The held-width cap (`policy/held_width.py`): the closed jaw's width reading held to the widest
object the checkpoint's record lists, readings at or under it left as they are."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gadp_stack.core import PROPRIO_WIDTH_COLUMN
from gadp_stack.policy.checkpoint import save_policy
from gadp_stack.policy.config import shipped_checkpoint
from gadp_stack.policy.extended_mapping import closed_jaw_state
from gadp_stack.policy.held_width import HeldWidthError, held_width_cap_m, widest_held_m
from gadp_stack.policy.policy import GADPPolicy
from tiny_policy import TINY

widths = st.floats(0.0, 0.25, allow_nan=False)


@given(reading=widths, mapped=widths, cap=st.floats(0.01, 0.2))
def test_a_closed_reading_is_held_to_the_cap_and_an_open_one_is_untouched(reading, mapped, cap):
    state = np.zeros(7, dtype=np.float32)
    state[PROPRIO_WIDTH_COLUMN] = mapped
    proprio = np.zeros(7)
    proprio[PROPRIO_WIDTH_COLUMN] = reading
    closed = closed_jaw_state(state, proprio, True, cap)
    assert closed[PROPRIO_WIDTH_COLUMN] == pytest.approx(min(reading, cap))
    # Without the cap, the extended mapping's unscaled reading; open, the mapped state as it was.
    assert closed_jaw_state(state, proprio, True)[PROPRIO_WIDTH_COLUMN] == pytest.approx(reading)
    assert closed_jaw_state(state, proprio, False, cap) is state
    others = [c for c in range(7) if c != PROPRIO_WIDTH_COLUMN]
    assert np.array_equal(closed[others], state[others])


def test_the_shipped_checkpoint_trained_on_the_5_cm_block_caps_at_5_cm():
    assert widest_held_m(["block"]) == pytest.approx(0.05)
    assert held_width_cap_m(shipped_checkpoint("ours")) == pytest.approx(0.05)


def test_the_cap_is_the_widest_of_several_training_objects():
    # The bar is 2 cm across, the can 5 cm; the ball 6 cm.
    assert widest_held_m(["bar", "can"]) == pytest.approx(0.05, abs=1e-3)
    assert widest_held_m(["bar", "ball"]) == pytest.approx(0.06)


@pytest.mark.parametrize(
    ("objects", "message"), [([], "lists no training object"), (["no-such-object"], "no-such-object")]
)
def test_a_record_without_usable_training_objects_is_refused_naming_it(tmp_path, objects, message):
    path = tmp_path / "policy.safetensors"
    save_policy(GADPPolicy(TINY), path, {"training_data": [{"objects": objects, "grippers": ["G0"]}]})
    with pytest.raises(HeldWidthError, match=message) as refused:
        held_width_cap_m(path)
    assert str(path) in str(refused.value)
