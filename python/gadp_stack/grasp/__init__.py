"""The gripper-agnostic grasp probability map: GG-CNN on depth, then the paper's G* filter."""
