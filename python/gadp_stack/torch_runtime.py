"""Import torch through this module in code that also renders with MuJoCo.

Triton (imported lazily by torch's dynamo, e.g. when an optimizer is built) segfaults when it is
first imported after Mesa's EGL context exists; importing it here, before any rendering, avoids
that.
"""

import torch
import torch._dynamo  # noqa: F401  (loads Triton now, before any EGL context)

__all__ = ["device", "torch"]


def device(name: str) -> torch.device:
    """`auto` (a CUDA device when one is present, else the CPU), `cpu`, `cuda` or `cuda:N`; a CUDA
    device this machine does not have is a ValueError naming it."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        chosen = torch.device(name)
    except RuntimeError as e:
        raise ValueError(f"--device {name!r}: expected auto, cpu, cuda or cuda:N") from e
    if chosen.type not in ("cpu", "cuda"):
        raise ValueError(f"--device {name!r}: expected auto, cpu, cuda or cuda:N")
    if chosen.type == "cuda" and not (
        torch.cuda.is_available() and (chosen.index or 0) < torch.cuda.device_count()
    ):
        raise ValueError(f"--device {name!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return chosen
