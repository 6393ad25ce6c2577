"""`gadp train`: trains the policy on a `gadp collect` dataset (CPU here, a GPU when present),
with a progress bar and the loss, EMA weights, checkpoints, and resume."""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np
from diffusers.training_utils import EMAModel
from rich.progress import Progress

from gadp_stack.data.dataset import open_dataset
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.paths import GGCNN_WEIGHTS
from gadp_stack.policy.checkpoint import save_policy
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.policy.policy import GADPPolicy
from gadp_stack.progress import training_columns
from gadp_stack.torch_runtime import torch
from gadp_stack.training.policy_data import DemoDataset, provenance, shift_clouds

WARMUP_FRACTION = 0.05


class TrainingRefused(Exception):
    """A run that cannot start as asked: a dataset missing or of another format, too few samples,
    a finished checkpoint at `out`, or another run's saved state there."""


def train(
    cfg: PolicyConfig,
    data: list[Path],
    out: Path,
    steps: int,
    batch: int,
    lr: float,
    seed: int,
    command: str,
    device: torch.device | None = None,
    mixed_precision: bool = True,
    fresh: bool = False,
) -> dict:
    """Trains on the successful episodes of the `data` datasets; the checkpoint's record lists
    their seeds, objects, grippers and start poses (`gadp eval` refuses those seeds). On a CUDA
    `device` with `mixed_precision` the forward pass runs in bfloat16 autocast (the weights and
    the optimizer stay float32); on the CPU everything is float32. A run resumes from the state it
    saves beside `out` every 500 steps (only the same run); `fresh` discards that state instead. A
    finished run removes its state, so a checkpoint at `out` without one is finished: it is
    replaced only when `fresh` (the default `out` of `gadp train` is the shipped checkpoint)."""
    state_file = out.with_suffix(".train-state.pt")
    if out.exists() and not state_file.exists() and not fresh:
        raise TrainingRefused(
            f"{out} exists and no unfinished run of it ({state_file.name}) is there to resume; "
            "pass another --out, or --overwrite to replace it"
        )
    try:
        for path in data:  # every dataset is checked before any is loaded
            open_dataset(path)
    except ValueError as e:
        raise TrainingRefused(str(e)) from e
    if fresh:
        state_file.unlink(missing_ok=True)
    torch.manual_seed(seed)
    np.random.seed(seed)
    device = device or torch.device("cpu")
    autocast = device.type == "cuda" and mixed_precision
    pipeline = ObservationPipeline(cfg, GraspPredictor(GGCNN_WEIGHTS) if cfg.use_gstar else None)
    dataset = DemoDataset(data, cfg, pipeline)
    if len(dataset) < batch:
        raise TrainingRefused(f"{data}: {len(dataset)} training samples, fewer than one batch of {batch}")
    policy = GADPPolicy(cfg)
    policy.state_norm.fit(dataset.state[dataset.rows].numpy())
    policy.action_norm.fit(dataset.action[dataset.rows].numpy())
    policy.to(device)
    opt = torch.optim.AdamW(policy.parameters(), lr=lr, betas=(0.95, 0.999), weight_decay=1e-6)
    warmup = max(1, int(WARMUP_FRACTION * steps))
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / warmup) * 0.5 * (1 + math.cos(math.pi * min(1.0, s / steps)))
    )
    ema = EMAModel(policy.parameters(), power=0.75, decay=0.9999, use_ema_warmup=True)
    run = {
        "config": cfg.to_json(),
        "data": [str(Path(p).resolve()) for p in data],
        "samples": len(dataset),
        "steps": steps,
        "batch": batch,
        "lr": lr,
        "seed": seed,
    }
    step = 0
    if state_file.exists():  # resume, but only the same run
        saved = torch.load(state_file, map_location=device, weights_only=False)
        if saved.get("run") != run:
            raise TrainingRefused(
                f"{state_file} belongs to another run (config, data, steps, batch, lr or seed differ); "
                "`gadp train --overwrite` starts afresh"
            )
        policy.load_state_dict(saved["policy"])
        opt.load_state_dict(saved["opt"])
        sched.load_state_dict(saved["sched"])
        ema.load_state_dict(saved["ema"])
        step = saved["step"]
    loader_gen = torch.Generator().manual_seed(seed + step)
    augment_gen = torch.Generator().manual_seed(seed + 1 + step)
    columns = training_columns()
    t0, losses = time.time(), []
    with Progress(*columns) as progress:
        task = progress.add_task("train policy", total=steps, completed=step, loss="")
        while step < steps:
            order = torch.randperm(len(dataset), generator=loader_gen)
            for k in range(0, len(order) - batch + 1, batch):
                b = {key: v.to(device) for key, v in dataset.batch(order[k : k + batch]).items()}
                if cfg.cloud_shift_m > 0:
                    b["points"] = shift_clouds(b["points"], cfg.cloud_shift_m, augment_gen)
                with torch.autocast("cuda", dtype=torch.bfloat16, enabled=autocast):
                    loss = policy.loss(b)
                opt.zero_grad()
                loss.backward()
                opt.step()
                sched.step()
                ema.step(policy.parameters())
                step += 1
                losses.append(loss.item())
                progress.update(task, completed=step, loss=f"loss {np.mean(losses[-50:]):.4f}")
                if step % 500 == 0 or step == steps:
                    tmp = state_file.with_suffix(".tmp")
                    torch.save(
                        {
                            "policy": policy.state_dict(),
                            "opt": opt.state_dict(),
                            "sched": sched.state_dict(),
                            "ema": ema.state_dict(),
                            "step": step,
                            "run": run,
                        },
                        tmp,
                    )
                    os.replace(tmp, state_file)  # a crash mid-write never leaves a broken state
                if step >= steps:
                    break
    record = {
        "command": command,
        "data": [str(p) for p in data],
        "training_data": dataset.provenance,
        "episodes_samples": len(dataset),
        "steps": steps,
        "batch": batch,
        "lr": lr,
        "seed": seed,
        "final_loss_mean_last_100": float(np.mean(losses[-100:])) if losses else None,
        "train_seconds_this_run": round(time.time() - t0, 1),
        "device": str(device),
        "mixed_precision": "bfloat16 autocast" if autocast else "off",
        "torch": torch.__version__,
    }
    ema.copy_to(policy.parameters())
    save_policy(policy.cpu(), out, record)
    out.with_suffix(".json").write_text(
        json.dumps({"config": json.loads(cfg.to_json()), "record": record}, indent=2) + "\n"
    )
    state_file.unlink(missing_ok=True)
    return record


