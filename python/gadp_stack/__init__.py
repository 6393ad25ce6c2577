"""gadp-stack: one diffusion policy, trained with a base gripper, driving other two-finger grippers.

The real-time core (gripper profiles, mapping, safety projection, action-chunk scheduler) is the
Rust extension module :mod:`gadp_stack.core`.
"""

import os

# Headless rendering through Mesa's EGL; MuJoCo reads this when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from gadp_stack import core  # noqa: E402
from gadp_stack.core import (  # noqa: E402
    ActionScheduler,
    GadpError,
    GripperMapping,
    GripperProfile,
    ProfileError,
    ProjectionError,
    Projector,
    SafetyConstraints,
    SchedulerError,
    project_chunk,
)

__all__ = [
    "ActionScheduler",
    "GadpError",
    "GripperMapping",
    "GripperProfile",
    "ProfileError",
    "ProjectionError",
    "Projector",
    "SafetyConstraints",
    "SchedulerError",
    "core",
    "project_chunk",
]
