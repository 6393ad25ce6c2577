"""The evaluation protocol refuses what would not be evidence: seeds outside the evaluation range
or ones the checkpoint was trained on, and ablations the checkpoint cannot run; it resumes from
its own log and writes the protocol beside the figures."""

import dataclasses
import json
import re

import pytest

from gadp_stack.cell_profile import default_cell
from gadp_stack.data.collect import collect
from gadp_stack.experiments.evaluate import (
    ablated_config,
    check_cells,
    evaluate,
    protocol_differences,
    protocol_for,
    protocol_header,
    video_label,
)
from gadp_stack.experiments.records import SCHEMA_VERSION, RecordVersionError, read_episode_log, read_episodes
from gadp_stack.experiments.spec import ABLATIONS, BuildErrors, EvalSpec, EvaluationError
from gadp_stack.paths import CELL_DIR
from gadp_stack.policy.checkpoint import save_policy
from gadp_stack.policy.config import METHODS, PolicyConfig, ProjectionConfig, shipped_checkpoint
from gadp_stack.policy.policy import GADPPolicy
from gadp_stack.seeds import (
    COLLECTION_SEEDS,
    EVALUATION_SEEDS,
    VALIDATION_SEEDS,
    SeedRangeError,
    check_range,
)
from gadp_stack.sim.config import SimConfig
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


def spec(path, trials=1, randomize=True, first_seed=EVALUATION_SEEDS.start, **options) -> EvalSpec:
    """An evaluation of G0 on the block; `options` are `EvalSpec`'s other fields."""
    return EvalSpec(
        checkpoint=path,
        out=path.parent / "eval",
        grippers=("G0",),
        objects=("block",),
        trials=trials,
        first_seed=first_seed,
        randomize=randomize,
        **options,
    )


def test_collection_evaluation_and_validation_seed_ranges_are_disjoint():
    ranges = (COLLECTION_SEEDS, EVALUATION_SEEDS, VALIDATION_SEEDS)
    assert all(set(a).isdisjoint(b) for i, a in enumerate(ranges) for b in ranges[i + 1 :])
    with pytest.raises(SeedRangeError, match="collection seeds 99999..100000"):
        check_range(99_999, 2, COLLECTION_SEEDS, "collection")
    with pytest.raises(SeedRangeError, match="collection seeds 100000"):
        collect(None, 1, None, SimConfig(render=False), first_seed=EVALUATION_SEEDS.start)


def test_eval_refuses_seeds_outside_its_range(tmp_path):
    with pytest.raises(EvaluationError, match="--seed 0: evaluation seeds 0..19"):
        spec(checkpoint(tmp_path), trials=20, first_seed=0)


def test_validation_seeds_are_recorded_as_such_and_may_not_run_into_the_test_seeds(tmp_path):
    path = checkpoint(tmp_path)
    test = protocol_for(spec(path, trials=2))
    validation = protocol_for(spec(path, trials=2, first_seed=VALIDATION_SEEDS.start))
    assert (test["split"], validation["split"]) == ("test", "validation")
    assert protocol_header(validation).count("validation seeds 200000..200001") == 1
    assert "; seeds 100000..100001 " in protocol_header(test)
    with pytest.raises(EvaluationError, match="evaluation seeds 199999..200000"):
        spec(path, trials=2, first_seed=EVALUATION_SEEDS.stop - 1)
    with pytest.raises(EvaluationError, match="validation evaluation seeds 299999..300000"):
        spec(path, trials=2, first_seed=VALIDATION_SEEDS.stop - 1)


def test_eval_refuses_a_seed_the_checkpoint_was_trained_on_naming_it(tmp_path):
    path = checkpoint(tmp_path, seeds=(7, EVALUATION_SEEDS.start + 5))
    with pytest.raises(EvaluationError, match=f"seed {EVALUATION_SEEDS.start + 5} is one"):
        protocol_for(spec(path, trials=10))
    protocol = protocol_for(spec(path, trials=5))
    assert protocol["seeds"] == [EVALUATION_SEEDS.start, EVALUATION_SEEDS.start + 4]
    assert protocol["train_objects"] == ["block"] and protocol["train_grippers"] == ["G0"]


@pytest.mark.parametrize("name", sorted(ABLATIONS))
def test_each_ablation_turns_off_what_it_names(name):
    cfg = ablated_config(PolicyConfig(), name, "joint")
    assert cfg.use_mapping == (name not in ("no-mapping", "paper-no-projection"))
    assert cfg.projection.enabled == (name not in ("no-projection", "paper-no-projection"))


