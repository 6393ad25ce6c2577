"""The evaluation protocol refuses what would not be evidence: seeds outside the evaluation range
or ones the checkpoint was trained on, and ablations the checkpoint cannot run; it resumes from
its own log and writes the protocol beside the figures."""

import dataclasses
import json

import pytest

from gadp_stack.data.collect import collect
from gadp_stack.experiments.evaluate import (
    ABLATIONS,
    EvaluationError,
    ablated_config,
    evaluate,
    protocol_differences,
    protocol_for,
    protocol_header,
    video_label,
)
from gadp_stack.policy.checkpoint import save_policy
from gadp_stack.policy.config import METHODS, PolicyConfig, shipped_checkpoint
from gadp_stack.policy.policy import GADPPolicy
from gadp_stack.seeds import (
    COLLECTION_SEEDS,
    EVALUATION_SEEDS,
    VALIDATION_SEEDS,
    SeedRangeError,
    check_range,
)
from gadp_stack.sim.env import SimConfig
from tiny_policy import TINY


def checkpoint(tmp_path, seeds=(3, 4), cfg=TINY):
    path = tmp_path / "policy.safetensors"
    record = {
        "training_data": [
            {
                "path": "demos.zarr",
                "objects": ["block"],
                "grippers": ["G0"],
                "seeds": list(seeds),
                "object_poses": [],
                "start_offsets_m": [],
            }
        ]
    }
    save_policy(GADPPolicy(cfg), path, record)
    return path


def test_collection_evaluation_and_validation_seed_ranges_are_disjoint():
    ranges = (COLLECTION_SEEDS, EVALUATION_SEEDS, VALIDATION_SEEDS)
    assert all(set(a).isdisjoint(b) for i, a in enumerate(ranges) for b in ranges[i + 1 :])
    with pytest.raises(SeedRangeError, match="collection seeds 99999..100000"):
        check_range(99_999, 2, COLLECTION_SEEDS, "collection")
    with pytest.raises(SeedRangeError, match="collection seeds 100000"):
        collect(None, 1, None, SimConfig(render=False), first_seed=EVALUATION_SEEDS.start)


def test_eval_refuses_seeds_outside_its_range(tmp_path):
    with pytest.raises(EvaluationError, match="evaluation seeds 0..19"):
        protocol_for(checkpoint(tmp_path), ["G0"], ["block"], 20, True, 0, "none", "joint")


def test_validation_seeds_are_recorded_as_such_and_may_not_run_into_the_test_seeds(tmp_path):
    path = checkpoint(tmp_path)
    test = protocol_for(path, ["G0"], ["block"], 2, True, EVALUATION_SEEDS.start, "none", "joint")
    validation = protocol_for(path, ["G0"], ["block"], 2, True, VALIDATION_SEEDS.start, "none", "joint")
    assert (test["split"], validation["split"]) == ("test", "validation")
    assert protocol_header(validation).count("validation seeds 200000..200001") == 1
    assert "; seeds 100000..100001 " in protocol_header(test)
    with pytest.raises(EvaluationError, match="evaluation seeds 199999..200000"):
        protocol_for(path, ["G0"], ["block"], 2, True, EVALUATION_SEEDS.stop - 1, "none", "joint")
    with pytest.raises(EvaluationError, match="validation evaluation seeds 299999..300000"):
        protocol_for(path, ["G0"], ["block"], 2, True, VALIDATION_SEEDS.stop - 1, "none", "joint")


def test_eval_refuses_a_seed_the_checkpoint_was_trained_on_naming_it(tmp_path):
    path = checkpoint(tmp_path, seeds=(7, EVALUATION_SEEDS.start + 5))
    with pytest.raises(EvaluationError, match=f"seed {EVALUATION_SEEDS.start + 5} is one"):
        protocol_for(path, ["G0"], ["block"], 10, True, EVALUATION_SEEDS.start, "none", "joint")
    protocol = protocol_for(path, ["G0"], ["block"], 5, True, EVALUATION_SEEDS.start, "none", "joint")
    assert protocol["seeds"] == [EVALUATION_SEEDS.start, EVALUATION_SEEDS.start + 4]
    assert protocol["train_objects"] == ["block"] and protocol["train_grippers"] == ["G0"]


@pytest.mark.parametrize("name", sorted(ABLATIONS))
def test_each_ablation_turns_off_what_it_names(name):
    cfg = ablated_config(PolicyConfig(), name, "joint")
    assert cfg.use_mapping == (name not in ("no-mapping", "paper-no-projection"))
    assert cfg.projection.enabled == (name not in ("no-projection", "paper-no-projection"))


