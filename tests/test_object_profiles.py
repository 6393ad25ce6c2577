"""Object profiles through the Python API, the CLI and the evaluation: the shipped objects, one
invalid fixture per rule (each refused by the core naming the field), the committed schema, the
typed view, and what `gadp eval` accepts and refuses."""

import json
import math
import pickle
import re
from pathlib import Path

import jsonschema
import msgspec
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import refused_field, run_gadp
from gadp_stack.core import ObjectError, ObjectProfile, object_json_schema
from gadp_stack.experiments.evaluate import protocol_for
from gadp_stack.experiments.spec import EvalSpec, EvaluationError
from gadp_stack.object_profile import ObjectSpec, load_object, shipped_objects, spec_of
from gadp_stack.paths import OBJECT_DIR, OBJECT_SCHEMA, REPO_ROOT
from gadp_stack.policy.config import shipped_checkpoint
from gadp_stack.seeds import EVALUATION_SEEDS
from gadp_stack.sim.scene import SceneConfig

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "objects"
INVALID = sorted(FIXTURES.glob("invalid-*.yaml"))
VALID = sorted(OBJECT_DIR.glob("*.yaml")) + sorted(FIXTURES.glob("valid-*.yaml"))
SCHEMA = json.loads(OBJECT_SCHEMA.read_text())


def test_the_committed_schema_is_the_core_s():
    assert OBJECT_SCHEMA.read_text() == object_json_schema()


@pytest.mark.parametrize("path", VALID, ids=lambda p: p.name)
def test_valid_objects_load_and_conform_to_the_committed_schema(path):
    obj = ObjectProfile.load(path)
    jsonschema.validate(yaml.safe_load(path.read_text()), SCHEMA)
    assert spec_of(obj).name == obj.name and obj.split in ("training", "evaluation")


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_each_invalid_fixture_is_refused_naming_its_field(path):
    with pytest.raises(ObjectError) as refused:
        ObjectProfile.load(path)
    assert refused.value.field == refused_field(path), str(refused.value)
    assert refused.value.file == str(path) and str(path) in str(refused.value)


def test_there_is_an_invalid_fixture_for_every_rule_the_core_checks():
    assert len(INVALID) >= 20
    assert len({refused_field(p) for p in INVALID}) >= 15


def test_the_typed_view_reads_every_field_and_round_trips():
    for obj in shipped_objects():
        assert isinstance(spec_of(obj), ObjectSpec)
        assert json.loads(obj.to_json()) == json.loads(msgspec.json.encode(spec_of(obj)))
        back = ObjectProfile.from_yaml(obj.to_json())  # JSON is YAML: the same object, the same id
        assert back == obj and back.id == obj.id
        pickled = pickle.loads(pickle.dumps(obj))
        assert pickled == obj and hash(pickled) == hash(obj)


def test_the_block_is_for_training_and_the_banana_for_evaluation_only():
    splits = {o.name: o.split for o in shipped_objects()}
    assert splits["block"] == "training" and splits["banana"] == "evaluation"


def test_a_name_resolves_under_configs_objects_and_a_path_as_itself(tmp_path):
    copy = tmp_path / "mine.yaml"
    copy.write_text((OBJECT_DIR / "banana.yaml").read_text())
    assert load_object(str(copy)) == load_object("banana")
    with pytest.raises(ObjectError, match="cannot read object profile"):
        load_object("no-such-object")


def test_a_scene_reads_its_object_file_and_refuses_a_bad_one_naming_the_field():
    assert SceneConfig(object="banana").object_profile == load_object("banana")
    with pytest.raises(ValueError, match=r"scene.object = .*invalid-mass.yaml.*mass_kg"):
        SceneConfig(object=str(FIXTURES / "invalid-mass.yaml"))