def test_the_projection_steps_default_to_the_checkpoints_and_are_recorded(tmp_path):
    path = checkpoint(tmp_path)
    default = protocol_for(spec(path))
    assert default["projection"] == f"on (joint, last {TINY.projection.last_k_steps} DDIM steps)"
    two = protocol_for(spec(path, projection_steps=2))
    assert two["projection"] == "on (joint, last 2 DDIM steps)"
    assert ablated_config(TINY, "none", "joint", 3).projection.last_k_steps == 3
    with pytest.raises(EvaluationError, match="--projection-steps 0"):
        spec(path, projection_steps=0)
    # More steps than the sampler takes: only the checkpoint knows, so protocol_for refuses it.
    with pytest.raises(EvaluationError, match="--projection-steps 1000"):
        protocol_for(spec(path, projection_steps=1000))


def test_no_gstar_needs_an_rgb_checkpoint_and_an_rgb_checkpoint_needs_it(tmp_path):
    with pytest.raises(EvaluationError, match="no-gstar needs a checkpoint trained on wrist RGB"):
        protocol_for(spec(checkpoint(tmp_path), randomize=False, ablation="no-gstar"))
    rgb = checkpoint(tmp_path, cfg=PolicyConfig(**{**TINY.__dict__, "wrist_input": "rgb"}))
    with pytest.raises(EvaluationError, match="with --ablation no-gstar"):
        protocol_for(spec(rgb, randomize=False))
    with pytest.raises(EvaluationError, match="--ablation 'nope'"):
        spec(rgb, randomize=False, ablation="nope")


@pytest.mark.slow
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
            "grasp_height_m": 0.025 if s == seeds[0] else None,
        }
        for s in seeds
    ]
    (out / "episodes.jsonl").write_text("".join(json.dumps(e) + "\n" for e in done))
    text = evaluate(spec(path, trials=2, workers=1))  # nothing left to run
    saved = json.loads((out / "episodes.json").read_text())
    assert saved["schema_version"] == saved["protocol"]["schema_version"] == SCHEMA_VERSION
    assert saved["protocol"]["pose"] == "randomised" and saved["protocol"]["ablation"] == "none"
    assert [e["seed"] for e in saved["episodes"]] == seeds
    assert "| block | 50 | 50.0 |" in text and "randomised object pose" in text and "ablation `none`" in text
    assert "| block | G0 | 2 | 50 | 0 | 0 | 0 | 1 | 0 |" in (out / "table.md").read_text()
    assert "| 0.0200 | 25 / - |" in (out / "table.md").read_text()  # the placed episode's grasp height
    with pytest.raises(EvaluationError, match="another protocol"):
        evaluate(spec(path, trials=2, workers=1, randomize=False))


@pytest.mark.slow  # the spec's check builds G0's hand in the emulator
def test_a_log_of_an_earlier_record_schema_is_not_resumed(tmp_path):
    """Episodes without `grasp_height_m` (schema 3) would mix into the new tables: refused."""
    path = checkpoint(tmp_path)
    out = tmp_path / "eval"
    out.mkdir()
    old = {"job_gripper": "G0", "gripper": "G0", "object": "block", "seed": EVALUATION_SEEDS.start}
    (out / "episodes.jsonl").write_text(json.dumps({**old, "success": True, "cause": "success"}) + "\n")
    with pytest.raises(EvaluationError, match="earlier record schema"):
        evaluate(spec(path, trials=2, workers=1))


def test_a_calibration_error_is_bounded_and_recorded(tmp_path):
    path = checkpoint(tmp_path)
    with pytest.raises(EvaluationError, match="--calibration-error-mm 30: expected within"):
        spec(path, errors=BuildErrors(tcp_length_m=0.03))
    protocol = protocol_for(spec(path, errors=BuildErrors(tcp_length_m=-0.002)))
    assert protocol["tcp_length_error_m"] == -0.002


def test_a_table_height_error_is_bounded_recorded_and_named_in_the_header(tmp_path):
    path = checkpoint(tmp_path)
    with pytest.raises(EvaluationError, match="--table-height-error-mm -25: expected within"):
        spec(path, errors=BuildErrors(table_height_m=-0.025))
    protocol = protocol_for(spec(path, errors=BuildErrors(table_height_m=0.002)))
    assert protocol["table_height_error_m"] == 0.002
    assert "table top truly +2 mm from where the constraints put it" in protocol_header(protocol)


