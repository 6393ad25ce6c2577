"""GG-CNN's training data never shows the test conditions: G0 only, the block and procedural
shapes, never the banana or another gripper; evaluation renders use seeds of their own."""

import json
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from gadp_stack.core import GripperProfile
from gadp_stack.data import grasp_labels as labels
from gadp_stack.data.grasp_labels import (
    EVAL_SEEDS,
    TRAIN_SEEDS,
    WIDTH_SCALE_M,
    render_eval_set,
    render_training_set,
)
from gadp_stack.paths import BASE_GRIPPER, GRIPPER_DIR, REPO_ROOT
from gadp_stack.seeds import COLLECTION_SEEDS, EVALUATION_SEEDS, GRASP_LABEL_SEEDS
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.grippers import build_gripper, lowest_point_z
from gadp_stack.sim.scene import SHAPE_KINDS, ProceduralShape, SceneConfig, build_scene
from gadp_stack.training.ggcnn import train

SMALL = SceneConfig(wrist_size=(48, 64))


@pytest.fixture
def built_cells(monkeypatch):
    """(gripper, object) of every sim the label renderer builds: what was really mounted."""
    built = []
    real = labels.PandaSim

    def spy(profile, config):
        built.append((profile.name, config.scene.object, config.scene.shape))
        return real(profile, config)

    monkeypatch.setattr(labels, "PandaSim", spy)
    return built


@pytest.mark.slow
def test_training_renders_mount_only_g0_on_the_block_and_procedural_shapes(built_cells):
    data = render_training_set(8, seed=0, scene=SMALL, samples_per_shape=2)
    assert len(data) == 8 and data.depth.shape == (8, 48, 64)
    assert set(data.gripper) == {"G0"} and {name for name, *_ in built_cells} == {"G0"}
    assert "banana" not in data.object and all(obj != "banana" for _, obj, _ in built_cells)
    assert data.object.count("block") == 2  # BLOCK_FRACTION of 8, the rest on three shapes
    assert [s.kind for s in data.shapes] == list(SHAPE_KINDS) and set(data.object) == {"block", *SHAPE_KINDS}
    assert [shape for *_, shape in built_cells if shape is not None] == data.shapes
    assert np.all((data.reset_seed >= TRAIN_SEEDS[0]) & (data.reset_seed < TRAIN_SEEDS[1]))
    # Labels: quality on the object near its axis, the width map holds its width across the jaws.
    positive = data.quality > 0.5
    assert sum(q.any() for q in positive) >= 6
    expected = np.array([0.05] + [s.width_m for s in data.shapes]) / WIDTH_SCALE_M
    assert np.abs(data.width[positive][:, None] - expected[None]).min(axis=1).max() < 1e-6
    np.testing.assert_allclose(data.cos[positive] ** 2 + data.sin[positive] ** 2, 1.0, atol=1e-5)


@pytest.mark.slow
def test_labels_mark_the_object_where_the_depth_image_shows_it():
    # The block's top face (z = 5 cm) covers the disk around its axis: every labelled pixel must
    # see it in the depth image too, else labels and image are out of register.
    scene = replace(SMALL, randomize_object=True, object_region=labels.LABEL_OBJECT_REGION)
    cell = labels._LabelCell(GripperProfile.load(BASE_GRIPPER), scene)
    rng = np.random.default_rng(0)
    try:
        for seed in range(4):
            depth, quality, *_ = cell.render(rng, seed)
            world = cell.wrist.points_world(cell.sim.data, depth).reshape(*depth.shape, 3)
            z = world[quality > 0.5][:, 2]
            assert len(z) > 10 and np.mean(np.abs(z - 0.05) < 0.004) > 0.95, (seed, len(z), np.median(z))
    finally:
        cell.close()


@pytest.mark.slow
def test_held_out_and_evaluation_renders_use_seeds_disjoint_from_training(built_cells):
    held_out = render_training_set(4, seed=0, scene=SMALL, held_out=True, samples_per_shape=4)
    train_shapes = render_training_set(4, seed=0, scene=SMALL, samples_per_shape=4).shapes
    assert held_out.shapes != train_shapes  # new shapes, not the training pool
    g5 = GripperProfile.load(GRIPPER_DIR / "G5.yaml")
    banana = render_eval_set(2, seed=0, gripper=g5, obj="banana", scene=SMALL)
    assert banana.gripper == ["G5", "G5"] and banana.object == ["banana", "banana"]
    for data in (held_out, banana):
        assert np.all((data.reset_seed >= EVAL_SEEDS[0]) & (data.reset_seed < EVAL_SEEDS[1]))
    # Both halves of the label renders' own range: apart from demonstrations and policy evaluations.
    assert TRAIN_SEEDS[1] <= EVAL_SEEDS[0]
    assert GRASP_LABEL_SEEDS.start == TRAIN_SEEDS[0] and EVAL_SEEDS[1] == GRASP_LABEL_SEEDS.stop
    assert max(COLLECTION_SEEDS.stop, EVALUATION_SEEDS.stop) <= GRASP_LABEL_SEEDS.start
    with pytest.raises(ValueError, match="obj = 'procedural'"):
        render_eval_set(1, seed=0, gripper=g5, obj="procedural")