def export_checkpoint(state_file: Path, out: Path, command: str) -> dict:
    """Writes the EMA weights of an unfinished run's last saved state (`*.train-state.pt`, every
    500 steps) as a checkpoint, recording the step it stopped at."""
    saved = torch.load(state_file, map_location="cpu", weights_only=False)
    run = saved["run"]
    policy = GADPPolicy(PolicyConfig.from_json(run["config"]))
    policy.load_state_dict(saved["policy"])
    ema = EMAModel(policy.parameters(), power=0.75, decay=0.9999, use_ema_warmup=True)
    ema.load_state_dict(saved["ema"])
    ema.copy_to(policy.parameters())
    cfg = json.loads(run["config"])
    train_command = (
        f"gadp train --data {' '.join(run['data'])} --steps {run['steps']} --batch {run['batch']} "
        f"--lr {run['lr']} --seed {run['seed']}" + (" --self-filter" if cfg.get("self_filter") else "")
    )
    record = {
        "command": command,
        "train_command": train_command,
        "data": run["data"],
        "training_data": [provenance(Path(p)) for p in run["data"]],
        "episodes_samples": run["samples"],
        "steps": saved["step"],
        "steps_planned": run["steps"],
        "batch": run["batch"],
        "lr": run["lr"],
        "seed": run["seed"],
        "exported_from": str(state_file),
        "torch": torch.__version__,
    }
    save_policy(policy, out, record)
    out.with_suffix(".json").write_text(
        json.dumps({"config": json.loads(run["config"]), "record": record}, indent=2) + "\n"
    )
    return record