def test_a_fingertip_reach_error_is_bounded_recorded_and_named_in_the_header(tmp_path):
    path = checkpoint(tmp_path)
    with pytest.raises(EvaluationError, match="--fingertip-reach-error-mm 12: expected within"):
        spec(path, errors=BuildErrors(fingertip_reach_m=0.012))
    protocol = protocol_for(spec(path, errors=BuildErrors(fingertip_reach_m=-0.002)))
    assert protocol["fingertip_reach_error_m"] == -0.002
    assert "fingertips built reaching -2 mm lower than their profiles say" in protocol_header(protocol)


def test_a_baseline_runs_as_trained_and_its_method_is_checked_and_recorded(tmp_path):
    dp3 = checkpoint(tmp_path, cfg=dataclasses.replace(TINY, **METHODS["dp3"], method="dp3"))
    protocol = protocol_for(spec(dp3))
    # DP3 was trained without the mapping and the projection: evaluation keeps them off.
    assert protocol["method"] == "dp3" and protocol["mapping"] is False and protocol["projection"] == "off"
    assert "method `dp3`" in protocol_header(protocol)
    with pytest.raises(EvaluationError, match="--ablation no-mapping: ablations switch off parts of ours"):
        protocol_for(spec(dp3, ablation="no-mapping"))
    with pytest.raises(EvaluationError, match="--method ours: .* is a dp3 checkpoint"):
        protocol_for(spec(dp3, method="ours"))
    ours = protocol_for(spec(checkpoint(tmp_path), method="ours"))
    assert ours["method"] == "ours" and ours["mapping"] is True and ours["projection"].startswith("on")


def test_dp_reads_rgb_as_trained_and_is_evaluated_without_an_ablation(tmp_path):
    dp = checkpoint(tmp_path, cfg=dataclasses.replace(TINY, **METHODS["dp"], method="dp"))
    protocol = protocol_for(spec(dp, method="dp"))
    assert protocol["method"] == "dp" and protocol["mapping"] is False and protocol["projection"] == "off"
    with pytest.raises(EvaluationError, match="--ablation no-gstar: ablations switch off parts of ours"):
        protocol_for(spec(dp, ablation="no-gstar"))


def test_the_protocol_names_a_shipped_checkpoint_relative_to_the_repository(tmp_path):
    shipped = dataclasses.replace(spec(tmp_path / "x"), checkpoint=shipped_checkpoint("ours"))
    assert protocol_for(shipped)["checkpoint"] == "models/policy/cpu.safetensors"
    outside = checkpoint(tmp_path)
    assert protocol_for(spec(outside))["checkpoint"] == str(outside)


def test_videos_of_two_profile_files_with_one_name_do_not_overwrite_each_other():
    a, b = video_label("lab/a/G1.yaml", "G1"), video_label("lab/b/G1.yaml", "G1")
    assert a != b and a.startswith("G1-") and b.startswith("G1-")
    assert video_label("G1", "G1") == "G1"  # a shipped gripper keeps its plain name


def test_the_jaw_alignment_is_recorded_either_way_and_needs_the_wrist_self_filter(tmp_path):
    path = checkpoint(tmp_path)
    plain = protocol_for(spec(path))
    on = protocol_for(spec(path, align_jaw=True))
    assert plain["align_jaw"] is False and on == {**plain, "align_jaw": True}
    shown = "jaw turned to the object's narrowest yaw"
    assert shown in protocol_header(on) and shown not in protocol_header(plain)
    with pytest.raises(EvaluationError, match="wrist self-filter"):
        spec(path, wrist_self_filter=False, align_jaw=True)


def test_the_extended_mapping_is_on_by_default_wherever_it_applies_and_recorded_either_way(tmp_path):
    path = checkpoint(tmp_path)
    default = protocol_for(spec(path))
    paper = protocol_for(spec(path, extended_mapping=False))
    assert default["extended_mapping"] is True and paper == {**default, "extended_mapping": False}
    assert "(mapping extended," in protocol_header(default) and "(mapping on," in protocol_header(paper)
    assert protocol_for(spec(path, ablation="no-projection"))["extended_mapping"] is True
    # Where it cannot run, the default is off and the protocol says so.
    for ablation in ("no-mapping", "paper-no-projection"):
        assert protocol_for(spec(path, ablation=ablation))["extended_mapping"] is False
    assert protocol_for(spec(path, wrist_self_filter=False))["extended_mapping"] is False
    with pytest.raises(EvaluationError, match="wrist self-filter"):
        spec(path, wrist_self_filter=False, extended_mapping=True)


