"""Every table a command prints stays readable at 80 columns (nothing cut to "…"), `--json`
prints the same figures as one JSON document, and the plots are valid PNG files."""

import io
import json
import subprocess
import sys

import msgspec
import pytest
from rich.console import Console

from conftest import run_gadp
from gadp_stack import terminal
from gadp_stack.cli import profiles
from gadp_stack.cli.sim import CheckedQuantity, GripperCheck, check_table
from gadp_stack.experiments import demo, plots
from gadp_stack.experiments.bench import stack as stack_bench
from gadp_stack.experiments.bench.projection import ProjectionBench, Timing
from gadp_stack.experiments.bench.projection import report_table as projection_table
from gadp_stack.experiments.report import cell_table, success_table, summarize
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.stack.supervisor import outcome_table

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def at_80_columns(*renderables) -> str:
    out = Console(width=80, file=io.StringIO())
    for r in renderables:
        out.print(r)
    return out.file.getvalue()


def assert_fits_80(text: str) -> None:
    assert "…" not in text
    assert max(len(line) for line in text.splitlines()) <= 80, text


def episode(gripper: str, obj: str, seed: int, success: bool, cause: str, clearance_m: float) -> dict:
    return {
        "gripper": gripper,
        "job_gripper": gripper,
        "object": obj,
        "seed": seed,
        "success": success,
        "cause": cause,
        "collisions": 0 if success else 1,
        "reflex": 0,
        "min_clearance_m": clearance_m,
        "wall_s": 20.0 + seed % 7,
    }


EPISODES = [
    episode(g, obj, seed, seed % 3 != 0, "success" if seed % 3 else "missed_grasp", 0.01 + 0.001 * (seed % 5))
    for g in ("G0", "G1", "G2", "G3", "G4", "G5")
    for obj in ("block", "banana")
    for seed in range(100000, 100006)
]


def test_console_falls_back_to_80_columns_in_a_pipe(monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)
    monkeypatch.setattr(sys, "stdout", io.StringIO())  # not a terminal
    assert terminal.console().width == 80


def test_a_word_wider_than_its_column_folds_instead_of_ending_in_an_ellipsis():
    t = terminal.table("t", ["name", terminal.number("value")])
    t.add_row("x" * 120, "1.0")
    text = at_80_columns(t)
    assert_fits_80(text)
    assert text.count("x") == 120


def test_demo_tables_fit_80_columns_and_json_holds_the_figures(capsys):
    report = demo.compute()
    text = at_80_columns(*demo.tables(report))
    assert_fits_80(text)
    g1 = next(r for r in report.grippers if r.gripper == "G1")
    assert f"{1e3 * g1.height_offset_m:+.1f}" in text and g1.status in text
    demo.run(as_json=True)
    document = json.loads(capsys.readouterr().out)
    assert [r["gripper"] for r in document["grippers"]] == [r.gripper for r in report.grippers]
    assert document["grippers"][1]["lowest_fingertip_projected_m"] >= document["eps_safe_m"] - 1e-9


def test_profiles_table_fits_80_columns():
    report = profiles.check(sorted(GRIPPER_DIR.glob("*.yaml")))
    text = at_80_columns(profiles.report_table(report))
    assert_fits_80(text)
    for p in report.valid:
        assert p.id in text and f"{1e3 * p.tcp_length_m:.1f}" in text


def test_sim_check_table_fits_80_columns():
    check = GripperCheck(
        "configs/grippers/G5.yaml",
        "G5",
        0.001,
        [
            CheckedQuantity("tcp_length_m", 0.16, 0.16001, 1e-5, True),
            CheckedQuantity("fingertip_below_tcp_m", 0.032, 0.0345, 0.0025, False),
        ],
    )
    text = at_80_columns(check_table(check))
    assert_fits_80(text)
    assert "MISMATCH" in text and "+2.50" in text


def test_run_episode_table_fits_80_columns():
    outcomes = [
        {
            "episode": k,
            "gripper": "G5",
            "object": "banana",
            "success": k % 2 == 0,
            "reason": "success" if k % 2 == 0 else "max_actions",
            "actions": 42,
            "collisions": 1,
            "changed_after_projection": 12,
            "min_clearance_m": 0.0123,
            "wall_s": 125.4,
        }
        for k in range(12)
    ]
    text = at_80_columns(outcome_table(outcomes))
    assert_fits_80(text)
    assert "max_actions" in text and "12.3" in text and "125.4" in text


def test_eval_tables_fit_80_columns_and_the_report_holds_the_figures():
    grippers, objects = ["G0", "G1", "G2", "G3", "G4", "G5"], ["block", "banana"]
    report = summarize({"ablation": "none"}, EPISODES, grippers, objects, ["out/table.md"])
    text = at_80_columns(success_table(report), cell_table(report))
    assert_fits_80(text)
    assert "missed_grasp 2" in text and "67" in text  # 4 of 6 trials per cell succeed
    document = json.loads(msgspec.json.encode(report))
    first = document["cells"][0]
    assert (first["object"], first["gripper"], first["trials"], first["successes"]) == ("block", "G0", 6, 4)
    assert first["failures"]["missed_grasp"] == 2 and first["min_clearance_m"] == pytest.approx(0.01)