SHAPES = [
    ProceduralShape.box(0.03, 0.07, 0.08),
    ProceduralShape.cylinder(0.05, 0.03),
    ProceduralShape.capsule(0.025, 0.1),
]


@pytest.mark.slow
@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.kind)
def test_procedural_shapes_build_and_rest_on_the_table(shape):
    scene = SceneConfig(object="procedural", shape=shape, randomize_object=True, object_yaw_range_rad=np.pi)
    sim = PandaSim(GripperProfile.load(BASE_GRIPPER), SimConfig(render=False, scene=scene))
    sim.reset(seed=5)
    m, d = sim.model, sim.data
    geoms = sorted(sim.cell.object_geoms)
    assert m.body(sim.object_body).name == "object" and [m.geom(g).name for g in geoms] == ["object_geom"]
    assert abs(min(lowest_point_z(m, d, g) for g in geoms)) < 2e-3
    pos, _ = sim.object_pose()
    assert abs(pos[2] - shape.height_m / 2) < 2e-3
    for _ in range(50):  # half a second more: it stays where it was put
        sim.hold_tick()
    assert np.linalg.norm(sim.object_pose()[0] - pos) < 2e-3
    sim.close()


def object_geom_names(obj: str) -> list[str]:
    m = build_scene(build_gripper(GripperProfile.load(BASE_GRIPPER)), SceneConfig(object=obj)).compile()
    return [m.geom(g).name for g in range(m.ngeom) if m.geom_bodyid[g] == m.body("object").id]


def test_block_and_banana_are_built_as_before():
    assert object_geom_names("block") == ["object_geom"]
    assert object_geom_names("banana") == [f"object_geom{i}" for i in range(5)]
    block = build_scene(build_gripper(GripperProfile.load(BASE_GRIPPER)), SceneConfig()).compile()
    np.testing.assert_allclose(block.geom("object_geom").size, [0.025] * 3)
    assert block.geom("object_geom").type == mujoco.mjtGeom.mjGEOM_BOX


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: ProceduralShape("cone", 0.03, 0.03, 0.05), "shape.kind"),
        (lambda: ProceduralShape.box(0.2, 0.2, 0.05), "shape.width_m"),
        (lambda: ProceduralShape.box(float("nan"), 0.05, 0.05), "shape.width_m"),
        (lambda: ProceduralShape.box(0.04, 0.03, 0.05), "shape.length_m"),
        (lambda: ProceduralShape.box(0.03, 0.05, 0.5), "shape.height_m"),
        (lambda: ProceduralShape("cylinder", 0.03, 0.05, 0.05), "shape.length_m"),
        (lambda: ProceduralShape("capsule", 0.03, 0.08, 0.05), "shape.height_m"),
        (lambda: ProceduralShape.capsule(0.03, 0.03), "shape.length_m"),
        (lambda: SceneConfig(object="procedural"), "scene.shape"),
        (lambda: SceneConfig(object="block", shape=ProceduralShape.box(0.03, 0.05, 0.05)), "scene.shape"),
        (lambda: SceneConfig(object="sphere"), "scene.object"),
    ],
)
def test_bad_shape_parameters_are_refused_naming_the_field(make, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        make()


@pytest.mark.slow
def test_train_record_names_the_training_set_and_the_transfer_per_gripper(tmp_path):
    out = tmp_path / "ggcnn.safetensors"
    record = train(6, 1, 4, 0, out, eval_samples=1, eval_grippers=["G0", "G4"])
    assert out.is_file() and json.loads(out.with_suffix(".json").read_text()) == record
    assert record["train_grippers"] == ["G0"]
    assert "banana" not in record["train_objects"] and record["train_objects"][0] == "block"
    assert set(record["transfer"]) == {"block", "banana"}
    for per_gripper in record["transfer"].values():
        assert set(per_gripper) == {"G0", "G4"}
        for figures in per_gripper.values():
            assert 0.0 <= figures["precision_q07"] <= 1.0 and 0.0 <= figures["recall_q07"] <= 1.0
    assert record["train_reset_seed_range"][1] <= record["eval_reset_seed_range"][0]
    kept = ("command", "seed", "samples", "held_out_precision_q07", "held_out_recall_q07", "train_seconds")
    assert all(key in record for key in kept) and record["torch"]


def test_the_shipped_network_was_trained_on_g0_only_and_measured_on_every_gripper():
    record = json.loads((REPO_ROOT / "models" / "ggcnn" / "ggcnn.json").read_text())
    assert record["train_grippers"] == ["G0"] and "banana" not in record["train_objects"]
    shipped = sorted(p.stem for p in GRIPPER_DIR.glob("G*.yaml"))
    assert all(sorted(record["transfer"][obj]) == shipped for obj in ("block", "banana"))