def test_the_extended_mapping_needs_the_mapping_and_the_jaw_alignment_g_star(tmp_path):
    path = checkpoint(tmp_path)
    for ablation in ("no-mapping", "paper-no-projection"):
        with pytest.raises(EvaluationError, match="--extended-mapping"):
            protocol_for(spec(path, ablation=ablation, extended_mapping=True))
    rgb = checkpoint(tmp_path, cfg=dataclasses.replace(TINY, wrist_input="rgb"))
    with pytest.raises(EvaluationError, match="--align-jaw"):
        protocol_for(spec(rgb, ablation="no-gstar", align_jaw=True))


def test_the_grasp_descent_is_recorded_and_refused_where_no_projection_certifies_it(tmp_path):
    path = checkpoint(tmp_path)
    plain, descent = protocol_for(spec(path)), protocol_for(spec(path, grasp_descent=True))
    assert plain["grasp_descent"] is False and descent == {**plain, "grasp_descent": True}
    assert "projection's floor" in protocol_header(descent) and "floor" not in protocol_header(plain)
    for ablation in ("no-projection", "paper-no-projection"):
        with pytest.raises(EvaluationError, match=f"--grasp-descent with --ablation {ablation}"):
            spec(path, ablation=ablation, grasp_descent=True)
    off = checkpoint(tmp_path, cfg=dataclasses.replace(TINY, projection=ProjectionConfig(enabled=False)))
    with pytest.raises(EvaluationError, match="--grasp-descent is certified by the safety projection"):
        protocol_for(spec(off, grasp_descent=True))


def test_the_held_width_cap_is_the_training_objects_widest_and_needs_the_extended_mapping(tmp_path):
    path = checkpoint(tmp_path)
    plain, capped = protocol_for(spec(path)), protocol_for(spec(path, cap_held_width=True))
    # The record's one training object is the 5 cm block.
    assert plain["held_width_cap_m"] is None and capped == {**plain, "held_width_cap_m": pytest.approx(0.05)}
    assert "at most 50 mm" in protocol_header(capped) and "at most" not in protocol_header(plain)
    with pytest.raises(EvaluationError, match="--cap-held-width with --no-extended-mapping"):
        spec(path, cap_held_width=True, extended_mapping=False)
    with pytest.raises(EvaluationError, match="--cap-held-width holds the extended mapping"):
        protocol_for(spec(path, cap_held_width=True, ablation="no-mapping"))


def test_a_version_6_record_ran_without_the_held_width_cap(tmp_path):
    now = protocol_for(spec(checkpoint(tmp_path)))
    version_6 = {k: v for k, v in now.items() if k != "held_width_cap_m"} | {"schema_version": 6}
    assert protocol_differences(version_6, now) == []
    assert protocol_differences(version_6, {**now, "held_width_cap_m": 0.05}) == ["held_width_cap_m"]


def test_a_version_4_record_ran_without_the_grasp_descent(tmp_path):
    now = protocol_for(spec(checkpoint(tmp_path)))
    version_4 = {
        k: v for k, v in now.items() if k not in ("grasp_descent", "left_out", "held_width_cap_m")
    } | {"schema_version": 4}
    assert protocol_differences(version_4, now) == []
    assert protocol_differences(version_4, {**now, "grasp_descent": True}) == ["grasp_descent"]


def test_a_folder_saved_before_the_schema_version_resumes_with_what_its_absent_keys_meant(tmp_path):
    path = checkpoint(tmp_path)
    paper = protocol_for(spec(path, extended_mapping=False))
    # As the code before the versions wrote it: no version, and none of the keys added since.
    added = ("schema_version", "extended_mapping", "align_jaw", "projection_steps_override", "device")
    added += ("cell", "cell_id")
    older = {k: v for k, v in paper.items() if k not in added}
    # What the old code did not record (where it ran, the cell's content): recorded, it resumes.
    recorded = {**older, "device": "cpu", "cell_id": paper["cell_id"]}
    assert protocol_differences(recorded, paper) == []
    assert protocol_differences(older, paper) == ["cell_id", "device"]
    assert protocol_differences(recorded, protocol_for(spec(path))) == ["extended_mapping"]
    assert protocol_differences({**paper, "trials": 2}, paper) == ["trials"]


