"""Episode seed ranges. A seed fixes an episode's object pose (and, in demonstrations, the start
pose and the expert's habits), so data and evaluation must never share one: demonstrations draw
from `COLLECTION_SEEDS`, evaluations and the running stack from `EVALUATION_SEEDS`, and GG-CNN's
label renders from their own range. `gadp collect` and `gadp eval` refuse seeds outside their
range, and `gadp eval` also refuses any seed its checkpoint was trained on."""

from __future__ import annotations

COLLECTION_SEEDS = range(0, 100_000)
EVALUATION_SEEDS = range(100_000, 200_000)
GRASP_LABEL_SEEDS = range(1_000_000, 2_000_000)


class SeedRangeError(ValueError):
    """Seeds outside the range their use is allowed to draw from (names the seeds and range)."""


def check_range(first: int, count: int, allowed: range, use: str) -> range:
    """The seeds `first .. first + count - 1`, refused unless all lie in `allowed`."""
    seeds = range(first, first + count)
    if count < 1 or seeds.start not in allowed or seeds[-1] not in allowed:
        raise SeedRangeError(
            f"{use} seeds {seeds.start}..{seeds.start + count - 1} lie outside its range "
            f"{allowed.start}..{allowed.stop - 1}"
        )
    return seeds
