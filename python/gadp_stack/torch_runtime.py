"""Import torch through this module in code that also renders with MuJoCo.

Triton (imported lazily by torch's dynamo, e.g. when an optimizer is built) segfaults when it is
first imported after Mesa's EGL context exists; importing it here, before any rendering, avoids
that.
"""

import torch
import torch._dynamo  # noqa: F401  (loads Triton now, before any EGL context)

__all__ = ["torch"]
