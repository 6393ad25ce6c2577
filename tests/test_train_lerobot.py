"""`gadp train` from LeRobot datasets (training/lerobot_data.py): the round trip collect -> export
-> train gives the zarr's samples, every one, and the zarr's record of what was trained on; LeRobot
datasets recorded by LeRobot's own recorder without a feature, with a mistyped one, or without
the episodes' `source/*` columns are refused, each named, exit 2. LeRobot reads them in
.venv-lerobot (scripts/setup.sh makes it)."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from conftest import gadp_env
from gadp_stack.cli import main
from gadp_stack.core import GripperProfile
from gadp_stack.data.collect import collect
from gadp_stack.data.lerobot_export import export_lerobot
from gadp_stack.data.lerobot_source import ACTION_NAMES, STATE_NAMES
from gadp_stack.experiments.evaluate import trained_seeds
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.paths import GGCNN_WEIGHTS, GRIPPER_DIR, REPO_ROOT
from gadp_stack.policy.config import method_config
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.training.lerobot_data import LEROBOT_PYTHON, LeRobotDataError
from gadp_stack.training.policy_data import DemoDataset, open_training_data, provenance


@pytest.fixture(scope="module")
def lerobot(tmp_path_factory):
    """LeRobot's caches (datasets' arrow files) in the test's folder; the venv present."""
    if not LEROBOT_PYTHON.exists():
        pytest.fail(f"{LEROBOT_PYTHON} is missing: scripts/setup.sh makes it (scripts/setup-lerobot.sh)")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HF_HOME", str(tmp_path_factory.mktemp("hf")))
        yield


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    """Two expert episodes, the cpu preset's 512 points, small cameras."""
    out = tmp_path_factory.mktemp("collect") / "demos.zarr"
    cfg = SimConfig(render=True, point_count=512, scene=SceneConfig(front_size=(60, 80), wrist_size=(24, 32)))
    outcomes = collect(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), 2, out, cfg)
    assert all(o["success"] for o in outcomes), "the expert succeeds: both episodes are trained on"
    return out


@pytest.fixture(scope="module")
def exported(collected, tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "lerobot"
    export_lerobot(collected, out, show_progress=False)
    return out


def gadp_train(*args: str) -> subprocess.CompletedProcess:
    """`gadp train ARGS` on the CPU in a process of its own, LeRobot's caches in the test's."""
    return subprocess.run(
        [sys.executable, "-m", "gadp_stack.cli", "train", *args, "--device", "cpu"],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env={**gadp_env(None), "HF_HOME": os.environ["HF_HOME"]},
        timeout=600,
    )


def without_path(record: dict) -> dict:
    return {k: v for k, v in record.items() if k != "path"}


@pytest.mark.slow  # the emulator collects the dataset
def test_the_export_gives_the_zarrs_samples_every_one(lerobot, collected, exported):
    cfg = method_config("ours", "cpu")
    pipeline = ObservationPipeline(cfg, GraspPredictor(GGCNN_WEIGHTS))
    from_zarr = DemoDataset([collected], cfg, pipeline)
    from_lerobot = DemoDataset([exported], cfg, pipeline)
    assert len(from_lerobot) == len(from_zarr) > 0
    for k in range(len(from_zarr)):
        zarr_sample, lerobot_sample = from_zarr[k], from_lerobot[k]
        assert zarr_sample.keys() == lerobot_sample.keys() == {"points", "state", "map", "action"}
        for key, value in zarr_sample.items():
            assert torch.equal(lerobot_sample[key], value), f"sample {k}: {key}"
    assert torch.equal(from_lerobot.rows, from_zarr.rows)
    assert from_zarr.map.any(), "G* marks a grasp somewhere: the maps compared are not all blank"
    assert [without_path(p) for p in from_lerobot.provenance] == [
        without_path(p) for p in from_zarr.provenance
    ]
    assert without_path(provenance(exported)) == without_path(provenance(collected))


@pytest.mark.slow  # the emulator collects the dataset; training
def test_gadp_train_trains_from_the_export_and_records_its_episodes(lerobot, collected, exported, tmp_path):
    out = tmp_path / "p.safetensors"
    r = gadp_train(
        "--data", str(exported), "--self-filter", "--steps", "2", "--batch", "4", "--out", str(out)
    )
    assert r.returncode == 0, r.stderr[-4000:]
    record = json.loads(out.with_suffix(".json").read_text())["record"]
    assert record["steps"] == 2
    # What `gadp eval` refuses to evaluate on: the zarr's seeds, objects and grippers.
    assert [without_path(p) for p in record["training_data"]] == [without_path(provenance(collected))]
    assert record["training_data"][0]["path"] == str(exported)
    assert trained_seeds(out) == set(provenance(collected)["seeds"]), "read from the checkpoint itself"


def record_with_lerobot(tmp_path, datasets: dict) -> None:
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({str(tmp_path / name): d for name, d in datasets.items()}))
    r = subprocess.run(
        [str(LEROBOT_PYTHON), str(REPO_ROOT / "tests" / "lerobot_recorder.py"), str(spec)],
        capture_output=True,
        text=True,
        env={"PATH": "/usr/bin:/bin", "HF_HOME": os.environ["HF_HOME"], "HF_HUB_OFFLINE": "1"},
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-4000:]


