"""MuJoCo emulation of the Franka Panda cell: swappable grippers built from profiles, cameras,
the pick-and-place scene and the scripted expert."""
