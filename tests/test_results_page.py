"""`gadp report`: the results page is computed from the evaluations' files alone, rebuilds byte
for byte, and the committed docs/RESULTS.md is what the committed episode files make."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gadp_stack.cli import main
from gadp_stack.experiments.results_page import ResultsError, load, method_label, safety_panels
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


def _episode(gripper: str, seed: int, cause: str, clearance_m: float, correction_m: float = 0.001) -> dict:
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
        "mean_correction_m": correction_m,
        "mean_projection_ms": 0.2,
    }


def _results(root, name="01-randomised-block"):
    folder = root / "docs" / "results" / name
    folder.mkdir(parents=True)
    episodes = [
        _episode("G0", 100000, "success", 0.012),
        _episode("G0", 100001, "success", 0.011),
        _episode("G0", 100002, "missed_grasp", 0.010),
        _episode("G4", 100000, "success", 0.020),
        _episode("G4", 100001, "drop", 0.0145) | {"video": "videos/G4_block_seed100001.gif"},
        _episode("G4", 100002, "drop", 0.018, correction_m=0.007),
    ]
    (folder / "episodes.json").write_text(json.dumps({"protocol": PROTOCOL, "episodes": episodes}))
    (folder / "videos").mkdir()
    (folder / "videos" / "G4_block_seed100001.gif").write_bytes(b"GIF89a")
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
    assert "correction 2.00 mm, time 0.200 ms" in page  # (5 x 1 + 7) / 6 mm
    video = "results/01-randomised-block/videos/G4_block_seed100001.gif"
    assert f"Rollout videos (front camera): [G4 block seed 100001: drop]({video})" in page
    for png in ("success.png", "clearance.png", "wall_time.png"):
        assert (folder / png).stat().st_size > 0 and f"results/01-randomised-block/{png}" in page
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 0
    (tmp_path / "docs" / "RESULTS.md").write_text(page.replace("50.0", "55.0"))
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 1


def test_a_page_written_outside_the_results_folder_links_to_its_files_from_there(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _results(tmp_path)
    assert main(["report", "docs/results", "--out", "elsewhere/page.md"]) == 0
    page = (tmp_path / "elsewhere" / "page.md").read_text()
    link = "../docs/results/01-randomised-block/videos/G4_block_seed100001.gif"
    assert f"({link})" in page and (tmp_path / "elsewhere" / link).is_file()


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


def test_a_record_naming_a_video_the_folder_lacks_is_refused(tmp_path, capsys):
    folder = _results(tmp_path)
    (folder / "videos" / "G4_block_seed100001.gif").unlink()
    assert main(["report", str(tmp_path / "docs" / "results"), "--out", str(tmp_path / "R.md")]) == 2
    assert "names videos not in" in capsys.readouterr().err.replace("\n", "")


def test_an_evaluation_on_validation_seeds_is_refused_as_a_result(tmp_path, capsys):
    folder = _results(tmp_path)
    saved = json.loads((folder / "episodes.json").read_text())
    for protocol in ({"split": "validation", "seeds": [200000, 200002]}, {"seeds": [200000, 200002]}):
        saved["protocol"] = {k: v for k, v in saved["protocol"].items() if k != "split"} | protocol
        (folder / "episodes.json").write_text(json.dumps(saved))
        assert main(["report", str(tmp_path / "docs" / "results"), "--out", str(tmp_path / "R.md")]) == 2
        assert "on seeds 200000..200002, outside" in capsys.readouterr().err.replace("\n", "")
        assert not (tmp_path / "R.md").exists()


def test_the_committed_results_page_is_what_the_committed_episode_files_make(monkeypatch):
    docs = REPO_ROOT / "docs"
    assert (docs / "results").is_dir() and (docs / "RESULTS.md").is_file(), "docs/results and RESULTS.md ship"
    monkeypatch.chdir(REPO_ROOT)  # the page names its folders relative to the repository
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 0


def _six_gripper_results(root, name, method, ablation="none", success=(3, 2, 1, 3, 0, 3), trace=False):
    folder = root / "docs" / "results" / name
    folder.mkdir(parents=True)
    grippers = ["G0", "G1", "G2", "G3", "G4", "G5"]
    protocol = {**PROTOCOL, "grippers": grippers, "method": method, "ablation": ablation}
    episodes = []
    for g, wins in zip(grippers, success, strict=True):
        for k in range(3):
            e = _episode(g, 100000 + k, "success" if k < wins else "missed_grasp", 0.011)
            if trace:
                depth = 0.004 if method == "dp3" else 0.0  # DP3 dips below eps_safe
                e["trace"] = {
                    "t_s": [0.5, 1.0, 1.5],
                    "tcp_z_m": [0.2, 0.05, 0.2],
                    "clearance_m": [0.1, 0.01 - depth, 0.1],
                }
            episodes.append(e)
    (folder / "episodes.json").write_text(json.dumps({"protocol": protocol, "episodes": episodes}))
    (folder / "command.txt").write_text(
        f"gadp eval --method {method} --randomize --objects block --trials 3\n"
    )


def test_the_comparison_puts_each_method_in_the_papers_table_ii_beside_the_papers_figure(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    _results(tmp_path)  # two grippers only: not a row of the comparison
    _six_gripper_results(tmp_path, "02-ours", "ours", trace=True)
    _six_gripper_results(tmp_path, "03-dp3", "dp3", success=(1, 0, 2, 1, 0, 0), trace=True)
    _six_gripper_results(tmp_path, "04-no-projection", "ours", ablation="paper-no-projection")
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md"]) == 0
    page = (tmp_path / "docs" / "RESULTS.md").read_text()
    table = page.split("## The comparison")[1].split("\n## ")[0]
    assert (
        "| Ours | randomised | block | 3 | 100 | 67 | 33 | 100 | 0 | 100 | **66.7** | 93.3 | 02-ours |"
        in table
    )
    assert "| DP3 | randomised | block | 3 | 33 | 0 | 67 | 33 | 0 | 0 | **22.2** | 23.3 | 03-dp3 |" in table
    assert "| Ours w/o projection | randomised | block |" in table and "01-randomised-block" not in table
    # The safety figure: drawn from the traces of the methods that recorded them.
    assert "## Safety figure" in page and "![safety](results/safety.png)" in page
    assert (tmp_path / "docs" / "results" / "safety.png").stat().st_size > 0
    panels = safety_panels(load(Path("docs/results")))  # one episode per method and gripper: the first
    assert {g: sorted(p) for g, p in panels.items()} == {
        g: ["DP3 (seed 100000)", "Ours (seed 100000)"] for g in ("G0", "G1", "G4")
    }
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 0


def test_the_comparison_keeps_to_the_papers_objects_and_a_suite_with_a_left_out_cell_gets_its_own_table(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    _six_gripper_results(tmp_path, "02-ours", "ours")
    folder = tmp_path / "docs" / "results" / "02-ours"
    document = json.loads((folder / "episodes.json").read_text())
    document["protocol"] |= {
        "objects": ["block", "bowl"],
        "left_out": [{"gripper": "G4", "object": "bowl", "reason": "x"}],
    }
    bowl = [e | {"object": "bowl"} for e in document["episodes"] if e["gripper"] != "G4"]
    document["episodes"] += bowl
    (folder / "episodes.json").write_text(json.dumps(document))
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md"]) == 0
    page = (tmp_path / "docs" / "RESULTS.md").read_text()
    table = page.split("## The comparison")[1].split("\n## ")[0]
    assert "| Ours | randomised | block |" in table and "bowl" not in table
    assert "| bowl | 100 | 67 | 33 | 100 | - | 100 | 80.0 |" in page  # its section: G4 left out


def test_a_row_with_the_extended_mapping_says_so_and_keeps_the_papers_figure_of_its_method():
    ours = {"method": "ours", "ablation": "none"}
    assert method_label(ours) == method_label({**ours, "extended_mapping": False}) == "Ours"
    assert method_label({**ours, "extended_mapping": True}) == "Ours (extended mapping)"
    mapped = {"method": "ours", "ablation": "no-projection", "extended_mapping": True}
    assert method_label(mapped) == "Ours w/o projection (mapping on) (extended mapping)"


def _grasp_stability(root, command=True):
    folder = root / "docs" / "grasp-stability"
    folder.mkdir(parents=True)
    conditions = [
        {"name": "G0, block, 20 cm", "poses": 2, "kl_raw": 0.0, "kl_gstar": 0.0,
         "gstar_present_pct": 100.0, "mean_pixels_above_07": 151.6, "mean_disk_offset_px": 0.41},
        {"name": "G4, banana, 12 cm", "poses": 2, "kl_raw": 0.1234, "kl_gstar": 0.0,
         "gstar_present_pct": 50.0, "mean_pixels_above_07": 20.2, "mean_disk_offset_px": None},
    ]  # fmt: skip
    (folder / "figures.json").write_text(json.dumps(conditions))
    if command:
        (folder / "command.txt").write_text("gadp grasp-stability --poses 2 --out docs/grasp-stability\n")
    return folder


def test_the_page_holds_table_i_from_the_grasp_stability_figures_beside_the_results(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _results(tmp_path)
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md"]) == 0
    assert "Table I" not in (tmp_path / "docs" / "RESULTS.md").read_text()  # no figures, no section
    _grasp_stability(tmp_path)
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md"]) == 0
    page = (tmp_path / "docs" / "RESULTS.md").read_text()
    section = page.split("## Grasp-map stability (the paper's Table I)")[1].split("\n## ")[0]
    assert "`gadp grasp-stability --poses 2 --out docs/grasp-stability`" in section
    assert "Data: `grasp-stability/figures.json`" in section and "2 randomised poses per condition" in section
    assert "| G0, block, 20 cm | 0.000 | 0.000 | 100 % | 152 | 0.4 px |" in section
    assert "| G4, banana, 12 cm | 0.123 | 0.000 | 50 % | 20 | - |" in section  # no disk: no offset
    assert page.index("Table I") < page.index("## 01-randomised-block")
    assert main(["report", "docs/results", "--out", "docs/RESULTS.md", "--check"]) == 0


def test_grasp_stability_figures_without_their_command_are_refused_naming_the_file(tmp_path, capsys):
    _results(tmp_path)
    _grasp_stability(tmp_path, command=False)
    assert main(["report", str(tmp_path / "docs" / "results"), "--out", str(tmp_path / "R.md")]) == 2
    assert "grasp-stability/command.txt: missing" in capsys.readouterr().err.replace("\n", "")
    assert not (tmp_path / "R.md").exists()


def test_an_evaluation_of_an_unknown_schema_version_is_refused_naming_its_file(tmp_path):
    from gadp_stack.experiments.records import SCHEMA_VERSION

    folder = tmp_path / "results" / "01-newer"
    folder.mkdir(parents=True)
    (folder / "command.txt").write_text("gadp eval --out DIR\n")
    document = {"schema_version": SCHEMA_VERSION + 1, "protocol": {}, "episodes": []}
    (folder / "episodes.json").write_text(json.dumps(document))
    with pytest.raises(ResultsError, match=f"01-newer/episodes.json: schema_version {SCHEMA_VERSION + 1}"):
        load(tmp_path / "results")
