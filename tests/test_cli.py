"""The `gadp` command line: exit codes and output of every subcommand of this stage."""

import json
import subprocess

import pytest

from conftest import FIXTURES, run_gadp
from gadp_stack.paths import PROFILE_SCHEMA, REPO_ROOT


def gadp(*args: str) -> subprocess.CompletedProcess:
    return run_gadp(*args)


def test_profiles_check_passes_on_the_shipped_profiles():
    r = gadp("profiles", "check")
    assert r.returncode == 0, r.stderr
    assert "6 valid, 0 refused" in r.stdout
    r = gadp("profiles", "check", str(REPO_ROOT / "configs/grippers/mounts"))
    assert r.returncode == 0, r.stderr
    assert "8 valid, 0 refused" in r.stdout and "c90" in r.stdout and "t15" in r.stdout


def test_profiles_check_shows_the_mount():
    r = gadp("profiles", "check", "--json", str(REPO_ROOT / "configs/grippers/mounts/G3-tilt15.yaml"))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["valid"][0]["mount"] == {
        "clock_deg": 0.0,
        "tilt_deg": 15.0,
        "offset_m": [0.0, 0.0],
    }


def test_profiles_check_fails_on_a_bad_profile_and_still_lists_the_good_ones():
    r = gadp(
        "profiles", "check", str(REPO_ROOT / "configs/grippers/G1.yaml"), str(FIXTURES / "invalid-nan.yaml")
    )
    assert r.returncode == 1
    assert "1 valid, 1 refused" in r.stdout
    assert "tcp_length_m" in r.stdout


def test_schema_command_prints_the_committed_schema():
    r = gadp("schema")
    assert r.returncode == 0
    assert r.stdout == PROFILE_SCHEMA.read_text()


def test_demo_shows_every_gripper_safe():
    r = gadp("demo")
    assert r.returncode == 0, r.stderr
    for name in ("G0", "G1", "G2", "G3", "G4", "G5"):
        assert name in r.stdout


@pytest.mark.slow
def test_bench_projection_prints_json_and_writes_its_figures_and_cdf(tmp_path):
    out = tmp_path / "bench"
    r = gadp("bench", "projection", "--calls", "20", "--reference-calls", "3", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    printed = json.loads(r.stdout)  # nothing but the document on stdout
    figures = json.loads((out / "figures.json").read_text())
    assert figures == printed
    assert {"reference_over_joint_T4", "joint_over_greedy_T16_all", "greedy_vs_reference_max_abs_m"} <= set(
        figures
    )
    methods = {(t["method"], t["horizon"]) for t in figures["timings"]}
    assert {("joint", 4), ("greedy", 16), ("reference-ipopt", 4), ("joint-clarabel", 64)} <= methods
    assert (out / "latency_cdf.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.slow
def test_bench_policy_times_an_untrained_preset_without_a_checkpoint():
    r = gadp(
        "bench", "policy", "--preset", "cpu", "--calls", "3", "--json", "--checkpoint", "none.safetensors"
    )
    assert r.returncode == 0, r.stderr
    printed = json.loads(r.stdout)
    assert printed["checkpoint"] == "untrained cpu preset"
    assert [v["variant"] for v in printed["variants"]] == [
        "eager + Rust projection",
        "traced + frozen + Rust projection",
        "rewritten + traced + frozen + Rust projection",
        "eager + reference IPOPT projection",
    ]
    assert all(v["p50_ms"] > 0 and v["projection_ms"] > 0 for v in printed["variants"])


def test_run_refuses_a_baseline_checkpoint_before_it_starts_a_node(monkeypatch, capsys):
    """`gadp run` checks the checkpoint of the host that runs the policy node, then starts nodes."""
    from gadp_stack.cli import main
    from gadp_stack.stack import launch

    def started(*_args, **_kwargs):
        raise AssertionError("gadp run started the stack")

    monkeypatch.setattr(launch, "run", started)
    monkeypatch.setenv("COLUMNS", "250")
    profile = REPO_ROOT / "tests" / "fixtures" / "profiles" / "invalid-baseline-checkpoint.yaml"
    assert main(["run", str(profile)]) == 2
    err = capsys.readouterr().err
    assert f"refused {profile}: checkpoint: a dp3 checkpoint" in err, err


def _command_names(parser) -> list[str]:
    (subparsers,) = [a for a in parser._actions if a.dest == "command"]
    return list(subparsers.choices)


def test_each_command_module_registers_the_command_it_is_listed_under():
    """A command's module is imported only when that command runs: the table's name must be the
    one its module registers, or `gadp NAME` would fall back to the whole parser."""
    from gadp_stack.cli import COMMANDS, build_parser

    assert _command_names(build_parser()) == list(COMMANDS)
    for name in COMMANDS:
        assert _command_names(build_parser(name)) == [name]


def test_an_unknown_command_is_refused_with_the_list_of_commands():
    r = gadp("gripperz", "set", "G3")
    assert r.returncode == 2
    assert "invalid choice: 'gripperz'" in r.stderr and "gripper" in r.stderr and "eval" in r.stderr