def test_objects_list_and_check_and_exit_2_on_a_refused_file():
    r = run_gadp("objects", "list", "--json")
    assert r.returncode == 0, r.stderr
    listed = {o["name"]: o for o in json.loads(r.stdout)["valid"]}
    assert listed["block"]["split"] == "training" and listed["block"]["size_mm"] == [50.0, 50.0, 50.0]
    r = run_gadp("objects", "check", "--json", str(FIXTURES / "invalid-rgba.yaml"))
    assert r.returncode == 2
    (refused,) = json.loads(r.stdout)["refused"]
    assert refused["field"] == "rgba[0]"


def spec(objects, **options):
    return EvalSpec(
        checkpoint=shipped_checkpoint("ours"),
        out=Path("/nonexistent"),
        grippers=("G0",),
        objects=tuple(objects),
        trials=1,
        first_seed=EVALUATION_SEEDS.start,
        **options,
    )


def test_gadp_eval_takes_object_names_and_paths_and_refuses_others_naming_them():
    path = str(OBJECT_DIR / "banana.yaml")
    assert [o.name for o in spec(["block", path]).object_profiles] == ["block", "banana"]
    with pytest.raises(EvaluationError, match=r"--objects .*invalid-mass.yaml: .*mass_kg"):
        spec([str(FIXTURES / "invalid-mass.yaml")])
    with pytest.raises(
        EvaluationError, match="--objects 'mug': unknown object, expected one of ball, banana, "
    ):
        spec(["mug"])
    with pytest.raises(EvaluationError, match="--objects /no/mug.yaml: .*cannot read object profile"):
        spec(["/no/mug.yaml"])
    with pytest.raises(EvaluationError, match="--objects procedural: procedural shapes"):
        spec(["procedural"])
    with pytest.raises(EvaluationError, match="distinct"):
        spec(["block", "block"])


def test_an_evaluation_object_the_checkpoint_trained_on_is_refused_as_unseen(tmp_path):
    """The shipped checkpoint trained on the block; a copy of the block's file kept for evaluation
    cannot be reported as an object it never saw."""
    claimed = tmp_path / "block.yaml"
    claimed.write_text(
        (OBJECT_DIR / "block.yaml").read_text().replace("split: training", "split: evaluation")
    )
    assert protocol_for(spec(["block", "banana"]))["train_objects"] == ["block"]
    with pytest.raises(
        EvaluationError, match="--objects block: .*split: evaluation.*cannot be reported as unseen"
    ):
        protocol_for(spec([str(claimed)]))


def test_the_width_across_the_jaw_is_the_objects_section_at_the_worst_yaw():
    """A ball is its diameter across the jaw at any yaw; a long bar lying across the jaw is its
    slice, which grows with the yaw as a rotated rectangle's does within the pads' band
    (w / cos + 2 b tan)."""
    from gadp_stack.cell_profile import default_cell
    from gadp_stack.sim.object_check import (
        JAW_BAND_HALF_WIDTH_M,
        jaw_fits,
        widest_section_m,
    )

    ball = load_object("ball")
    for yaw in (0.0, 0.3, 1.2):
        assert widest_section_m(ball, OBJECT_DIR, yaw) == pytest.approx(0.06, abs=1e-9)
    bar = ObjectProfile.from_yaml(
        (FIXTURES / "valid-every-geom.yaml")
        .read_text()
        .split("geoms:")[0]
        .replace("placement_yaw_rad: -3.14", "")
        + "geoms:\n  - {type: box, half_size_m: [0.01, 0.1, 0.02]}\n"
    )  # 2 cm wide along body x, 20 cm long along body y: turned a quarter, it lies across the jaw
    bar_across = ObjectProfile.from_yaml(
        bar.to_json().replace('"placement_yaw_rad":0.0', '"placement_yaw_rad":1.5707963267948966')
    )
    b, w = JAW_BAND_HALF_WIDTH_M, 0.02
    for yaw in (0.0, 0.3):
        slice_m = w / math.cos(yaw) + 2 * b * math.tan(yaw)
        assert widest_section_m(bar_across, OBJECT_DIR, yaw) == pytest.approx(slice_m, abs=2e-3)
    fits = {j.gripper: j.fits for j in jaw_fits(load_object("bowl"), OBJECT_DIR, default_cell())}
    assert fits["G4"] is True and fits["G1"] is True  # the bowl's 16 walls span 65.3 mm: G4 opens 75