def test_bench_tables_fit_80_columns():
    projection = ProjectionBench(
        "G0",
        [
            Timing("reference-ipopt", 64, "table", 540544.5, 561768.5, 5),
            Timing("joint", 4, "all", 3.2, 40.1, 2000),
        ],
        18691.0,
        1.88,
        2.4e-5,
    )
    stack = stack_bench.summarize(
        2,
        {
            stack_bench.STACK_PATH: [0.0014, 0.0027],
            stack_bench.RAW_PATH: [0.0009, 0.0011],
            "observation wait in the policy (for reference)": [],
        },
    )
    text = at_80_columns(projection_table(projection), stack_bench.report_table(stack))
    assert_fits_80(text)
    assert "540544.5" in text and stack_bench.RAW_PATH in text
    assert stack.p99_ratio == pytest.approx(2.7 / 1.1)


def test_eval_plots_are_pngs_drawn_from_the_episodes_alone(tmp_path):
    written = plots.eval_plots(EPISODES, tmp_path)
    assert [p.name for p in written] == ["success.png", "clearance.png", "wall_time.png"]
    for p in written:
        data = p.read_bytes()
        assert data.startswith(PNG_SIGNATURE) and 1_000 < len(data) < 200_000


def test_bench_figures_are_json_and_a_latency_cdf_png(tmp_path):
    panels = {"T = 4": {"joint": [1.0, 2.0, 3.0, 50.0], "reference": [4000.0, 5000.0]}, "empty": {"x": []}}
    document, cdf = plots.write_bench_figures(tmp_path, {"p50_us": 2.0}, panels, "us")
    assert json.loads(document.read_text()) == {"p50_us": 2.0}
    assert cdf.read_bytes().startswith(PNG_SIGNATURE) and cdf.stat().st_size > 1_000


def gadp_in_a_pipe(*args: str) -> subprocess.CompletedProcess:
    """No COLUMNS and no terminal: what a CI log or `| cat` gets."""
    return run_gadp(*args, columns=None, timeout_s=120)


def test_profiles_check_in_a_pipe_fits_80_columns_and_json_parses():
    r = gadp_in_a_pipe("profiles", "check", "configs/grippers")
    assert r.returncode == 0, r.stderr
    assert_fits_80(r.stdout)
    r = gadp_in_a_pipe("profiles", "check", "configs/grippers", "--json")
    assert r.returncode == 0, r.stderr
    document = json.loads(r.stdout)
    assert [p["name"] for p in document["valid"]] == ["G0", "G1", "G2", "G3", "G4", "G5"]
    assert document["valid"][0]["tcp_length_m"] == pytest.approx(0.2) and document["refused"] == []


def test_demo_json_is_the_whole_of_stdout():
    r = gadp_in_a_pipe("demo", "--json")
    assert r.returncode == 0, r.stderr
    assert len(json.loads(r.stdout)["grippers"]) == 6


def fake_evaluate(spec) -> str:
    """What evaluate() leaves in its output folder, without running an episode."""
    print("progress")  # the real one draws a progress bar: under --json it must not reach stdout
    out = spec.out
    episodes = [e for e in EPISODES if e["gripper"] in spec.grippers and e["object"] in spec.objects]
    protocol = {
        "checkpoint": str(spec.checkpoint),
        "pose": "fixed",
        "seeds": [100000, 100005],
        "trials": spec.trials,
        "ablation": "none",
        "mapping": True,
        "projection": "on (joint, last 1 DDIM steps)",
        "self_filter": True,
        "wrist_self_filter": True,
        "tcp_length_error_m": 0.0,
        "train_grippers": ["G0"],
        "train_objects": ["block"],
    }
    (out / "episodes.json").write_text(json.dumps({"protocol": protocol, "episodes": episodes}))
    (out / "table.md").write_text("| object |\n")
    return "| object |\n"


def test_eval_json_is_the_whole_of_stdout_and_the_plots_lie_beside_table_md(tmp_path, monkeypatch, capsys):
    from gadp_stack.cli import main
    from gadp_stack.experiments import evaluate

    monkeypatch.setattr(evaluate, "evaluate", fake_evaluate)
    args = ["eval", "--grippers", "G0,G1", "--objects", "block", "--trials", "6", "--out", str(tmp_path)]
    assert main([*args, "--json"]) == 0
    captured = capsys.readouterr()
    document = json.loads(captured.out)
    assert "progress" in captured.err
    assert [(c["gripper"], c["successes"]) for c in document["cells"]] == [("G0", 4), ("G1", 4)]
    for name in ("success.png", "clearance.png", "wall_time.png"):
        assert str(tmp_path / name) in document["files"]
        assert (tmp_path / name).read_bytes().startswith(PNG_SIGNATURE)
    monkeypatch.delenv("COLUMNS", raising=False)
    assert main(args) == 0
    assert_fits_80(capsys.readouterr().out)


def test_the_grasp_heights_summarised_are_the_medians_of_placed_and_dropped_episodes():
    """Per cell: the median over placed and over dropped episodes; episodes whose hand never closed
    on the object (None) and records from before schema 4 (no key) are left out."""
    from gadp_stack.experiments.report import summarize

    def episode(cause, **height):
        success = cause == "success"
        base = {"job_gripper": "G0", "gripper": "G0", "object": "banana", "success": success, "cause": cause}
        return {**base, **height}

    episodes = [
        episode("success", grasp_height_m=0.022),
        episode("success", grasp_height_m=0.026),
        episode("success"),  # a schema-3 record
        episode("drop", grasp_height_m=0.033),
        episode("drop", grasp_height_m=None),
        episode("missed_grasp", grasp_height_m=0.040),
    ]
    (cell,) = summarize({}, episodes, ["G0"], ["banana"], []).cells
    assert cell.placed_grasp_height_m == pytest.approx(0.024)
    assert cell.dropped_grasp_height_m == pytest.approx(0.033)
