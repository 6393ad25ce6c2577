"""The gripper-agnostic diffusion policy: Simple-DP3-style multi-modal policy, DDIM denoising with
the Rust safety projection inside the loop, and closed-loop rollouts in a cell."""