def vector(names) -> dict:
    return {"dtype": "float32", "shape": [len(names)], "names": list(names)}


def array(dtype: str, shape: list[int], names: list[str]) -> dict:
    return {"dtype": dtype, "shape": shape, "names": names}


CLOUD = array("float32", [16, 3], ["points", "xyz"])
DEPTH = array("float32", [4, 5], ["height", "width"])
# Two episodes' records, as a team adds them to the episode metadata of its own recording.
RECORDS = {
    "source/seed": [7, 8],
    "source/success": [True, False],
    "source/object": ["block", "block"],
    "source/gripper": ["G0", "G0"],
    "source/object_pose": [[0.5, 0.0, 0.1], [0.52, 0.01, 0.0]],
    "source/start_offset_m": [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]],
    "source/wrist_self_filter": [True, True],
}
# Recorded by LeRobot's own recorder: the dataset, and what its refusal names (every item).
REFUSED = {
    "no-depth": (
        {"features": {"observation.state": vector(STATE_NAMES), "action": vector(ACTION_NAMES)}},
        [
            "observation.point_cloud: missing; expected float32 (P, 3)",
            "observation.wrist_depth: missing; expected float32 (H, W)",
            *(f"meta/episodes: no column {c}; expected" for c in RECORDS),
        ],
    ),
    "mistyped": (
        {
            "features": {
                "observation.state": vector(STATE_NAMES[:-1]),
                "action": array("float32", [2, 4], ["rows", "columns"]),
                "observation.point_cloud": array("float32", [16, 2], ["points", "xy"]),
                "observation.wrist_depth": array("int16", [4, 5], ["height", "width"]),
            },
            "episodes": {
                **RECORDS,
                "source/seed": ["seven", "eight"],
                "source/object_pose": [[0.5, 0.0]] * 2,
            },
        },
        [
            "observation.state: names ['x', 'y', 'z', 'roll', 'pitch', 'yaw'] lack width; expected float32 "
            "(n,) with names including x, y, z, roll, pitch, yaw, width",
            "action: shape [2, 4], expected float32 (n,) with names including dx",
            "observation.point_cloud: shape [16, 2], expected float32 (P, 3)",
            "observation.wrist_depth: dtype int16, expected float32 (H, W)",
            "meta/episodes: source/seed of episode 0 is 'seven'; expected an int",
            "meta/episodes: source/object_pose of episode 0 is [0.5, 0.0]; expected 3 numbers",
        ],
    ),
}
# A team's recording: the state and action hold more than the policy reads, in another order.
STATE_OF_A_TEAM = ["joint_1", "width", "yaw", "pitch", "roll", "z", "y", "x"]
ACTION_OF_A_TEAM = ["close", "open", "dyaw", "dpitch", "droll", "dz", "dy", "dx", "joint_1"]
TEAM = {
    "features": {
        "observation.state": vector(STATE_OF_A_TEAM),
        "action": vector(ACTION_OF_A_TEAM),
        "observation.point_cloud_self_filtered": CLOUD,
        "observation.wrist_depth": DEPTH,
    },
    "episodes": RECORDS,
}


