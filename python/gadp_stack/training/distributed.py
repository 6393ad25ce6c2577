"""Data-parallel training under torchrun: `torchrun --nproc_per_node N -m gadp_stack.cli train ...`
runs N ranks of `gadp train`, each on its slice of every global batch, with PyTorch's
DistributedDataParallel averaging the gradients (gloo on the CPU, NCCL on CUDA; rank r takes GPU
LOCAL_RANK). Every rank draws the whole global batch's diffusion noise, timesteps and cloud shifts
from the same seeded generators and keeps its rows, so N ranks train the weights one process
trains on the same global batch, up to the order of the gradient sums. Rank 0 alone writes the
progress, the saved state and the checkpoint, so on several hosts `--out`'s folder and the
datasets must be on storage every host shares (a rank that finds another step to resume from is
refused). Without torchrun's variables: one process, as ever."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

from gadp_stack.torch_runtime import torch


class DistributedError(ValueError):
    """torchrun's variables are malformed, or a run cannot be split across the ranks as asked."""


@dataclass(frozen=True)
class Ranks:
    """This process's place among torchrun's ranks (one rank of one without torchrun)."""

    rank: int = 0
    world: int = 1
    local_rank: int = 0

    @property
    def main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world > 1

    def rows(self, global_batch: int) -> slice:
        """This rank's rows of a global batch of `global_batch` samples."""
        if global_batch % self.world:
            raise DistributedError(
                f"--batch {global_batch}: the global batch must split evenly over the {self.world} ranks"
            )
        local = global_batch // self.world
        return slice(self.rank * local, (self.rank + 1) * local)


def from_environment(env: Mapping[str, str] = os.environ) -> Ranks:
    """The ranks torchrun set (`RANK`, `WORLD_SIZE`, `LOCAL_RANK`); one rank without them."""
    if "WORLD_SIZE" not in env:
        return Ranks()
    try:
        ranks = Ranks(int(env["RANK"]), int(env["WORLD_SIZE"]), int(env.get("LOCAL_RANK", "0")))
    except (KeyError, ValueError) as e:
        raise DistributedError(f"torchrun's RANK / WORLD_SIZE / LOCAL_RANK are not integers: {e}") from e
    if not (ranks.world >= 1 and 0 <= ranks.rank < ranks.world and ranks.local_rank >= 0):
        raise DistributedError(f"rank {ranks.rank} of world size {ranks.world}: not a rank of that world")
    return ranks


def rank_device(ranks: Ranks, device: torch.device) -> torch.device:
    """Where this rank trains: CUDA ranks each take their local GPU, CPU ranks share the CPU. A
    numbered GPU is refused under torchrun, which gives each rank its own."""
    if ranks.distributed and device.type == "cuda":
        if device.index is not None:
            raise DistributedError(
                f"--device {device}: under torchrun each rank trains on its LOCAL_RANK's GPU; "
                "pass --device cuda"
            )
        return torch.device("cuda", ranks.local_rank)
    return device


def start(ranks: Ranks, device: torch.device) -> None:
    """Joins torchrun's process group (rendezvous from its environment): NCCL for CUDA, gloo else."""
    if ranks.distributed and not torch.distributed.is_initialized():
        backend = "nccl" if device.type == "cuda" else "gloo"
        if device.type == "cuda":
            torch.cuda.set_device(device)
        torch.distributed.init_process_group(backend=backend, rank=ranks.rank, world_size=ranks.world)


def barrier(ranks: Ranks) -> None:
    if ranks.distributed:
        torch.distributed.barrier()


def mean_over_ranks(ranks: Ranks, value: torch.Tensor) -> float:
    """The mean of a scalar over the ranks (the global batch's loss from the local ones)."""
    if not ranks.distributed:
        return float(value)
    total = value.detach().clone()
    torch.distributed.all_reduce(total)
    return float(total) / ranks.world


def same_on_every_rank(ranks: Ranks, value: int) -> bool:
    """Whether every rank holds the same integer (a resumed step: a rank on a host that does not
    share `--out`'s folder would start again from 0)."""
    if not ranks.distributed:
        return True
    low, high = torch.tensor([value]), torch.tensor([-value])
    torch.distributed.all_reduce(low, op=torch.distributed.ReduceOp.MIN)
    torch.distributed.all_reduce(high, op=torch.distributed.ReduceOp.MIN)
    return int(low) == value == -int(high)


def stop(ranks: Ranks) -> None:
    if ranks.distributed and torch.distributed.is_initialized():
        torch.distributed.destroy_process_group()


class BatchLoss(torch.nn.Module):
    """The policy's training loss as a module's forward, which DistributedDataParallel wraps (its
    gradient averaging hooks in through forward)."""

    def __init__(self, policy: torch.nn.Module) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, batch: dict, noise: torch.Tensor, timesteps: torch.Tensor) -> torch.Tensor:
        return self.policy.loss(batch, noise, timesteps)
