"""Shared fixtures of the Python test suite."""

import os
from pathlib import Path

# Headless rendering; set before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "grippers"


def expected_field(path: Path) -> str:
    """The field an invalid fixture must be refused for (its `# expect-field:` header)."""
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect-field: "), f"{path} lacks its header"
    return first.removeprefix("# expect-field: ")


@pytest.fixture(scope="session")
def profiles() -> dict[str, GripperProfile]:
    return {p.stem: GripperProfile.load(p) for p in sorted(GRIPPER_DIR.glob("G*.yaml"))}
