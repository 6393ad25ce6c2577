"""Training: the diffusion policy on demonstrations, and GG-CNN on rendered grasp labels. Both
write the checkpoints the product loads; neither is imported by the product at run time."""
