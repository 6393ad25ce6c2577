"""Episode seed ranges. A seed fixes an episode's object pose (and, in demonstrations, the start
pose and the expert's habits), so data and evaluation must never share one: demonstrations draw
from `COLLECTION_SEEDS`, evaluations and the running stack from `EVALUATION_SEEDS`, and GG-CNN's
label renders from their own range. `VALIDATION_SEEDS` are for screening choices made by looking
at outcomes, so that reported figures can come from seeds no choice was fitted to; which block of
evaluation seeds served what (some were traced and fitted on) is recorded in docs/seeds.md.
`gadp collect` and `gadp eval` refuse seeds outside their ranges, and `gadp eval` also refuses any
seed its checkpoint was trained on."""

from __future__ import annotations

COLLECTION_SEEDS = range(0, 100_000)
EVALUATION_SEEDS = range(100_000, 200_000)
VALIDATION_SEEDS = range(200_000, 300_000)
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


def evaluation_split(first: int, count: int) -> tuple[str, range]:
    """`("test", seeds)` for seeds from `EVALUATION_SEEDS` (reported figures) or
    `("validation", seeds)` for seeds from `VALIDATION_SEEDS` (screening); refused otherwise."""
    if first in VALIDATION_SEEDS:
        return "validation", check_range(first, count, VALIDATION_SEEDS, "validation evaluation")
    return "test", check_range(first, count, EVALUATION_SEEDS, "evaluation")
