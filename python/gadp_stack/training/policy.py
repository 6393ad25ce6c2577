"""`gadp train`: trains the policy on a `gadp collect` dataset (CPU here, a GPU when present),
with a progress bar and the loss, EMA weights, checkpoints, and resume."""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diffusers.training_utils import EMAModel
from rich.progress import Progress

from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.paths import GGCNN_WEIGHTS
from gadp_stack.policy.checkpoint import save_policy
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.policy.policy import GADPPolicy, draw_noise
from gadp_stack.progress import training_columns
from gadp_stack.torch_runtime import torch
from gadp_stack.training import distributed
from gadp_stack.training.distributed import BatchLoss, DistributedError, Ranks
from gadp_stack.training.policy_data import (
    DemoDataset,
    frame_keys,
    open_training_data,
    provenance,
    shift_clouds,
)

WARMUP_FRACTION = 0.05
# An unfinished run saves its state this often (steps), and at its end.
STATE_EVERY_STEPS = 500


class TrainingRefused(Exception):
    """A run that cannot start as asked: a dataset missing or of another format, too few samples,
    a finished checkpoint at `out`, or another run's saved state there."""


@dataclass(frozen=True)
class TrainConfig:
    """One training run as `gadp train` asks for it; validated at construction (a bad value is
    refused with `TrainingRefused`, naming the option). On a CUDA device with `mixed_precision`
    the forward pass runs in bfloat16 autocast. `fresh` discards a saved state and replaces a
    finished checkpoint at `out`."""

    data: tuple[Path, ...]
    out: Path
    steps: int
    batch: int
    lr: float
    seed: int
    command: str  # recorded in the checkpoint
    mixed_precision: bool = True
    fresh: bool = False

    def __post_init__(self) -> None:
        if not self.data:
            raise TrainingRefused("--data: at least one dataset is needed")
        if self.steps < 1:
            raise TrainingRefused(f"--steps {self.steps}: expected at least 1")
        if self.batch < 1:
            raise TrainingRefused(f"--batch {self.batch}: expected at least 1")
        if not (math.isfinite(self.lr) and self.lr > 0.0):
            raise TrainingRefused(f"--lr {self.lr}: expected a positive learning rate")

    @property
    def state_file(self) -> Path:
        """Where the unfinished run keeps its state (every `STATE_EVERY_STEPS`)."""
        return self.out.with_suffix(".train-state.pt")

    def identity(self, policy_cfg: PolicyConfig, samples: int) -> dict:
        """What makes a saved state this run's: only the same run resumes from it."""
        return {
            "config": policy_cfg.to_json(),
            "data": [str(Path(p).resolve()) for p in self.data],
            "samples": samples,
            "steps": self.steps,
            "batch": self.batch,
            "lr": self.lr,
            "seed": self.seed,
        }


def _check_can_start(run: TrainConfig, cfg: PolicyConfig, ranks: Ranks) -> None:
    """Refuses to replace a finished checkpoint unless `fresh`, and any dataset that cannot be
    opened or lacks what a `cfg` policy trains on (every one is checked before any is loaded); then
    the main rank discards the state when `fresh`."""
    if run.out.exists() and not run.state_file.exists() and not run.fresh:
        raise TrainingRefused(
            f"{run.out} exists and no unfinished run of it ({run.state_file.name}) is there to resume; "
            "pass another --out, or --overwrite to replace it"
        )
    try:
        for path in run.data:
            open_training_data(path, frame_keys(cfg), read_frames=False)
    except ValueError as e:
        raise TrainingRefused(str(e)) from e
    if run.fresh and ranks.main:
        run.state_file.unlink(missing_ok=True)