@settings(max_examples=100, deadline=None)
@given(
    kind=st.sampled_from(["capsule", "cylinder", "box", "sphere"]),
    quat=st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(v * v for v in q) > 0.1),
)
def test_the_exact_lowest_point_is_the_lowest_point_of_the_surface(kind, quat):
    """Law: `exact_lowest_z` equals the lowest of many points sampled on the geom's surface, to the
    sampling's resolution, whatever its turn."""
    import mujoco
    import numpy as np

    from gadp_stack.sim.geometry import exact_lowest_z

    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b", pos=[0, 0, 0.5], quat=list(quat))
    sizes = {
        "capsule": [0.02, 0.05, 0],
        "cylinder": [0.03, 0.04, 0],
        "box": [0.01, 0.02, 0.03],
        "sphere": [0.03, 0, 0],
    }
    body.add_geom(type=getattr(mujoco.mjtGeom, f"mjGEOM_{kind.upper()}"), size=sizes[kind])
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    rng = np.random.default_rng(0)
    r, h = sizes[kind][0], sizes[kind][1]
    if kind == "box":
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * sizes[kind]
        local = corners
    else:
        u = rng.normal(size=(20000, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        if kind == "sphere":
            local = r * u
        elif kind == "capsule":
            local = r * u + np.array([0, 0, h]) * np.sign(u[:, 2:3])
        else:  # the cylinder's rims
            a = rng.uniform(0, 2 * np.pi, 20000)
            local = np.stack([r * np.cos(a), r * np.sin(a), h * np.sign(rng.uniform(-1, 1, 20000))], axis=1)
    world_z = local @ d.geom_xmat[0].reshape(3, 3)[2] + d.geom_xpos[0][2]
    exact = exact_lowest_z(m, d, np.array([0]))
    assert exact <= world_z.min() + 1e-9  # the model keeps sizes to float precision
    assert world_z.min() - exact < 2e-4


@pytest.mark.slow  # builds the emulator
def test_sim_check_passes_a_suite_object_and_refuses_a_mesh_built_off_its_stated_extent(tmp_path):
    r = run_gadp("sim", "check", "--object", "bottle", "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    (check,) = json.loads(r.stdout)
    assert all(c["ok"] for c in check["checks"]) and all(j["fits"] for j in check["jaws"])
    wrong = tmp_path / "bottle.yaml"
    wrong.write_text(
        (OBJECT_DIR / "bottle.yaml").read_text().replace("scale: [1.0, 1.0, 0.75]", "scale: [1.0, 1.0, 1.0]")
    )
    r = run_gadp("sim", "check", "--object", str(wrong), "--json")
    assert r.returncode == 1
    (check,) = json.loads(r.stdout)
    builds = check["checks"][0]
    assert not builds["ok"] and str(wrong) in builds["measured"] and "geoms[0]" in builds["measured"]


def test_a_cell_whose_jaw_is_too_narrow_is_left_out_with_its_reason_and_never_run():
    """The long narrow fixture gripper opens 60 mm: the bowl (65.3 mm across) cannot go between its
    fingers, the block (58.1 mm at the worst yaw) can; G4 (75 mm) takes both."""
    from gadp_stack.experiments.evaluate import protocol_header, runnable_jobs

    narrow = str(REPO_ROOT / "tests" / "fixtures" / "grippers" / "extra-long-narrow.yaml")
    s = EvalSpec(
        checkpoint=shipped_checkpoint("ours"),
        out=Path("/nonexistent"),
        grippers=(narrow, "G4"),
        objects=("block", "bowl"),
        trials=2,
        first_seed=EVALUATION_SEEDS.start,
    )
    protocol = protocol_for(s)
    (left,) = protocol["left_out"]
    assert (left["gripper"], left["object"]) == (narrow, "bowl")
    assert left["reason"] == "the jaw opens 60 mm; the object is 65.3 mm across it at the cell's worst yaw"
    jobs = runnable_jobs(s, protocol)
    assert len(jobs) == len(s.jobs()) - 2 and not [j for j in jobs if j[:2] == (narrow, "bowl")]
    assert f"left out: {narrow} x bowl (the jaw opens 60 mm" in protocol_header(protocol)


def test_a_jaw_that_closes_no_narrower_than_the_object_is_left_out_too():
    """The symmetric rule: G1's fingers stop 35 mm apart, the bar is at most 26.5 mm across the jaw
    at the cell's yaws (its 20 mm width turned 0.3 rad within the pads' band): no grip, left out.
    G0, which closes to 0, takes it."""
    from gadp_stack.cell_profile import default_cell
    from gadp_stack.sim.object_check import jaw_fits

    fits = {j.gripper: j for j in jaw_fits(load_object("bar"), OBJECT_DIR, default_cell())}
    assert not fits["G1"].fits and fits["G0"].fits and fits["G0"].reason == ""
    assert (
        fits["G1"].reason
        == "the jaw closes to 35 mm; the object is at most 26.5 mm across it at the cell's yaws"
    )
    s = EvalSpec(
        checkpoint=shipped_checkpoint("ours"),
        out=Path("/nonexistent"),
        grippers=("G0", "G1"),
        objects=("bar",),
        trials=1,
        first_seed=EVALUATION_SEEDS.start,
    )
    (left,) = protocol_for(s)["left_out"]
    assert (left["gripper"], left["object"], left["reason"]) == ("G1", "bar", fits["G1"].reason)


def test_a_version_5_record_left_nothing_out():
    from gadp_stack.experiments.records import upgraded_protocol

    assert upgraded_protocol({"schema_version": 5, "trials": 1}, "x")["left_out"] == []


def test_an_evaluation_object_the_grasp_network_trained_on_is_refused_as_unseen(tmp_path):
    """GG-CNN's record lists its training objects too (the block and procedural boxes, cylinders,
    capsules): an evaluation object of one of those names is refused for a G* checkpoint."""
    named_box = tmp_path / "box.yaml"
    named_box.write_text((OBJECT_DIR / "bar.yaml").read_text().replace("name: bar", "name: box"))
    with pytest.raises(EvaluationError, match="--objects box: .*models/ggcnn/ggcnn.json was trained on it"):
        protocol_for(spec([str(named_box)]))


def test_a_left_out_cell_shows_a_dash_and_stays_out_of_the_mean():
    from gadp_stack.experiments.evaluate import table

    def episode(gripper, obj, success):
        e = {"job_gripper": gripper, "gripper": gripper, "object": obj, "seed": EVALUATION_SEEDS.start}
        cause = "success" if success else "drop"
        return e | {
            "success": success,
            "cause": cause,
            "collisions": 0,
            "reflex": False,
            "min_clearance_m": 0.02,
        }

    episodes = [episode("G1", "bowl", True), episode("G1", "block", False), episode("G4", "block", True)]
    lines = table(episodes, ["G1", "G4"], ["block", "bowl"]).splitlines()
    assert "| block | 0 | 100 | 50.0 |" in lines and "| bowl | 100 | - | 100.0 |" in lines


@pytest.mark.slow  # builds the emulator
def test_an_object_whose_mesh_file_is_missing_is_refused_before_any_episode(tmp_path):
    from gadp_stack.experiments.evaluate import check_cells

    missing = tmp_path / "can.yaml"
    missing.write_text(
        (OBJECT_DIR / "can.yaml").read_text().replace("meshes/can.stl", "meshes/no-such-can.stl")
    )
    with pytest.raises(EvaluationError, match=f"--objects {re.escape(str(missing))}: .*no-such-can.stl"):
        check_cells(spec(["block", str(missing)]))
