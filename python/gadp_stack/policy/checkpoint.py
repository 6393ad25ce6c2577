"""Policy checkpoints: EMA weights (and normalisers) as safetensors with the full config in its
metadata, so that a checkpoint never loads into a model of another shape silently.

Reading a checkpoint's config or record reads the file's header alone and imports neither torch
nor the networks (`gadp run` checks the checkpoint before it starts a node); saving and loading
the weights import them."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from safetensors import SafetensorError, safe_open

from gadp_stack.policy.config import PolicyConfig

if TYPE_CHECKING:
    from gadp_stack.policy.policy import GADPPolicy


class CheckpointError(ValueError):
    """A checkpoint that does not fit the requested configuration, or is not a policy."""


def _stored(key: str, value):
    """Network weights are stored as float16 (half the size, small enough for git); the
    normalisers stay float32, their offsets and scales set the action units."""
    if value.is_floating_point() and "_norm." not in key:
        return value.detach().half().contiguous()
    return value.detach().contiguous()


def save_policy(policy: GADPPolicy, path: Path, record: dict) -> None:
    from safetensors.torch import save_file

    path.parent.mkdir(parents=True, exist_ok=True)
    tensors = {k: _stored(k, v) for k, v in policy.state_dict().items()}
    save_file(tensors, str(path), metadata={"config": policy.cfg.to_json(), "record": json.dumps(record)})


def _metadata(path: Path) -> dict:
    try:
        with safe_open(str(path), framework="numpy") as f:  # the header only: no torch
            return f.metadata() or {}
    except (SafetensorError, OSError) as e:
        raise CheckpointError(f"{path}: not a readable safetensors file ({e})") from None


def read_record(path: Path) -> dict:
    return json.loads(_metadata(path).get("record", "{}"))


def read_config(path: Path) -> PolicyConfig:
    meta = _metadata(path)
    if "config" not in meta:
        raise CheckpointError(f"{path}: no policy config in its metadata: not a gadp policy checkpoint")
    return PolicyConfig.from_json(meta["config"])


def load_policy(path: Path, expect: PolicyConfig | None = None) -> GADPPolicy:
    """Loads a checkpoint; with `expect`, refuses one whose config differs, naming the fields."""
    cfg = read_config(path)
    if expect is not None and expect != cfg:
        saved, wanted = json.loads(cfg.to_json()), json.loads(expect.to_json())
        diff = {k: (saved.get(k), wanted.get(k)) for k in wanted if saved.get(k) != wanted.get(k)}
        raise CheckpointError(f"{path}: config mismatch (field: checkpoint vs requested): {diff}")
    from gadp_stack.policy.policy import GADPPolicy

    policy = GADPPolicy(cfg)
    with safe_open(str(path), framework="pt") as f:
        state = {}
        for key in f.keys():
            tensor = f.get_tensor(key)
            state[key] = tensor.float() if tensor.is_floating_point() else tensor
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as e:
        raise CheckpointError(f"{path}: weights do not fit the config: {e}") from e
    return policy.eval()