@dataclass
class _Trainer:
    """The optimised parts of a run, saved together and resumed together."""

    policy: GADPPolicy
    opt: torch.optim.Optimizer
    sched: torch.optim.lr_scheduler.LambdaLR
    ema: EMAModel

    @staticmethod
    def for_policy(policy: GADPPolicy, run: TrainConfig) -> _Trainer:
        opt = torch.optim.AdamW(policy.parameters(), lr=run.lr, betas=(0.95, 0.999), weight_decay=1e-6)
        warmup = max(1, int(WARMUP_FRACTION * run.steps))
        sched = torch.optim.lr_scheduler.LambdaLR(
            opt,
            lambda s: min(1.0, (s + 1) / warmup) * 0.5 * (1 + math.cos(math.pi * min(1.0, s / run.steps))),
        )
        ema = EMAModel(policy.parameters(), power=0.75, decay=0.9999, use_ema_warmup=True)
        return _Trainer(policy, opt, sched, ema)

    def resume(self, state_file: Path, identity: dict, device: torch.device) -> int:
        """The step the run's saved state reached (0 without one); refuses another run's state."""
        if not state_file.exists():
            return 0
        saved = torch.load(state_file, map_location=device, weights_only=False)
        if saved.get("run") != identity:
            raise TrainingRefused(
                f"{state_file} belongs to another run (config, data, steps, batch, lr or seed differ); "
                "`gadp train --overwrite` starts afresh"
            )
        self.policy.load_state_dict(saved["policy"])
        self.opt.load_state_dict(saved["opt"])
        self.sched.load_state_dict(saved["sched"])
        self.ema.load_state_dict(saved["ema"])
        return saved["step"]

    def save(self, state_file: Path, identity: dict, step: int) -> None:
        tmp = state_file.with_suffix(".tmp")
        torch.save(
            {
                "policy": self.policy.state_dict(),
                "opt": self.opt.state_dict(),
                "sched": self.sched.state_dict(),
                "ema": self.ema.state_dict(),
                "step": step,
                "run": identity,
            },
            tmp,
        )
        os.replace(tmp, state_file)  # a crash mid-write never leaves a broken state


def train(cfg: PolicyConfig, run: TrainConfig, device: torch.device | None = None) -> dict:
    """Trains on the successful episodes of the `run.data` datasets; the checkpoint's record
    lists their seeds, objects, grippers and start poses (`gadp eval` refuses those seeds). On the
    CPU everything is float32; on CUDA with `run.mixed_precision` the forward pass runs in bfloat16
    autocast (the weights and the optimizer stay float32). A run resumes from the state it saves
    beside `run.out` every `STATE_EVERY_STEPS` steps (only the same run); `run.fresh` discards that
    state instead. A finished run removes its state, so a checkpoint at `out` without one is
    finished: it is replaced only when `fresh` (the default `out` of `gadp train` is the shipped
    checkpoint). Under torchrun it trains data-parallel (`training/distributed.py`)."""
    ranks = distributed.from_environment()
    try:
        ranks.rows(run.batch)
    except DistributedError as e:
        raise TrainingRefused(str(e)) from e
    try:
        device = distributed.rank_device(ranks, device or torch.device("cpu"))
    except DistributedError as e:
        raise TrainingRefused(str(e)) from e
    distributed.start(ranks, device)
    try:
        return _train(cfg, run, device, ranks)
    finally:
        distributed.stop(ranks)


def _train(cfg: PolicyConfig, run: TrainConfig, device: torch.device, ranks: Ranks) -> dict:
    _check_can_start(run, cfg, ranks)
    distributed.barrier(ranks)  # the main rank has discarded a state it was told to
    torch.manual_seed(run.seed)
    np.random.seed(run.seed)
    autocast = device.type == "cuda" and run.mixed_precision
    pipeline = ObservationPipeline(cfg, GraspPredictor(GGCNN_WEIGHTS) if cfg.use_gstar else None)
    # The main rank computes and caches G* beside the datasets; the others then read the cache.
    if ranks.main:
        dataset = _load(run, cfg, pipeline)
    distributed.barrier(ranks)
    if not ranks.main:
        dataset = _load(run, cfg, pipeline)
    if len(dataset) < run.batch:
        raise TrainingRefused(
            f"{list(run.data)}: {len(dataset)} training samples, fewer than one batch of {run.batch}"
        )
    policy = GADPPolicy(cfg)
    policy.state_norm.fit(dataset.state[dataset.rows].numpy())
    policy.action_norm.fit(dataset.action[dataset.rows].numpy())
    policy.to(device)
    trainer = _Trainer.for_policy(policy, run)
    identity = run.identity(cfg, len(dataset))
    step = trainer.resume(run.state_file, identity, device)
    if not distributed.same_on_every_rank(ranks, step):
        raise TrainingRefused(
            f"rank {ranks.rank} resumes {run.state_file} at step {step}, another rank elsewhere: every "
            "host must see the same --out folder (shared storage)"
        )
    t0 = time.time()
    losses = _optimise(trainer, dataset, run, (step, identity), (device, autocast), ranks)
    record = {
        "command": run.command,
        "data": [str(p) for p in run.data],
        "training_data": dataset.provenance,
        "episodes_samples": len(dataset),
        "steps": run.steps,
        "batch": run.batch,
        "lr": run.lr,
        "seed": run.seed,
        "final_loss_mean_last_100": float(np.mean(losses[-100:])) if losses else None,
        "train_seconds_this_run": round(time.time() - t0, 1),
        "device": str(device),
        "ranks": ranks.world,
        # The rows `_optimise` loads per step on each rank.
        "batch_per_rank": len(range(run.batch)[ranks.rows(run.batch)]),
        "mixed_precision": "bfloat16 autocast" if autocast else "off",
        "torch": torch.__version__,
    }
    trainer.ema.copy_to(policy.parameters())
    if ranks.main:
        save_policy(policy.cpu(), run.out, record)
        run.out.with_suffix(".json").write_text(
            json.dumps({"config": json.loads(cfg.to_json()), "record": record}, indent=2) + "\n"
        )
        run.state_file.unlink(missing_ok=True)
    distributed.barrier(ranks)
    return record


