"""Light commands stay light: validating a launch profile, swapping a gripper, listing, checking
and printing profiles never import torch, diffusers or the emulator (mujoco, gadp_stack.sim). Each
runs in a fresh interpreter, which then reports what it imported."""

import json
import subprocess
import sys
import uuid

import pytest

from conftest import FIXTURES, gadp_env
from gadp_stack.paths import REPO_ROOT

HEAVY = ("torch", "diffusers", "mujoco", "gadp_stack.sim")
PROFILES = REPO_ROOT / "tests" / "fixtures" / "profiles"

# Runs the CLI's main on argv (a JSON list) in-process, then prints its exit code and the heavy
# modules it imported as the last line of stdout.
PROBE = """
import json, sys
from gadp_stack.cli import main
try:
    code = main(json.loads(sys.argv[1]))
except SystemExit as e:
    code = e.code
heavy = sorted(m for m in sys.modules if m.split(".")[0] in {"torch", "diffusers", "mujoco"}
               or m == "gadp_stack.sim" or m.startswith("gadp_stack.sim."))
print(json.dumps({"code": code, "heavy": heavy}))
"""


def probe(*argv: str) -> tuple[int, list[str], subprocess.CompletedProcess]:
    r = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(list(argv))],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env=gadp_env(),
        timeout=120,
    )
    assert r.stdout.strip(), r.stderr
    last = json.loads(r.stdout.strip().splitlines()[-1])
    return last["code"], last["heavy"], r


def no_stack_namespace() -> str:
    """A namespace no stack runs in: the swap finds no controller, whatever else runs here."""
    return f"light-{uuid.uuid4().hex[:12]}"


@pytest.mark.parametrize(
    ("argv", "code"),
    [
        (["profiles", "check"], 0),
        (["profiles", "check", "--json", str(FIXTURES / "invalid-nan.yaml")], 1),
        (["schema"], 0),
        (["launch-schema"], 0),
        # No stack in the namespace: the request goes unanswered (exit 1) after its timeout.
        (["gripper", "set", "G3", "--timeout", "0.2", "--namespace", "<fresh>"], 1),
        # A gripper profile that is refused before anything is sent.
        (["gripper", "set", str(FIXTURES / "invalid-nan.yaml"), "--namespace", "<fresh>"], 2),
        # A launch profile whose checkpoint is a baseline: the swap never reads the checkpoint.
        (
            ["gripper", "set", "G3", "--timeout", "0.2", "--namespace", "<fresh>", "--profile"]
            + [str(PROFILES / "invalid-baseline-checkpoint.yaml")],
            1,
        ),
    ],
    ids=["profiles-check", "profiles-check-refused", "schema", "launch-schema", "gripper-set"]
    + ["gripper-set-refused", "gripper-set-any-checkpoint"],
)
def test_a_light_command_imports_neither_torch_nor_the_emulator(argv, code):
    argv = [no_stack_namespace() if a == "<fresh>" else a for a in argv]
    got, heavy, r = probe(*argv)
    assert got == code, r.stderr
    assert heavy == [], f"gadp {' '.join(argv)} imported {heavy}"
    assert "Traceback" not in r.stderr


def heavy_modules_after(code: str) -> list[str]:
    """The heavy modules a fresh interpreter holds after running `code`."""
    report = (
        "import json, sys\n"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r}"
        " or m.startswith('gadp_stack.sim.'))))"
    )
    r = run_python(f"{code}\n{report}")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def run_python(code: str) -> subprocess.CompletedProcess:
    """`code` in a fresh interpreter, as a user's command would run."""
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env=gadp_env(),
        timeout=120,
    )


def test_validating_a_launch_profile_imports_neither_torch_nor_the_emulator():
    """load_profile validates every key and file; the checkpoint is read only where it is loaded."""
    profiles = [str(p) for p in sorted((REPO_ROOT / "configs" / "profiles").glob("*.yaml"))]
    code = f"from gadp_stack.stack.profile import load_profile\nfor p in {profiles!r}:\n    load_profile(p)"
    assert heavy_modules_after(code) == []


def test_checking_a_launch_profile_s_checkpoint_reads_its_header_without_torch():
    """`gadp run` checks the checkpoint before it starts a node: the config is in the file's
    header, so the check costs no torch import (the policy node pays it, loading the weights)."""
    sim = str(REPO_ROOT / "configs" / "profiles" / "sim.yaml")
    code = (
        "from gadp_stack.stack.profile import check_stack_checkpoint, load_profile\n"
        f"check_stack_checkpoint(load_profile({sim!r}))"
    )
    assert heavy_modules_after(code) == []


def test_an_operator_swap_imports_no_array_or_terminal_library():
    """`gadp gripper set` is what an operator types on a running stack: beyond the swap it reports
    it pays only for the interpreter, the launch profile and a Zenoh session (`gadp bench
    operator`). It reads the chunks' headers, never their arrays, and prints plain lines."""
    argv = ["gripper", "set", "G3", "--timeout", "0.2", "--namespace", no_stack_namespace()]
    code = (
        "import sys\nfrom gadp_stack.cli import main\n"
        f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
    )
    report = (
        "import json, sys\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'rich', 'torch'})))"
    )
    r = run_python(f"{code}\n{report}")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1]) == []
    assert "no controller answered" in r.stderr
