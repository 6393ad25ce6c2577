"""`gadp eval` end to end with the shipped checkpoint: one short closed-loop episode in a worker
process, the JSON of every episode, the Markdown table and a rollout video."""

import json
import subprocess
import sys

import pytest

from gadp_stack.paths import REPO_ROOT
from gadp_stack.policy.checkpoint import read_config

pytestmark = pytest.mark.slow  # evaluation runs in a subprocess


def test_eval_writes_episodes_table_and_video(tmp_path):
    out = tmp_path / "eval"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "gadp_stack.cli",
            "eval",
            "--grippers",
            "G1",
            "--objects",
            "block",
            "--trials",
            "1",
            "--workers",
            "1",
            "--videos",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=600,
        env={"COLUMNS": "200", "PATH": ""},
    )
    assert r.returncode == 0, r.stdout + r.stderr
    saved = json.loads((out / "episodes.json").read_text())
    assert saved["protocol"]["seeds"] == [100000, 100000] and saved["protocol"]["ablation"] == "none"
    episodes = saved["episodes"]
    assert len(episodes) == 1 and episodes[0]["cause"] in (
        "success",
        "contact",
        "missed_grasp",
        "drop",
        "timeout",
    )
    assert {"gripper", "object", "seed", "success", "collisions", "min_clearance_m"} <= set(episodes[0])
    assert episodes[0]["gripper"] == "G1" and episodes[0]["object"] == "block"
    table = (out / "table.md").read_text()
    assert "| block |" in table and "fixed object pose" in table
    steps = read_config(REPO_ROOT / "models/policy/cpu.safetensors").projection.last_k_steps
    assert f"projection on (joint, last {steps} DDIM steps)" in table
    assert episodes[0]["video"] == "videos/G1_block_seed100000.gif"
    gif = out / episodes[0]["video"]
    assert gif.stat().st_size > 1000
    from PIL import Image

    # Half the front camera's 320 x 240; a frame per action (Pillow merges identical ones).
    with Image.open(gif) as video:
        assert video.size == (160, 120) and 1 < video.n_frames <= episodes[0]["actions"]


def test_eval_refuses_a_training_seed_with_exit_2(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "gadp_stack.cli",
            "eval",
            "--grippers",
            "G1",
            "--objects",
            "block",
            "--trials",
            "1",
            "--seed",
            "3",
            "--out",
            str(tmp_path / "eval"),
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=120,
        env={"COLUMNS": "200", "PATH": ""},
    )
    assert r.returncode == 2 and "evaluation seeds 3..3 lie outside its range" in r.stderr


def test_the_extended_mapping_flag_is_on_off_or_the_default_and_the_matrix_refuses_it(tmp_path):
    from gadp_stack.cli import build_parser, main

    def parsed(*flags: str):
        return build_parser().parse_args(["eval", "--out", str(tmp_path / "e"), *flags]).extended_mapping

    assert (parsed(), parsed("--extended-mapping"), parsed("--no-extended-mapping")) == (None, True, False)
    assert main(["eval", "--matrix", "paper", "--no-extended-mapping", "--out", str(tmp_path / "m")]) == 2
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize(
    "option",
    [
        ["--seed", "150000"],
        ["--videos", "1"],
        ["--align-jaw"],
        ["--calibration-error-mm", "2"],
        ["--randomize"],
        ["--cell", "iiwa"],
    ],
)
def test_the_matrix_refuses_every_option_it_would_not_apply(tmp_path, capsys, option):
    from gadp_stack.cli import main

    assert main(["eval", "--matrix", "paper", *option, "--out", str(tmp_path / "m")]) == 2
    assert option[0] in capsys.readouterr().err and not (tmp_path / "m").exists()


@pytest.mark.parametrize(
    ("options", "named"),
    [
        (["--objects", "mug"], "--objects 'mug': unknown object"),
        (["--objects", "procedural"], "--objects procedural: procedural shapes"),
        (["--grippers", "lab/missing.yaml"], "--grippers lab/missing.yaml"),
        (["--workers", "0"], "--workers 0"),
        (["--trials", "0"], "--trials 0: expected at least 1 trial per cell"),
        (["--ablation", "nope"], "--ablation 'nope'"),
        (["--seed", "3"], "--seed 3: evaluation seeds 3..3"),
        (["--calibration-error-mm", "30"], "--calibration-error-mm 30"),
        (["--table-height-error-mm", "nan"], "--table-height-error-mm nan"),
        (["--projection-steps", "0"], "--projection-steps 0"),
        (["--projection-steps", "1000"], "--projection-steps 1000"),
        (["--videos", "5"], "--videos 5"),
        (["--checkpoint", "missing.safetensors"], "missing.safetensors: not a readable safetensors file"),
        (["--method", "dp3", "--checkpoint", "models/policy/cpu.safetensors"], "--method dp3"),
        (["--no-wrist-self-filter", "--align-jaw"], "--align-jaw needs the wrist self-filter"),
        (["--device", "tpu"], "--device 'tpu'"),
    ],
)
def test_every_bad_eval_option_is_refused_with_exit_2_before_any_work(tmp_path, capsys, options, named):
    from gadp_stack.cli import main

    out = tmp_path / "eval"
    args = ["eval", "--grippers", "G1", "--objects", "block", "--trials", "1", "--out", str(out)]
    assert main([*args, *options]) == 2
    err = capsys.readouterr().err
    assert named in " ".join(err.split()) and "Traceback" not in err
    assert not (out / "protocol.json").exists()  # refused before the folder was written


def test_a_profile_the_emulator_would_build_otherwise_is_refused_with_exit_2(tmp_path, capsys):
    """The 2F-85's reach as measured with the jaw open (18.8 mm), not the deepest over its stroke
    (32 mm): the projection would keep its fingertips 13 mm too low, 0.3 mm above the table."""
    from gadp_stack.cli import main

    short = tmp_path / "short-G5.yaml"
    text = (REPO_ROOT / "configs" / "grippers" / "G5.yaml").read_text()
    short.write_text(text.replace("fingertip_below_tcp_m: 0.032", "fingertip_below_tcp_m: 0.019"))
    assert short.read_text() != text
    out = tmp_path / "eval"
    args = ["eval", "--grippers", f"G1,{short}", "--objects", "block", "--trials", "1", "--out", str(out)]
    assert main(args) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert f"--grippers {short}" in err and "fingertip_below_tcp_m" in err and "Traceback" not in err
    assert not (out / "protocol.json").exists()
