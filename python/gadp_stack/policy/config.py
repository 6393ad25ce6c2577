"""Policy configuration, validated at construction. Two presets of sizes: `paper` (the reference's)
and `cpu` (smaller encoders that train on this machine's two cores in well under an hour). The
methods of the paper's comparison are choices of inputs on top of a preset (`METHODS`): the same
encoders, UNet and training code, so a baseline is never a second code base."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

from gadp_stack.core import ACTION_DIM, EPS_SAFE_DEFAULT_M, PROJECTION_MODES
from gadp_stack.paths import REPO_ROOT

# What the policy reads from the wrist camera: G* (ours), the RGB image (the paper's "ours w/o
# G*" and DP), or nothing (DP3: the fixed camera's point cloud and the proprio only).
WRIST_INPUTS = {"gstar": 1, "rgb": 3, "none": 0}  # -> image channels
# What it reads from the fixed camera besides the point cloud: its RGB image (DP) or nothing.
FRONT_INPUTS = {"none": 0, "rgb": 3}
MAP_POOLS = ("avg", "spatial_softmax")
MAX_CLOUD_SHIFT_M = 0.1  # beyond it the cloud would no longer say which half of the region holds the object


@dataclass(frozen=True)
class ProjectionConfig:
    enabled: bool = True
    mode: str = "joint"
    # Project after each of the last K denoising steps: the paper projects in the final ones
    # (k <= 2), so that a denoising step follows a projection; each projection costs about half
    # a millisecond per chunk here.
    last_k_steps: int = 2
    eps_safe_m: float = EPS_SAFE_DEFAULT_M
    table_z_m: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in PROJECTION_MODES:
            raise ValueError(f"projection.mode = {self.mode!r}: expected one of {PROJECTION_MODES}")
        if not (1 <= self.last_k_steps <= 10):
            raise ValueError(f"projection.last_k_steps = {self.last_k_steps}: expected 1..10")


# Each method's inputs and switches (the paper's Table II rows; DP3 and "ours w/o G*" trained on
# the same G0 demonstrations). Ablations of ours (`gadp eval --ablation`) switch these off at
# evaluation time instead; a baseline runs as it was trained.
METHODS: dict[str, dict] = {
    "ours": {},
    "ours-no-gstar": {"wrist_input": "rgb"},
    "dp3": {"wrist_input": "none", "use_mapping": False, "projection": ProjectionConfig(enabled=False)},
    # Diffusion Policy as the paper ran it: two RGB views (fixed and wrist camera), no point cloud,
    # each view's encoder pooled by a spatial softmax (Chi et al. 2023, section IV-B).
    "dp": {
        "map_pool": "spatial_softmax",
        "wrist_input": "rgb",
        "front_input": "rgb",
        "point_input": False,
        "use_mapping": False,
        "projection": ProjectionConfig(enabled=False),
    },
}
METHOD_NAMES = tuple(METHODS)


@dataclass(frozen=True)
class PolicyConfig:
    horizon: int = 4
    n_obs_steps: int = 2
    n_action_steps: int = 3
    action_dim: int = ACTION_DIM
    state_dim: int = 7
    point_count: int = 512
    map_size: int = 84
    map_encoder: str = "small_cnn"  # small_cnn | resnet18
    # How the image encoders (wrist, and DP's fixed camera) pool their last feature map: "avg"
    # (global average, the checkpoints made before this field) or "spatial_softmax" (keeps where
    # a feature is).
    map_pool: str = "avg"
    # Training only: shift each sample's point clouds by a uniform random x, y offset of up to this
    # much, so that the cloud locates the object only roughly and the wrist input (G*) must do
    # the last centimetres: the cloud's shape is the object's, which G* is meant to abstract.
    cloud_shift_m: float = 0.0
    method: str = "ours"
    wrist_input: str = "gstar"
    front_input: str = "none"
    point_input: bool = True  # reads the fixed camera's point cloud
    use_mapping: bool = True
    # Read the point cloud with the robot's own points removed (the arm and the mounted gripper,
    # which differs from G0's, are then out of the policy's view).
    self_filter: bool = False
    point_dims: tuple[int, ...] = (64, 128, 256)
    point_feature: int = 256
    state_dims: tuple[int, ...] = (64, 64)
    map_feature: int = 64
    down_dims: tuple[int, ...] = (64, 128, 256)
    kernel_size: int = 5
    n_groups: int = 8
    step_embed_dim: int = 128
    train_timesteps: int = 100
    inference_steps: int = 10
    projection: ProjectionConfig = field(default_factory=ProjectionConfig)

    def __post_init__(self) -> None:
        if not (1 <= self.n_obs_steps <= self.horizon):
            raise ValueError(f"n_obs_steps = {self.n_obs_steps}: expected 1..horizon ({self.horizon})")
        if not (1 <= self.n_action_steps <= self.horizon - self.n_obs_steps + 1):
            raise ValueError(f"n_action_steps = {self.n_action_steps}: expected 1..horizon - n_obs_steps + 1")
        if self.horizon % (2 ** (len(self.down_dims) - 1)):
            raise ValueError(f"horizon = {self.horizon}: must be divisible by 2^(len(down_dims) - 1)")
        if self.method not in METHOD_NAMES:
            raise ValueError(f"method = {self.method!r}: expected one of {METHOD_NAMES}")
        if self.wrist_input not in WRIST_INPUTS:
            raise ValueError(f"wrist_input = {self.wrist_input!r}: expected one of {tuple(WRIST_INPUTS)}")
        if self.front_input not in FRONT_INPUTS:
            raise ValueError(f"front_input = {self.front_input!r}: expected one of {tuple(FRONT_INPUTS)}")
        if not (self.point_input or self.wrist_channels or self.front_channels):
            raise ValueError(
                "point_input = False with no camera image: the policy would read the proprio only"
            )
        if self.map_encoder not in ("small_cnn", "resnet18"):
            raise ValueError(f"map_encoder = {self.map_encoder!r}: expected small_cnn or resnet18")
        if self.map_pool not in MAP_POOLS:
            raise ValueError(f"map_pool = {self.map_pool!r}: expected one of {MAP_POOLS}")
        if not (0.0 <= self.cloud_shift_m <= MAX_CLOUD_SHIFT_M):
            raise ValueError(f"cloud_shift_m = {self.cloud_shift_m}: expected 0..{MAX_CLOUD_SHIFT_M}")
        if not (16 <= self.point_count <= 4096):
            raise ValueError(f"point_count = {self.point_count}: expected 16..4096")
        if not (1 <= self.inference_steps <= self.train_timesteps):
            raise ValueError(f"inference_steps = {self.inference_steps}: expected 1..train_timesteps")

    @property
    def use_gstar(self) -> bool:
        return self.wrist_input == "gstar"

    @property
    def wrist_channels(self) -> int:
        """Channels of the wrist image the policy reads (0: it reads none)."""
        return WRIST_INPUTS[self.wrist_input]

    @property
    def front_channels(self) -> int:
        """Channels of the fixed camera's image the policy reads (0: it reads none)."""
        return FRONT_INPUTS[self.front_input]

    @property
    def map_channels(self) -> int:
        """Channels of the image tensor the policy reads: the wrist view's, then the fixed view's
        (each view has an encoder of its own)."""
        return self.wrist_channels + self.front_channels

    @property
    def action_start(self) -> int:
        """Index in the predicted chunk of the first action to execute (the current step)."""
        return self.n_obs_steps - 1

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> PolicyConfig:
        raw = json.loads(text)
        raw["projection"] = ProjectionConfig(**raw.get("projection", {}))
        if "use_gstar" in raw:  # checkpoints written before the methods: G* or wrist RGB
            raw["wrist_input"] = "gstar" if raw.pop("use_gstar") else "rgb"
        for key in ("point_dims", "state_dims", "down_dims"):
            if key in raw:
                raw[key] = tuple(raw[key])
        return cls(**raw)


# Both pool the wrist image with a spatial softmax: with average pooling the policy read little of
# where G*'s disk lay and aimed for the banana as for the block (the README's "Results" compares
# the two checkpoints on the same seeds).
PRESETS = {
    "cpu": PolicyConfig(map_pool="spatial_softmax"),
    "paper": PolicyConfig(
        point_count=2048, map_encoder="resnet18", map_pool="spatial_softmax", down_dims=(128, 256, 384)
    ),
}


def method_config(method: str, preset: str = "cpu") -> PolicyConfig:
    """A preset's sizes with a method's inputs."""
    if method not in METHODS:
        raise ValueError(f"method {method!r}: expected one of {METHOD_NAMES}")
    return dataclasses.replace(PRESETS[preset], method=method, **METHODS[method])


def shipped_checkpoint(method: str) -> Path:
    """Where a method's shipped checkpoint lives (ours keeps its historical name)."""
    return REPO_ROOT / "models" / "policy" / f"{'cpu' if method == 'ours' else method}.safetensors"
