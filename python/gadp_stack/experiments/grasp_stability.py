"""Grasp-map stability (the paper's Table I and Fig. 5): how much GG-CNN's raw quality map and G*
change when the object, the mounted gripper or the camera's height changes.

For each condition the arm holds the TCP at a height above the object (randomised poses from the
evaluation seeds), the wrist camera renders, and the quality values above 0.4 (the paper's
histograms show only those) are pooled into a normalised histogram. Each condition's histogram
is compared with the first's by KL divergence, for the raw map and for G*. G* is 0 or 1, so
wherever it is not blank its histogram is one bin and its divergence 0: that is the stability
the paper claims; whether G* is blank, and how far its disk lies from the object, say whether it
is also useful, so they are reported beside it."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gadp_stack.core import GripperProfile
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.grasp.gstar import gstar
from gadp_stack.paths import gripper_profile_path
from gadp_stack.seeds import EVALUATION_SEEDS
from gadp_stack.sim.env import PandaSim, SimConfig
from gadp_stack.sim.scene import SceneConfig

# The paper's histograms keep probabilities above this.
HISTOGRAM_FLOOR = 0.4
HISTOGRAM_BINS = np.linspace(HISTOGRAM_FLOOR, 1.0, 13)
# Added to every bin before normalising, so that an empty bin has a finite log.
KL_EPSILON = 1e-6
# Actions (5 cm at most per axis, the arm's step bound) that bring the TCP over the object.
APPROACH_ACTIONS = 8


@dataclass(frozen=True)
class Condition:
    name: str
    gripper: str  # a name or a profile path
    object: str
    tcp_height_m: float  # above the table, over the object


# The paper's two panels: (a) heights and objects, (b) heights and grippers; the first is the
# reference every other condition is compared with.
PAPER_CONDITIONS = (
    Condition("G0, block, 20 cm", "G0", "block", 0.20),
    Condition("G0, block, 12 cm", "G0", "block", 0.12),
    Condition("G0, banana, 20 cm", "G0", "banana", 0.20),
    Condition("G0, banana, 12 cm", "G0", "banana", 0.12),
    Condition("G1, block, 20 cm", "G1", "block", 0.20),
    Condition("G5, block, 20 cm", "G5", "block", 0.20),
)


@dataclass(frozen=True)
class ConditionResult:
    name: str
    poses: int
    kl_raw: float | None  # KL(this || reference) of the raw quality histograms
    kl_gstar: float | None  # the same for G* (None where either is blank in every pose)
    gstar_present_pct: float  # poses whose G* is not blank
    mean_pixels_above_07: float
    mean_disk_offset_px: float | None  # G*'s disk centre from the object's pixel centre


def histogram(values: np.ndarray) -> np.ndarray | None:
    """Normalised histogram of the values above the floor, or None when there are none."""
    kept = values[values > HISTOGRAM_FLOOR]
    if kept.size == 0:
        return None
    counts, _ = np.histogram(np.clip(kept, HISTOGRAM_FLOOR, 1.0), bins=HISTOGRAM_BINS)
    return counts / counts.sum()


def kl_divergence(p: np.ndarray, q: np.ndarray) -> float:
    """KL(p || q) of two histograms over the same bins, each bin smoothed by KL_EPSILON."""
    p = (np.asarray(p, dtype=np.float64) + KL_EPSILON) / (np.sum(p) + KL_EPSILON * len(p))
    q = (np.asarray(q, dtype=np.float64) + KL_EPSILON) / (np.sum(q) + KL_EPSILON * len(q))
    return float(np.sum(p * np.log(p / q)))


def _hold_over_object(sim: PandaSim, height_m: float) -> None:
    pos, _ = sim.object_pose()
    for _ in range(APPROACH_ACTIONS):
        tcp = sim.observe(frames=False).tcp
        delta = np.array([pos[0] - tcp[0], pos[1] - tcp[1], height_m - tcp[2]])
        sim.step(np.concatenate([delta, np.zeros(3), [1.0, 0.0]]), frames=False)


def render_condition(condition: Condition, poses: int, first_seed: int = EVALUATION_SEEDS.start):
    """Wrist depth, object pixel masks and the object's pixel centre per pose."""
    profile = GripperProfile.load(gripper_profile_path(condition.gripper))
    sim = PandaSim(
        profile,
        SimConfig(wrist_rgb=False, scene=SceneConfig(object=condition.object, randomize_object=True)),
    )
    depths, centres = [], []
    try:
        wrist = sim.cameras["wrist"]
        for seed in range(first_seed, first_seed + poses):
            sim.reset(seed)
            _hold_over_object(sim, condition.tcp_height_m)
            geom_ids, _ = wrist.render(sim.data, segmentation=True)
            on_object = np.isin(geom_ids, sim.cell.object_geom_ids)
            depths.append(sim.observe().wrist_depth)
            centres.append(np.argwhere(on_object).mean(axis=0) if on_object.any() else None)
    finally:
        sim.close()
    return np.stack(depths), centres


def measure(
    grasp: GraspPredictor, conditions: tuple[Condition, ...] = PAPER_CONDITIONS, poses: int = 5
) -> tuple[list[ConditionResult], dict]:
    """Per condition its figures, and the maps of its first pose (for the figure)."""
    pooled, results, first_maps = [], [], {}
    for c in conditions:
        depths, centres = render_condition(c, poses)
        quality = grasp.quality(depths)
        star = gstar(quality)
        offsets = []
        for s, centre in zip(star, centres, strict=True):
            if s.any() and centre is not None:
                offsets.append(float(np.linalg.norm(np.argwhere(s > 0).mean(axis=0) - centre)))
        pooled.append((histogram(quality.ravel()), histogram(star.ravel())))
        first_maps[c.name] = (depths[0], quality[0], star[0])
        results.append(
            dict(
                name=c.name,
                poses=poses,
                gstar_present_pct=100.0 * float(np.mean([s.any() for s in star])),
                mean_pixels_above_07=float(np.mean([(q >= 0.7).sum() for q in quality])),
                mean_disk_offset_px=float(np.mean(offsets)) if offsets else None,
            )
        )
    ref_raw, ref_star = pooled[0]
    out = []
    for r, (raw, star) in zip(results, pooled, strict=True):
        kl_raw = None if raw is None or ref_raw is None else kl_divergence(raw, ref_raw)
        kl_star = None if star is None or ref_star is None else kl_divergence(star, ref_star)
        out.append(ConditionResult(kl_raw=kl_raw, kl_gstar=kl_star, **r))
    return out, first_maps


def figure(results: list[ConditionResult], maps: dict, path: Path) -> Path:
    """Depth, raw quality and G* of each condition's first pose, one column per condition."""
    from gadp_stack.experiments.plots import pyplot, save

    plt = pyplot()
    fig, axes = plt.subplots(3, len(results), figsize=(2.2 * len(results), 5.4), squeeze=False)
    for col, r in enumerate(results):
        depth, quality, star = maps[r.name]
        for row, (image, label) in enumerate(((depth, "depth"), (quality, "GG-CNN quality"), (star, "G*"))):
            ax = axes[row][col]
            ax.imshow(image, cmap="viridis", vmin=None if row == 0 else 0.0, vmax=None if row == 0 else 1.0)
            ax.set_xticks([])
            ax.set_yticks([])
            if col == 0:
                ax.set_ylabel(label, fontsize="small")
        axes[0][col].set_title(r.name, fontsize="small")
    return save(fig, path)


def as_json(results: list[ConditionResult]) -> list[dict]:
    return [asdict(r) for r in results]