def test_a_version_2_record_ran_in_the_panda_cell_whose_content_it_did_not_record(tmp_path):
    path = checkpoint(tmp_path)
    now = protocol_for(spec(path))
    assert (now["cell"], now["cell_id"]) == ("panda-tabletop", default_cell().id)
    version_2 = {k: v for k, v in now.items() if k not in ("cell", "cell_id")} | {"schema_version": 2}
    assert protocol_differences(version_2, now) == ["cell_id"]
    assert protocol_differences({**version_2, "cell_id": now["cell_id"]}, now) == []


def test_a_cell_the_core_refuses_is_refused_before_any_work_naming_the_field(tmp_path):
    bad = tmp_path / "cell.yaml"
    bad.write_text((CELL_DIR / "panda.yaml").read_text().replace("eps_safe_m: 0.01", "eps_safe_m: -0.01"))
    with pytest.raises(EvaluationError, match="--cell .*safety.eps_safe_m"):
        spec(checkpoint(tmp_path), cell=str(bad))
    with pytest.raises(EvaluationError, match="--cell nowhere: .*cannot read cell profile"):
        spec(checkpoint(tmp_path), cell="nowhere")


def test_the_device_is_recorded_and_a_folder_is_not_resumed_on_another(tmp_path):
    path = checkpoint(tmp_path)
    assert protocol_for(spec(path))["device"] == "cpu"
    assert protocol_differences(protocol_for(spec(path)), protocol_for(spec(path, device="cuda:1"))) == [
        "device"
    ]


@pytest.mark.slow  # check_cells builds the emulator to measure the hand
def test_a_log_cut_short_by_a_kill_resumes_and_a_damaged_record_is_refused(tmp_path):
    path = checkpoint(tmp_path)
    out = tmp_path / "eval"
    out.mkdir()
    first = {"job_gripper": "G0", "gripper": "G0", "object": "block", "seed": EVALUATION_SEEDS.start}
    first |= {"success": True, "cause": "success", "collisions": 0, "reflex": False, "min_clearance_m": 0.02}
    log = out / "episodes.jsonl"
    log.write_text(json.dumps(first) + "\n" + '{"job_gripper": "G0", "obj')  # killed mid-line
    assert read_episode_log(out) == {("G0", "block", EVALUATION_SEEDS.start): first}
    log.write_text('{"job_gripper": "G0", "obj\n' + json.dumps(first) + "\n")
    with pytest.raises(EvaluationError, match="episodes.jsonl:1: not an episode record"):
        evaluate(spec(path, workers=1))
    log.unlink()
    (out / "protocol.json").write_text("{not json")
    with pytest.raises(EvaluationError, match="protocol.json: not a protocol record"):
        evaluate(spec(path, workers=1))
    (out / "protocol.json").write_text(json.dumps({"schema_version": 99}))
    with pytest.raises(EvaluationError, match="schema_version 99"):
        evaluate(spec(path, workers=1))


def test_a_worker_that_cannot_set_up_its_policy_fails_the_evaluation_naming_why(tmp_path):
    from gadp_stack.experiments import evaluate as evaluation

    missing = dataclasses.replace(spec(tmp_path / "x"), checkpoint=tmp_path / "gone.safetensors")
    evaluation._init(missing, False)
    try:
        with pytest.raises(EvaluationError, match="could not set up the policy: CheckpointError"):
            evaluation._episode(("G0", "block", 0, EVALUATION_SEEDS.start))
    finally:
        evaluation._worker.clear()


@pytest.mark.slow  # check_cells builds the emulator to measure the hand
def test_an_unreachable_ray_cluster_is_refused_before_the_folder_is_written(tmp_path):
    path = checkpoint(tmp_path)
    with pytest.raises(EvaluationError, match="--ray 127.0.0.1:1: no Ray head answers there"):
        evaluate(spec(path, ray_address="127.0.0.1:1"))
    assert not (tmp_path / "eval" / "protocol.json").exists()


def test_a_record_of_an_unknown_schema_version_is_refused_not_guessed(tmp_path):
    path = checkpoint(tmp_path)
    newer = {**protocol_for(spec(path)), "schema_version": SCHEMA_VERSION + 1}
    with pytest.raises(RecordVersionError, match=f"schema_version {SCHEMA_VERSION + 1}"):
        protocol_differences(newer, protocol_for(spec(path)))
    document = tmp_path / "episodes.json"
    document.write_text(json.dumps({"schema_version": "2b", "protocol": {}, "episodes": []}))
    with pytest.raises(RecordVersionError, match="schema_version '2b'"):
        read_episodes(document)


