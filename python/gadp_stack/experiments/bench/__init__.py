"""Benchmarks, one module per subject: the projection, the policy's inference, the emulator and
the running stack. Speed is reported as ratios against a baseline measured in the same run."""