def test_the_projection_steps_default_to_the_checkpoints_and_are_recorded(tmp_path):
    path = checkpoint(tmp_path)
    default = protocol_for(path, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint")
    assert default["projection"] == f"on (joint, last {TINY.projection.last_k_steps} DDIM steps)"
    two = protocol_for(
        path, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint", projection_steps=2
    )
    assert two["projection"] == "on (joint, last 2 DDIM steps)"
    assert ablated_config(TINY, "none", "joint", 3).projection.last_k_steps == 3
    with pytest.raises(EvaluationError, match="--projection-steps 0"):
        protocol_for(
            path, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint", projection_steps=0
        )


def test_no_gstar_needs_an_rgb_checkpoint_and_an_rgb_checkpoint_needs_it(tmp_path):
    with pytest.raises(EvaluationError, match="no-gstar needs a checkpoint trained on wrist RGB"):
        protocol_for(
            checkpoint(tmp_path), ["G0"], ["block"], 1, False, EVALUATION_SEEDS.start, "no-gstar", "joint"
        )
    rgb = checkpoint(tmp_path, cfg=PolicyConfig(**{**TINY.__dict__, "wrist_input": "rgb"}))
    with pytest.raises(EvaluationError, match="with --ablation no-gstar"):
        protocol_for(rgb, ["G0"], ["block"], 1, False, EVALUATION_SEEDS.start, "none", "joint")
    with pytest.raises(EvaluationError, match="--ablation 'nope'"):
        protocol_for(rgb, ["G0"], ["block"], 1, False, EVALUATION_SEEDS.start, "nope", "joint")


def test_a_finished_log_is_resumed_without_rerunning_and_the_protocol_is_written(tmp_path):
    path = checkpoint(tmp_path)
    out = tmp_path / "eval"
    out.mkdir()
    seeds = [EVALUATION_SEEDS.start, EVALUATION_SEEDS.start + 1]
    done = [
        {
            "job_gripper": "G0",
            "gripper": "G0",
            "object": "block",
            "seed": s,
            "success": s == seeds[0],
            "cause": "success" if s == seeds[0] else "timeout",
            "collisions": 0,
            "reflex": False,
            "min_clearance_m": 0.02,
        }
        for s in seeds
    ]
    (out / "episodes.jsonl").write_text("".join(json.dumps(e) + "\n" for e in done))
    text = evaluate(path, ["G0"], ["block"], 2, out, workers=1, randomize=True)  # nothing left to run
    saved = json.loads((out / "episodes.json").read_text())
    assert saved["protocol"]["pose"] == "randomised" and saved["protocol"]["ablation"] == "none"
    assert [e["seed"] for e in saved["episodes"]] == seeds
    assert "| block | 50 | 50.0 |" in text and "randomised object pose" in text and "ablation `none`" in text
    assert "| block | G0 | 2 | 50 | 0 | 0 | 0 | 1 | 0 |" in (out / "table.md").read_text()
    with pytest.raises(EvaluationError, match="another protocol"):
        evaluate(path, ["G0"], ["block"], 2, out, workers=1, randomize=False)


def test_a_calibration_error_is_bounded_and_recorded(tmp_path):
    path = checkpoint(tmp_path)
    with pytest.raises(EvaluationError, match="--calibration-error-mm 30: expected within"):
        protocol_for(path, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint", None, 0.03)
    protocol = protocol_for(
        path, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint", None, -0.002
    )
    assert protocol["tcp_length_error_m"] == -0.002


def test_a_table_height_error_is_bounded_recorded_and_named_in_the_header(tmp_path):
    path = checkpoint(tmp_path)
    args = (path, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint")
    with pytest.raises(EvaluationError, match="--table-height-error-mm -25: expected within"):
        protocol_for(*args, table_height_error_m=-0.025)
    protocol = protocol_for(*args, table_height_error_m=0.002)
    assert protocol["table_height_error_m"] == 0.002
    assert "table top truly +2 mm from where the constraints put it" in protocol_header(protocol)


def test_a_fingertip_reach_error_is_bounded_recorded_and_named_in_the_header(tmp_path):
    path = checkpoint(tmp_path)
    args = (path, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint")
    with pytest.raises(EvaluationError, match="--fingertip-reach-error-mm 12: expected within"):
        protocol_for(*args, fingertip_reach_error_m=0.012)
    protocol = protocol_for(*args, fingertip_reach_error_m=-0.002)
    assert protocol["fingertip_reach_error_m"] == -0.002
    assert "fingertips built reaching -2 mm lower than their profiles say" in protocol_header(protocol)


def test_a_baseline_runs_as_trained_and_its_method_is_checked_and_recorded(tmp_path):
    dp3 = checkpoint(tmp_path, cfg=dataclasses.replace(TINY, **METHODS["dp3"], method="dp3"))
    args = (dp3, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start)
    protocol = protocol_for(*args, "none", "joint")
    # DP3 was trained without the mapping and the projection: evaluation keeps them off.
    assert protocol["method"] == "dp3" and protocol["mapping"] is False and protocol["projection"] == "off"
    assert "method `dp3`" in protocol_header(protocol)
    with pytest.raises(EvaluationError, match="--ablation no-mapping: ablations switch off parts of ours"):
        protocol_for(*args, "no-mapping", "joint")
    with pytest.raises(EvaluationError, match="--method ours: .* is a dp3 checkpoint"):
        protocol_for(*args, "none", "joint", method="ours")
    ours = protocol_for(checkpoint(tmp_path), *args[1:], "none", "joint", method="ours")
    assert ours["method"] == "ours" and ours["mapping"] is True and ours["projection"].startswith("on")


def test_dp_reads_rgb_as_trained_and_is_evaluated_without_an_ablation(tmp_path):
    dp = checkpoint(tmp_path, cfg=dataclasses.replace(TINY, **METHODS["dp"], method="dp"))
    args = (dp, ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start)
    protocol = protocol_for(*args, "none", "joint", method="dp")
    assert protocol["method"] == "dp" and protocol["mapping"] is False and protocol["projection"] == "off"
    with pytest.raises(EvaluationError, match="--ablation no-gstar: ablations switch off parts of ours"):
        protocol_for(*args, "no-gstar", "joint")


def test_the_protocol_names_a_shipped_checkpoint_relative_to_the_repository(tmp_path):
    args = (["G0"], ["block"], 1, True, EVALUATION_SEEDS.start, "none", "joint")
    assert protocol_for(shipped_checkpoint("ours"), *args)["checkpoint"] == "models/policy/cpu.safetensors"
    outside = checkpoint(tmp_path)
    assert protocol_for(outside, *args)["checkpoint"] == str(outside)


def test_videos_of_two_profile_files_with_one_name_do_not_overwrite_each_other():
    a, b = video_label("lab/a/G1.yaml", "G1"), video_label("lab/b/G1.yaml", "G1")
    assert a != b and a.startswith("G1-") and b.startswith("G1-")
    assert video_label("G1", "G1") == "G1"  # a shipped gripper keeps its plain name


def test_the_jaw_alignment_is_recorded_only_when_on_and_needs_the_wrist_self_filter(tmp_path):
    args = (checkpoint(tmp_path), ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start)
    plain = protocol_for(*args, "none", "joint")
    on = protocol_for(*args, "none", "joint", align_jaw=True)
    assert "align_jaw" not in plain  # the protocols recorded before the option stay equal
    assert on == {**plain, "align_jaw": True}
    shown = "jaw turned to the object's narrowest yaw"
    assert shown in protocol_header(on) and shown not in protocol_header(plain)
    with pytest.raises(EvaluationError, match="wrist self-filter"):
        protocol_for(*args, "none", "joint", wrist_self_filter=False, align_jaw=True)


def test_the_extended_mapping_is_on_by_default_wherever_it_applies_and_recorded_either_way(tmp_path):
    args = (checkpoint(tmp_path), ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start)
    default = protocol_for(*args, "none", "joint")
    paper = protocol_for(*args, "none", "joint", extended_mapping=False)
    assert default["extended_mapping"] is True and paper == {**default, "extended_mapping": False}
    assert "(mapping extended," in protocol_header(default) and "(mapping on," in protocol_header(paper)
    assert protocol_for(*args, "no-projection", "joint")["extended_mapping"] is True
    # Where it cannot run, the default is off and the protocol says so.
    for ablation in ("no-mapping", "paper-no-projection"):
        assert protocol_for(*args, ablation, "joint")["extended_mapping"] is False
    assert protocol_for(*args, "none", "joint", wrist_self_filter=False)["extended_mapping"] is False
    with pytest.raises(EvaluationError, match="wrist self-filter"):
        protocol_for(*args, "none", "joint", wrist_self_filter=False, extended_mapping=True)


def test_the_extended_mapping_needs_the_mapping_and_the_jaw_alignment_g_star(tmp_path):
    args = (checkpoint(tmp_path), ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start)
    for ablation in ("no-mapping", "paper-no-projection"):
        with pytest.raises(EvaluationError, match="--extended-mapping"):
            protocol_for(*args, ablation, "joint", extended_mapping=True)
    rgb = checkpoint(tmp_path, cfg=dataclasses.replace(TINY, wrist_input="rgb"))
    with pytest.raises(EvaluationError, match="--align-jaw"):
        protocol_for(rgb, *args[1:], "no-gstar", "joint", align_jaw=True)


def test_a_folder_saved_before_the_extended_mapping_was_recorded_resumes_as_mapping_off(tmp_path):
    args = (checkpoint(tmp_path), ["G0"], ["block"], 1, True, EVALUATION_SEEDS.start)
    paper = protocol_for(*args, "none", "joint", extended_mapping=False)
    older = {k: v for k, v in paper.items() if k != "extended_mapping"}  # as the code before wrote it
    assert protocol_differences(older, paper) == []
    assert protocol_differences(older, protocol_for(*args, "none", "joint")) == ["extended_mapping"]
    assert protocol_differences({**paper, "trials": 2}, paper) == ["trials"]