@pytest.mark.parametrize(
    ("options", "named"),
    [
        ({"trials": 0}, "--trials 0: expected at least 1"),
        ({"workers": 0}, "--workers 0: expected at least 1"),
        ({"objects": ("procedural",)}, "--objects procedural: procedural shapes"),
        ({"objects": ("mug",)}, "--objects 'mug': unknown object"),
        ({"objects": ()}, "--objects ''"),
        ({"grippers": ("G0", "G0")}, "a gripper is named twice"),
        ({"grippers": ("",)}, "--grippers ''"),
        ({"mode": "fast"}, "--mode 'fast'"),
        ({"videos": 3}, "--videos 3: expected 0..1"),
        ({"ray_address": " "}, "--ray ''"),
        ({"errors": BuildErrors(tcp_length_m=float("nan"))}, "--calibration-error-mm nan"),
        ({"device": "tpu"}, "--device 'tpu'"),
    ],
)
def test_every_bad_option_is_refused_by_the_spec_naming_it(tmp_path, options, named):
    fields = {"trials": 1, **options}
    with pytest.raises(EvaluationError, match=re.escape(named)):
        EvalSpec(
            checkpoint=tmp_path / "policy.safetensors",
            out=tmp_path / "eval",
            grippers=fields.pop("grippers", ("G0",)),
            objects=fields.pop("objects", ("block",)),
            **fields,
        )


def test_a_missing_checkpoint_or_profile_is_refused_naming_it(tmp_path):
    with pytest.raises(EvaluationError, match="--checkpoint .*missing.safetensors: not a readable"):
        protocol_for(spec(tmp_path / "missing.safetensors"))
    with pytest.raises(EvaluationError, match="--grippers lab/G9.yaml"):
        check_cells(dataclasses.replace(spec(tmp_path / "x"), grippers=("lab/G9.yaml",)))


def test_obstacles_are_in_the_protocol_and_its_header_and_one_that_breaks_a_rule_is_refused(tmp_path):
    path = checkpoint(tmp_path)
    plain = protocol_for(spec(path))
    walled = protocol_for(spec(path, obstacles=("0.36,0.03,0,0.64,0.05,0.08",)))
    wall = {"name": "obstacle0", "min_m": [0.36, 0.03, 0.0], "max_m": [0.64, 0.05, 0.08]}
    assert plain["obstacles"] == [] and walled == {**plain, "obstacles": [wall]}
    assert "obstacle obstacle0 (0.36, 0.03, 0.0)..(0.64, 0.05, 0.08) m" in protocol_header(walled)
    assert "in the scene" not in protocol_header(plain)
    with pytest.raises(EvaluationError, match=r"--obstacle #1 = '0.36,0.03,0': expected six numbers"):
        spec(path, obstacles=("0.36,0.03,0",))
    with pytest.raises(
        EvaluationError,
        match=r"--obstacle with --objects block: scene.obstacles\[0\] .*overlaps the object region",
    ):
        spec(path, obstacles=("0.45,-0.1,0,0.5,-0.05,0.05",))


def test_a_version_7_record_ran_without_obstacles(tmp_path):
    now = protocol_for(spec(checkpoint(tmp_path)))
    version_7 = {k: v for k, v in now.items() if k != "obstacles"} | {"schema_version": 7}
    assert protocol_differences(version_7, now) == []
    wall = [{"name": "obstacle0", "min_m": [0.36, 0.03, 0.0], "max_m": [0.64, 0.05, 0.08]}]
    assert protocol_differences(version_7, {**now, "obstacles": wall}) == ["obstacles"]


def test_an_obstacle_clear_of_the_block_but_not_of_a_longer_object_is_refused_naming_it(tmp_path):
    # The wall at y 0.03 - 0.05 m clears the block's reach from the region (y <= -0.02 + 0.035 m),
    # not the lying bottle's: each object of the evaluation is checked, not only the first.
    wall = ("0.36,0.03,0,0.64,0.05,0.08",)
    dataclasses.replace(spec(checkpoint(tmp_path)), obstacles=wall)
    with pytest.raises(
        EvaluationError, match=r"--obstacle with --objects bottle: .*overlaps the object region"
    ):
        dataclasses.replace(spec(checkpoint(tmp_path)), objects=("block", "bottle"), obstacles=wall)