@pytest.mark.slow  # LeRobot's recorder, and `gadp train` checking each dataset through LeRobot
def test_lerobot_recordings_lacking_or_mistyping_what_training_reads_are_refused_each_named(
    lerobot, tmp_path
):
    record_with_lerobot(tmp_path, {name: dataset for name, (dataset, _) in REFUSED.items()})
    for name, (_, named) in REFUSED.items():
        out = tmp_path / f"{name}.safetensors"
        r = gadp_train("--data", str(tmp_path / name), "--out", str(out))
        assert r.returncode == 2, (name, r.stderr[-4000:])
        assert r.stderr.startswith(f"refused: {tmp_path / name}: refused as training data"), r.stderr
        for item in named:
            assert f"\n  - {item}" in r.stderr, (name, item, r.stderr)
        assert f"{len(named)} problem(s)" in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert not out.exists()


@pytest.mark.slow  # LeRobot's recorder and reader
def test_a_recordings_state_and_action_are_mapped_by_element_name(lerobot, tmp_path):
    record_with_lerobot(tmp_path, {"team": TEAM})
    recorded = np.load(tmp_path / "team.frames.npz")
    keys = ("state", "action", "point_cloud_self_filtered", "wrist_depth")
    data = open_training_data(tmp_path / "team", keys)
    state = [STATE_OF_A_TEAM.index(n) for n in STATE_NAMES]
    action = [ACTION_OF_A_TEAM.index(n) for n in ACTION_NAMES]
    np.testing.assert_array_equal(data.frames["state"], recorded["observation.state"][:, state])
    np.testing.assert_array_equal(data.frames["action"], recorded["action"][:, action])
    for key in ("point_cloud_self_filtered", "wrist_depth"):
        np.testing.assert_array_equal(data.frames[key], recorded[f"observation.{key}"])
    assert data.episode_ends.tolist() == [3, 6]
    assert data.provenance() == {
        "path": str(tmp_path / "team"),
        "objects": ["block"],
        "grippers": ["G0"],
        "seeds": [7],  # the successful episode's
        "object_poses": [[0.5, 0.0, 0.1]],
        "start_offsets_m": [[0.0, 0.0, 0.0]],
        "wrist_self_filter": True,
    }
    # Frames missing from the folder: LeRobot would fetch them from the Hub; named instead.
    shutil.rmtree(tmp_path / "team" / "data")
    with pytest.raises(
        LeRobotDataError, match="team: LeRobot's LeRobotDataset cannot read it: files of the "
    ):
        open_training_data(tmp_path / "team", keys)


def test_a_camera_method_is_refused_for_a_lerobot_dataset(tmp_path, capsys, monkeypatch):
    """Before LeRobot is started: the RGB baselines read camera images, which a LeRobot dataset
    holds as lossy video."""
    (tmp_path / "lerobot" / "meta").mkdir(parents=True)
    (tmp_path / "lerobot" / "meta" / "info.json").write_text("{}")
    monkeypatch.setenv("MALLOC_MMAP_MAX_", "0")
    args = ["train", "--data", str(tmp_path / "lerobot"), "--method", "dp", "--out", str(tmp_path / "p")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "trains on data/wrist_rgb, data/front_rgb (camera RGB)" in err, err
    assert "from the `gadp collect` zarr" in err, err