def _load(run: TrainConfig, cfg: PolicyConfig, pipeline: ObservationPipeline) -> DemoDataset:
    try:
        return DemoDataset(list(run.data), cfg, pipeline)
    except ValueError as e:  # data it cannot train on as asked (too few points, LeRobot failing on a frame)
        raise TrainingRefused(str(e)) from e


def _optimise(
    trainer: _Trainer,
    dataset: DemoDataset,
    run: TrainConfig,
    start: tuple[int, dict],
    where: tuple[torch.device, bool],
    ranks: Ranks,
) -> list[float]:
    """Steps from `start = (step, identity)` to `run.steps` on `where = (device, autocast)`, saving
    the state every `STATE_EVERY_STEPS` and at the end; returns this session's losses (of the
    global batch). Each rank loads its rows of the global batch (`Ranks.rows`) and draws the whole
    global batch's cloud shifts and noise, keeping its rows, so that any number of ranks trains
    alike."""
    step, identity = start
    device, autocast = where
    policy, cfg = trainer.policy, trainer.policy.cfg
    rows = ranks.rows(run.batch)
    model = BatchLoss(policy)
    if ranks.distributed:
        ids = [device.index] if device.type == "cuda" else None
        model = torch.nn.parallel.DistributedDataParallel(model, device_ids=ids)
    loader_gen = torch.Generator().manual_seed(run.seed + step)
    augment_gen = torch.Generator().manual_seed(run.seed + 1 + step)
    losses: list[float] = []
    with Progress(*training_columns(), disable=not ranks.main) as progress:
        task = progress.add_task("train policy", total=run.steps, completed=step, loss="")
        while step < run.steps:
            order = torch.randperm(len(dataset), generator=loader_gen)
            for k in range(0, len(order) - run.batch + 1, run.batch):
                mine = {key: v.to(device) for key, v in dataset.batch(order[k : k + run.batch][rows]).items()}
                if cfg.cloud_shift_m > 0:
                    # The global batch's shifts, drawn in one call as one process draws them.
                    zero = mine["points"].new_zeros((run.batch, *mine["points"].shape[1:]))
                    mine["points"] = mine["points"] + shift_clouds(zero, cfg.cloud_shift_m, augment_gen)[rows]
                global_actions = mine["action"].new_zeros((run.batch, *mine["action"].shape[1:]))
                noise, t = draw_noise(global_actions, cfg.train_timesteps)
                with torch.autocast("cuda", dtype=torch.bfloat16, enabled=autocast):
                    loss = model(mine, noise[rows], t[rows])
                trainer.opt.zero_grad()
                loss.backward()
                trainer.opt.step()
                trainer.sched.step()
                trainer.ema.step(policy.parameters())
                step += 1
                losses.append(distributed.mean_over_ranks(ranks, loss))
                progress.update(task, completed=step, loss=f"loss {np.mean(losses[-50:]):.4f}")
                if ranks.main and (step % STATE_EVERY_STEPS == 0 or step == run.steps):
                    trainer.save(run.state_file, identity, step)
                if step >= run.steps:
                    break
    return losses


def export_checkpoint(state_file: Path, out: Path, command: str) -> dict:
    """Writes the EMA weights of an unfinished run's last saved state (`*.train-state.pt`, every
    `STATE_EVERY_STEPS`) as a checkpoint, recording the step it stopped at."""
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
