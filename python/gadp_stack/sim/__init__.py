"""MuJoCo emulation of the Franka Panda cell: swappable grippers built from profiles, cameras,
the pick-and-place scene, the scripted expert and the demonstration dataset."""

import os

# Headless rendering through Mesa's EGL; must be chosen before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
