"""Where the project's configuration files live (the package is installed editable from the repo)."""

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
GRIPPER_DIR = REPO_ROOT / "configs" / "grippers"
SCHEMA_DIR = REPO_ROOT / "configs" / "schema"
PROFILE_SCHEMA = SCHEMA_DIR / "gripper-profile.schema.json"
CELL_SCHEMA = SCHEMA_DIR / "cell-profile.schema.json"
CELL_DIR = REPO_ROOT / "configs" / "cells"
# The cell the demonstrations were recorded in: every command's default.
DEFAULT_CELL = CELL_DIR / "panda.yaml"
LAUNCH_SCHEMA = SCHEMA_DIR / "launch-profile.schema.json"
OBJECT_SCHEMA = SCHEMA_DIR / "object-profile.schema.json"
OBJECT_DIR = REPO_ROOT / "configs" / "objects"
PROFILE_DIR = REPO_ROOT / "configs" / "profiles"
BASE_GRIPPER = GRIPPER_DIR / "G0.yaml"
GGCNN_WEIGHTS = REPO_ROOT / "models" / "ggcnn" / "ggcnn.safetensors"


def gripper_profile_path(name_or_path: str) -> Path:
    """A gripper name (``G3``) resolves under ``configs/grippers/``; anything else is a path."""
    candidate = GRIPPER_DIR / f"{name_or_path}.yaml"
    if "/" not in name_or_path and not name_or_path.endswith((".yaml", ".yml")) and candidate.exists():
        return candidate
    return Path(name_or_path)


def object_profile_path(name_or_path: str) -> Path:
    """An object name (``banana``) resolves under ``configs/objects/``; anything else is a path."""
    candidate = OBJECT_DIR / f"{name_or_path}.yaml"
    if "/" not in name_or_path and not name_or_path.endswith((".yaml", ".yml")) and candidate.exists():
        return candidate
    return Path(name_or_path)


def cell_profile_path(name_or_path: str) -> Path:
    """A cell name (``panda``) resolves under ``configs/cells/``; anything else is a path."""
    candidate = CELL_DIR / f"{name_or_path}.yaml"
    if "/" not in name_or_path and not name_or_path.endswith((".yaml", ".yml")) and candidate.exists():
        return candidate
    return Path(name_or_path)
