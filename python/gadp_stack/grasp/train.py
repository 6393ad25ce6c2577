"""`gadp train-grasp`: trains GG-CNN on rendered depth images with analytic grasp labels and
writes the small weights file (safetensors) with a record of how it was made."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from gadp_stack.torch_runtime import torch
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from gadp_stack.grasp.ggcnn import GGCNN, normalise_depth, save_weights
from gadp_stack.grasp.labels import render_dataset

HELD_OUT_FRACTION = 0.1
# Graspable pixels are a few percent of an image: weight them up so the quality head does not
# collapse to "nothing is graspable".
POSITIVE_WEIGHT = 10.0


def weighted_mse(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    weight = 1.0 + POSITIVE_WEIGHT * target[:, :1]
    return (weight * (pred - target) ** 2).mean()


def train(samples: int, epochs: int, batch: int, seed: int, out: Path) -> dict:
    torch.manual_seed(seed)
    data = render_dataset(samples, seed)
    x = torch.from_numpy(normalise_depth(data["depth"]))[:, None]
    y = torch.from_numpy(np.stack([data["quality"], data["cos"], data["sin"], data["width"]], axis=1))
    n_val = max(1, int(HELD_OUT_FRACTION * samples))
    x_val, y_val, x, y = x[:n_val], y[:n_val], x[n_val:], y[n_val:]
    net = GGCNN()
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    generator = torch.Generator().manual_seed(seed)
    steps = epochs * ((len(x) + batch - 1) // batch)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[loss]}"), TimeRemainingColumn())
    t0 = time.time()
    with Progress(*columns) as progress:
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
    with torch.inference_mode():
        pred = net(x_val)
    truth = y_val[:, 0] > 0.5
    hit = pred[:, 0] >= 0.7
    record = {
        "command": f"gadp train-grasp --samples {samples} --epochs {epochs} --batch {batch} --seed {seed} --out {out}",
        "samples": samples, "epochs": epochs, "batch": batch, "seed": seed,
        "held_out_mse": float(torch.nn.functional.mse_loss(pred, y_val)),
        "held_out_precision_q07": float((hit & truth).sum() / max(1, hit.sum())),
        "held_out_recall_q07": float((hit & truth).sum() / max(1, truth.sum())),
        "train_seconds": round(time.time() - t0, 1), "torch": torch.__version__,
    }
    save_weights(net, out)
    out.with_suffix(".json").write_text(json.dumps(record, indent=2) + "\n")
    return record
