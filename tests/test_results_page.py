"""`gadp report`: the results page is computed from the evaluations' files alone, rebuilds byte
for byte, and the committed docs/RESULTS.md is what the committed episode files make."""

from __future__ import annotations

import json

from gadp_stack.cli import main
from gadp_stack.paths import REPO_ROOT

PROTOCOL = {
    "checkpoint": "models/policy/cpu.safetensors",
    "pose": "randomised",
    "seeds": [100000, 100002],
    "trials": 3,
    "grippers": ["G0", "G4"],
    "objects": ["block"],
    "ablation": "none",
    "mapping": True,
    "projection": "on (joint, last 2 DDIM steps)",
    "self_filter": False,
    "wrist_self_filter": True,
    "tcp_length_error_m": 0.0,
    "train_grippers": ["G0"],
    "train_objects": ["block"],
}


def _episode(gripper: str, seed: int, cause: str, clearance_m: float) -> dict:
    return {
        "gripper": gripper,
        "job_gripper": gripper,
        "object": "block",
        "seed": seed,
        "success": cause == "success",
        "cause": cause,
        "collisions": 0,
        "reflex": False,
        "min_clearance_m": clearance_m,
        "wall_s": 10.0,
    }


def _results(root, name="01-randomised-block"):
    folder = root / "docs" / "results" / name
    folder.mkdir(parents=True)
    episodes = [
        _episode("G0", 100000, "success", 0.012),
        _episode("G0", 100001, "success", 0.011),
        _episode("G0", 100002, "missed_grasp", 0.010),
        _episode("G4", 100000, "success", 0.020),
        _episode("G4", 100001, "drop", 0.0145),
        _episode("G4", 100002, "drop", 0.018),
    ]
    (folder / "episodes.json").write_text(json.dumps({"protocol": PROTOCOL, "episodes": episodes}))
    (folder / "command.txt").write_text("gadp eval --randomize --grippers G0,G4 --objects block --trials 3\n")
    return folder


def test_the_page_holds_the_figures_of_the_episode_files_and_rebuilds_byte_for_byte(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    folder = _results(tmp_path)
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md"]) == 0
    page = (tmp_path / "docs" / "RESULTS.md").read_text()
    assert "`gadp eval --randomize --grippers G0,G4 --objects block --trials 3`" in page
    assert "| block | 67 | 33 | 50.0 |" in page  # 2 of 3 and 1 of 3, their mean
    assert "failures by cause: missed_grasp 1, drop 2" in page and "min clearance 10.0 mm" in page
    assert "wrist depth self-filtered" in page
    for png in ("success.png", "clearance.png", "wall_time.png"):
        assert (folder / png).stat().st_size > 0 and f"results/01-randomised-block/{png}" in page
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 0
    (tmp_path / "docs" / "RESULTS.md").write_text(page.replace("50.0", "55.0"))
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 1


def test_a_folder_without_its_command_or_with_an_old_protocol_is_refused_naming_the_file(tmp_path, capsys):
    folder = _results(tmp_path)
    (folder / "command.txt").unlink()
    assert main(["report", str(tmp_path / "docs" / "results"), "--out", str(tmp_path / "R.md")]) == 2
    assert "command.txt: missing" in capsys.readouterr().err.replace("\n", "")
    (folder / "command.txt").write_text("gadp eval ...")
    saved = json.loads((folder / "episodes.json").read_text())
    del saved["protocol"]["wrist_self_filter"]
    (folder / "episodes.json").write_text(json.dumps(saved))
    assert main(["report", str(tmp_path / "docs" / "results"), "--out", str(tmp_path / "R.md")]) == 2
    assert "lacks wrist_self_filter" in capsys.readouterr().err.replace("\n", "")
    assert not (tmp_path / "R.md").exists()


def test_the_committed_results_page_is_what_the_committed_episode_files_make(monkeypatch):
    docs = REPO_ROOT / "docs"
    assert (docs / "results").is_dir() and (docs / "RESULTS.md").is_file(), "docs/results and RESULTS.md ship"
    monkeypatch.chdir(REPO_ROOT)  # the page names its folders relative to the repository
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 0
