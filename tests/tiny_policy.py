"""A policy small enough to build and save in a test (G* input, the mapping on): for the code
paths that read a checkpoint's config, not its skill."""

from gadp_stack.policy.config import PolicyConfig

TINY = PolicyConfig(
    point_count=32,
    map_size=32,
    point_dims=(16, 32),
    point_feature=32,
    state_dims=(16,),
    map_feature=16,
    down_dims=(16, 32),
    step_embed_dim=16,
)
