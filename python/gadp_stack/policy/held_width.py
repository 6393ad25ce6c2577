"""The held-width cap (`gadp eval --cap-held-width`, the stack's `mapping.cap_held_width`; beyond
the paper, opt-in): while the jaw is commanded closed, the width the policy reads is held to at most
the widest object its demonstrations held.

Why: the demonstrations show a jaw closed on the block, 5 cm wide, and wider readings only while
the jaw opens to release. Closed on a wider object (a 5.9 cm bottle, a 6 cm cup), the extended
mapping's unscaled reading (`extended_mapping.closed_jaw_state`) shows the policy a release-phase
width during the carry, and it lowers and opens the hand short of the bin (traced in
docs/experiments/object-suite.md). A reading at or under the cap is left as it is: objects narrower
than the training objects read as before, and the training objects within a fraction of a
millimetre (G0 reads 48.5 - 50.3 mm closed on the 5 cm block; readings over 50 mm read as 50)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from gadp_stack.object_profile import load_object
from gadp_stack.policy.checkpoint import read_record


class HeldWidthError(ValueError):
    """The cap cannot be derived: the checkpoint's record lists no training object, or one that
    has no object profile (names the checkpoint and the object)."""


def widest_held_m(objects: Iterable[str]) -> float:
    """The widest of the objects' narrower horizontal sides, in metres: the width a parallel jaw
    reads on each once the object has turned flat against the pads (the block's 5 cm)."""
    widths = []
    for name in objects:
        lo, hi = load_object(name).extent_m()
        widths.append(min(hi[0] - lo[0], hi[1] - lo[1]))
    return max(widths)


def held_width_cap_m(checkpoint: Path) -> float:
    """The cap for `checkpoint`: the widest object its record says it was trained on holding."""
    parts = read_record(checkpoint).get("training_data", [])
    names = sorted({o for part in parts for o in part["objects"]})
    if not names:
        raise HeldWidthError(f"{checkpoint}: its record lists no training object to take the cap from")
    try:
        return widest_held_m(names)
    except (OSError, ValueError) as e:
        raise HeldWidthError(
            f"{checkpoint}: a training object of its record ({', '.join(names)}) has no readable object "
            f"profile under configs/objects/: {e}"
        ) from e
