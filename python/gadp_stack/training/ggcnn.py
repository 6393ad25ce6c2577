"""`gadp train-grasp`: trains GG-CNN on rendered depth images with analytic grasp labels and
writes the small weights file (safetensors) with a record of how it was made.

Training sees G0 only, on the block and procedural shapes (`data/grasp_labels.py`); the record holds
the held-out figures on that distribution and, measured separately, the transfer to every
shipped gripper on the block and on the banana (mounted only for these evaluation renders)."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path

from rich.progress import Progress

from gadp_stack.core import GripperProfile
from gadp_stack.data.grasp_labels import (
    EVAL_SEEDS,
    TRAIN_SEEDS,
    TRANSFER_OBJECTS,
    LabelledDepth,
    render_eval_set,
    render_training_set,
)
from gadp_stack.grasp.ggcnn import GGCNN, INFERENCE_BATCH, normalise_depth, save_weights
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.progress import training_columns
from gadp_stack.torch_runtime import torch

# Held-out in-distribution renders (G0, block and new shapes), as a share of `samples`.
HELD_OUT_FRACTION = 0.1
# Samples per (gripper, object) transfer set.
EVAL_SAMPLES_PER_SET = 50
QUALITY_THRESHOLD = 0.7  # G*'s threshold: the figures are precision and recall at it
# Graspable pixels are a few percent of an image: weight them up so the quality head does not
# collapse to "nothing is graspable".
POSITIVE_WEIGHT = 10.0


def weighted_mse(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    weight = 1.0 + POSITIVE_WEIGHT * target[:, :1]
    return (weight * (pred - target) ** 2).mean()


def _tensors(data: LabelledDepth) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.from_numpy(normalise_depth(data.depth))[:, None], torch.from_numpy(data.maps())


@torch.inference_mode()
def score(net: GGCNN, data: LabelledDepth) -> dict:
    """Pixel precision and recall of quality >= `QUALITY_THRESHOLD` against the labels, and the
    mean squared error of all four maps."""
    x, y = _tensors(data)
    pred = torch.cat([net(x[i : i + INFERENCE_BATCH]) for i in range(0, len(x), INFERENCE_BATCH)])
    truth = y[:, 0] > 0.5
    hit = pred[:, 0] >= QUALITY_THRESHOLD
    return {
        "samples": len(data),
        "mse": float(torch.nn.functional.mse_loss(pred, y)),
        "precision_q07": float((hit & truth).sum() / max(1, int(hit.sum()))),
        "recall_q07": float((hit & truth).sum() / max(1, int(truth.sum()))),
        "hits": int(hit.sum()),
        "true": int(truth.sum()),
        "true_hits": int((hit & truth).sum()),
    }


def _pooled(scores: list[dict]) -> dict:
    hits, true, both = (sum(s[k] for s in scores) for k in ("hits", "true", "true_hits"))
    return {"precision_q07": both / max(1, hits), "recall_q07": both / max(1, true)}


def _fit(data: LabelledDepth, epochs: int, batch: int, seed: int, progress: Progress) -> tuple[GGCNN, float]:
    """A GG-CNN trained on `data` (Adam, weighted MSE), in eval mode, and the seconds it took."""
    x, y = _tensors(data)
    net = GGCNN()
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    generator = torch.Generator().manual_seed(seed)
    steps = epochs * ((len(x) + batch - 1) // batch)
    t0 = time.time()
    task = progress.add_task("train GG-CNN", total=steps, loss="")
    for _ in range(epochs):
        order = torch.randperm(len(x), generator=generator)
        for i in range(0, len(x), batch):
            idx = order[i : i + batch]
            loss = weighted_mse(net(x[idx]), y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            progress.update(task, advance=1, loss=f"loss {loss.item():.4f}")
    net.eval()
    return net, time.time() - t0


def train(
    samples: int,
    epochs: int,
    batch: int,
    seed: int,
    out: Path,
    eval_samples: int = EVAL_SAMPLES_PER_SET,
    eval_grippers: Sequence[str] | None = None,
) -> dict:
    """Trains on `samples` G0 renders, checks on held-out renders of the same distribution and
    on `eval_samples` renders per shipped gripper (or `eval_grippers`) x object; writes `out`
    and its `.json` record."""
    torch.manual_seed(seed)
    if eval_grippers is None:
        eval_grippers = sorted(p.stem for p in GRIPPER_DIR.glob("G*.yaml"))
    profiles = [GripperProfile.load(GRIPPER_DIR / f"{name}.yaml") for name in eval_grippers]
    n_held_out = max(1, int(HELD_OUT_FRACTION * samples))
    with Progress(*training_columns()) as progress:
        t0 = time.time()
        task = progress.add_task("render training set", total=samples, loss="")
        data = render_training_set(samples, seed, on_sample=lambda: progress.advance(task))
        render_seconds = time.time() - t0
        net, train_seconds = _fit(data, epochs, batch, seed, progress)
        total = n_held_out + eval_samples * len(profiles) * len(TRANSFER_OBJECTS)
        task = progress.add_task("render evaluation sets", total=total, loss="")

        def advance() -> None:
            progress.advance(task)

        held_out = score(net, render_training_set(n_held_out, seed, held_out=True, on_sample=advance))
        transfer = {
            obj: {
                p.name: score(net, render_eval_set(eval_samples, seed, p, obj, on_sample=advance))
                for p in profiles
            }
            for obj in TRANSFER_OBJECTS
        }
    pooled = _pooled([s for per_gripper in transfer.values() for s in per_gripper.values()])
    command = (
        f"gadp train-grasp --samples {samples} --epochs {epochs} --batch {batch} --seed {seed} --out {out}"
    )
    record = {
        "command": command,
        "samples": samples,
        "epochs": epochs,
        "batch": batch,
        "seed": seed,
        "train_grippers": sorted(set(data.gripper)),
        "train_objects": list(dict.fromkeys(data.object)),  # first-seen order: block, then the shape kinds
        "train_shapes": len(data.shapes),
        "train_reset_seed_range": list(TRAIN_SEEDS),
        "eval_reset_seed_range": list(EVAL_SEEDS),  # [lo, hi)
        "held_out": "G0, block and procedural shapes not trained on, evaluation seeds",
        "held_out_samples": held_out["samples"],
        "held_out_mse": held_out["mse"],
        "held_out_precision_q07": held_out["precision_q07"],
        "held_out_recall_q07": held_out["recall_q07"],
        "transfer_samples_per_set": eval_samples,
        # Per object, per mounted gripper: precision and recall at quality 0.7 (pixels pooled).
        "transfer": {
            obj: {
                g: {k: s[k] for k in ("precision_q07", "recall_q07", "mse")} for g, s in per_gripper.items()
            }
            for obj, per_gripper in transfer.items()
        },
        "transfer_pooled_precision_q07": pooled["precision_q07"],
        "transfer_pooled_recall_q07": pooled["recall_q07"],
        "render_seconds": round(render_seconds, 1),
        "train_seconds": round(train_seconds, 1),
        "torch": torch.__version__,
    }
    save_weights(net, out)
    out.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    return record
