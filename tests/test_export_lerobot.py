"""`gadp export lerobot`: a collected dataset written in LeRobot's v3.0 format. The writer's own
files are checked here with pyarrow, pandas and PyAV; the last test opens the export with
LeRobot's own `LeRobotDataset` in .venv-lerobot (scripts/setup.sh makes it)."""

import json
import os
import shutil
import subprocess
from pathlib import Path
from unittest.mock import ANY

import av
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import zarr

from conftest import run_gadp
from gadp_stack.cli import main
from gadp_stack.core import GripperProfile
from gadp_stack.data.collect import collect
from gadp_stack.data.dataset import DemoWriter
from gadp_stack.data.lerobot_export import UNSTATED_FEATURES, LeRobotExportError, export_lerobot
from gadp_stack.data.lerobot_source import FEATURES
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.scene import SceneConfig

LEROBOT_PYTHON = REPO_ROOT / ".venv-lerobot" / "bin" / "python"
VIDEO_KEYS = {"wrist_rgb": "observation.images.wrist", "front_rgb": "observation.images.front"}
STAT_NAMES = {"min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"}


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    """Two expert episodes at small camera sizes (as tests/test_sim.py collects them)."""
    out = tmp_path_factory.mktemp("collect") / "demos.zarr"
    cfg = SimConfig(render=True, point_count=128, scene=SceneConfig(front_size=(60, 80), wrist_size=(24, 32)))
    collect(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), 2, out, cfg)
    return out


@pytest.fixture(scope="module")
def exported(collected, tmp_path_factory):
    """The export, written by the command line."""
    out = tmp_path_factory.mktemp("export") / "lerobot"
    r = run_gadp("export", "lerobot", str(collected), str(out))
    assert r.returncode == 0, r.stderr
    assert f"wrote {out}: LeRobot v3.0, 2 episodes" in r.stdout
    return out


def source_arrays(path) -> dict[str, np.ndarray]:
    root = zarr.open_group(str(path), mode="r")
    arrays = {k: root[f"data/{k}"][:] for k in ("state", "action", "timestamp", *VIDEO_KEYS)}
    arrays["episode_ends"] = root["meta/episode_ends"][:]
    arrays["records"] = root.attrs["episodes"]
    return arrays


@pytest.mark.slow  # the emulator collects the dataset
def test_the_export_has_lerobots_files_and_the_sources_frames(collected, exported):
    src = source_arrays(collected)
    ends = src["episode_ends"]
    starts = np.concatenate([[0], ends[:-1]])
    frames = int(ends[-1])
    info = json.loads((exported / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"], info["fps"]) == (
        2,
        frames,
        1,
        2,
    )
    assert info["splits"] == {"train": "0:2"}
    features = info["features"]
    assert features["observation.state"]["shape"] == [7] and features["action"]["shape"] == [8]
    assert len(features["observation.state"]["names"]) == 7 and len(features["action"]["names"]) == 8
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert features[key]["shape"] == [1]

    data = pq.read_table(exported / info["data_path"].format(chunk_index=0, file_index=0))
    assert data.num_rows == frames
    assert set(data.column_names) == {k for k, f in features.items() if f["dtype"] != "video"}
    np.testing.assert_array_equal(
        np.stack(data["observation.state"].to_numpy(zero_copy_only=False)), src["state"]
    )
    np.testing.assert_array_equal(np.stack(data["action"].to_numpy(zero_copy_only=False)), src["action"])
    # The point clouds and the wrist depth, float32 as in the zarr, which `gadp train` reads back.
    root = zarr.open_group(str(collected), mode="r")
    for key, feature in {k: v for k, v in FEATURES.items() if k not in ("state", "action")}.items():
        source = root[f"data/{key}"][:]
        assert features[feature] == {"dtype": "float32", "shape": list(source.shape[1:]), "names": ANY}, key
        np.testing.assert_array_equal(np.array(data[feature].to_pylist(), dtype=np.float32), source)
    frame_index = data["frame_index"].to_numpy()
    np.testing.assert_array_equal(frame_index, np.arange(frames) - np.repeat(starts, ends - starts))
    np.testing.assert_array_equal(data["episode_index"].to_numpy(), np.repeat([0, 1], ends - starts))
    np.testing.assert_array_equal(data["index"].to_numpy(), np.arange(frames))
    np.testing.assert_allclose(data["timestamp"].to_numpy(), frame_index / 2.0)
    # The source steps are the same 0.5 s apart, from the episode's first observation.
    np.testing.assert_allclose(
        src["timestamp"][: ends[0]] - src["timestamp"][0], frame_index[: ends[0]] / 2.0
    )

    episodes = pq.read_table(exported / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["episode_index"] for e in episodes] == [0, 1]
    assert [e["length"] for e in episodes] == (ends - starts).tolist()
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == list(
        zip(starts.tolist(), ends.tolist(), strict=True)
    )
    assert [e["source/seed"] for e in episodes] == [r["seed"] for r in src["records"]]
    assert [e["source/success"] for e in episodes] == [r["success"] for r in src["records"]]
    assert [e["tasks"] for e in episodes] == [["pick the block from the table and place it in the bin"]] * 2
    tasks = pd.read_parquet(exported / "meta/tasks.parquet")
    assert tasks.index.tolist() == episodes[0]["tasks"] and tasks["task_index"].tolist() == [0]

    stats = json.loads((exported / "meta/stats.json").read_text())
    assert set(stats) == set(features) - set(UNSTATED_FEATURES)
    for key, feature_stats in stats.items():
        assert set(feature_stats) == STAT_NAMES, key
        assert set(episodes[0]) >= {f"stats/{key}/{s}" for s in STAT_NAMES}
    np.testing.assert_allclose(stats["action"]["mean"], src["action"].mean(axis=0), atol=1e-6)
    assert stats["observation.state"]["count"] == [frames]

    for name, key in VIDEO_KEYS.items():
        feature = features[key]
        height, width = src[name].shape[1:3]
        assert feature["dtype"] == "video" and feature["shape"] == [height, width, 3]
        assert feature["info"]["video.codec"] == "av1" and feature["info"]["video.fps"] == 2
        np.testing.assert_allclose(
            stats[key]["mean"], (src[name].mean(axis=(0, 1, 2)) / 255).reshape(3, 1, 1)
        )
        for i, e in enumerate(episodes):
            assert (e[f"videos/{key}/from_timestamp"], e[f"videos/{key}/to_timestamp"]) == (
                starts[i] / 2,
                ends[i] / 2,
            )
        path = exported / info["video_path"].format(video_key=key, chunk_index=0, file_index=0)
        with av.open(str(path)) as video:
            decoded = [(float(f.time), f.to_ndarray(format="rgb24")) for f in video.decode(video=0)]
        assert [t for t, _ in decoded] == [i / 2 for i in range(frames)]
        error = np.abs(np.stack([image for _, image in decoded]).astype(float) - src[name]).mean()
        assert error < 8, f"{key}: decoded frames differ from the source by {error:.1f} levels on average"


@pytest.mark.slow  # the emulator collects the dataset
def test_a_dataset_without_the_fixed_camera_exports_the_wrist_video_only(collected, tmp_path):
    """Datasets collected before the DP baseline have no data/front_rgb. Exported in this process,
    which keeps its scheduling policy (SVT-AV1 switches a root caller's thread to SCHED_FIFO 99)."""
    old = tmp_path / "old.zarr"
    shutil.copytree(collected, old)
    del zarr.open_group(str(old), mode="r+")["data"]["front_rgb"]
    scheduling = (os.sched_getscheduler(0), os.sched_getparam(0))
    info = export_lerobot(old, tmp_path / "lerobot", show_progress=False)
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == scheduling
    assert [k for k, f in info["features"].items() if f["dtype"] == "video"] == ["observation.images.wrist"]
    assert not (tmp_path / "lerobot" / "videos" / "observation.images.front").exists()


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """A small dataset written by the collector's own writer from random arrays (no emulator):
    two episodes of four steps at 2 Hz, both cameras."""
    out = tmp_path_factory.mktemp("synthetic") / "demos.zarr"
    write_synthetic(out)
    return out


def write_synthetic(out, image_size=(24, 32), episodes=2, steps=4):
    writer = DemoWriter(out, 16, image_size, False, front_size=image_size)
    rng = np.random.default_rng(0)
    for e in range(episodes):
        writer.add_episode(
            [
                {
                    "point_cloud": rng.random((16, 3)),
                    "point_cloud_self_filtered": rng.random((16, 3)),
                    "wrist_rgb": rng.integers(0, 256, (*image_size, 3)),
                    "front_rgb": rng.integers(0, 256, (*image_size, 3)),
                    "wrist_depth": rng.random(image_size),
                    "state": rng.random(7),
                    "action": rng.random(8),
                    "timestamp": 0.5 * i,
                    "camera_timestamp": 0.5 * i,
                }
                for i in range(steps)
            ],
            {
                "seed": e,
                "success": True,
                "cause": "success",
                "collisions": 0,
                "min_clearance_m": 0.01,
                "object_pose": [0.5, 0.0, 0.0],
                "start_offset_m": [0.0, 0.0, 0.0],
                "object": "block",
                "gripper": "G0",
            },
            "profile-id",
        )


def corrupt_timestamps(root):
    root["data/timestamp"][3] += 0.2


def corrupt_episode_ends(root):
    root["meta/episode_ends"][-1] -= 1


def corrupt_format(root):
    root.attrs["format"] = "something-else"


def nan_timestamp(root):
    root["data/timestamp"][1] = np.nan


def still_timestamps(root):
    root["data/timestamp"][:] = 0.0


def replace_array(key, values):
    def replace(root):
        group, name = key.rsplit("/", 1)
        data = values(root)
        del root[group][name]
        root[group].create_array(name, data=data)

    return replace


def drop_array(key):
    def drop(root):
        group, name = key.rsplit("/", 1)
        del root[group][name]

    return drop


def set_episodes(value):
    def change(root):
        root.attrs["episodes"] = value(root.attrs["episodes"])

    return change


def one_record(i, **fields):
    return set_episodes(lambda records: [({**r, **fields} if k == i else r) for k, r in enumerate(records)])


def damaged_chunk(root):
    folder = Path(root.store.root) / "data" / "state"
    next(f for f in sorted(folder.iterdir()) if not f.name.startswith(".")).write_bytes(b"not blosc")


def broken_attributes(root):
    (Path(root.store.root) / ".zattrs").write_text("{not json")


DAMAGE = {
    "uneven-timestamps": (corrupt_timestamps, "data/timestamp steps"),
    "short-episode-ends": (corrupt_episode_ends, "meta/episode_ends ends at 7"),
    "not-a-gadp-dataset": (corrupt_format, "attrs.format"),
    "nan-timestamp": (nan_timestamp, "data/timestamp[1] = nan: not finite"),
    "still-timestamps": (still_timestamps, "data/timestamp[0..1] = 0.0, 0.0: not increasing"),
    "episode-ends-2d": (
        replace_array("meta/episode_ends", lambda r: np.stack([r["meta/episode_ends"][:]] * 2, axis=1)),
        "meta/episode_ends has shape (2, 2)",
    ),
    "episode-ends-fractional": (
        replace_array("meta/episode_ends", lambda r: r["meta/episode_ends"][:] + 0.5),
        "meta/episode_ends has dtype float64",
    ),
    "state-of-strings": (
        replace_array("data/state", lambda r: np.full(r["data/state"].shape, "x")),
        "data/state has dtype <U1",
    ),
    "cloud-without-z": (
        replace_array("data/point_cloud", lambda r: r["data/point_cloud"][:, :, :2]),
        "data/point_cloud has shape (8, 16, 2), expected (N, P, 3)",
    ),
    "no-wrist-depth": (drop_array("data/wrist_depth"), "no data/wrist_depth"),
    "camera-of-floats": (
        replace_array("data/front_rgb", lambda r: np.zeros(r["data/front_rgb"].shape, np.float32)),
        "data/front_rgb has dtype float32",
    ),
    "episodes-not-a-list": (set_episodes(lambda _: 5), "attrs.episodes has type int"),
    "episodes-a-mapping": (set_episodes(lambda r: {"a": r[0], "b": r[1]}), "attrs.episodes has type dict"),
    "record-not-a-mapping": (set_episodes(lambda r: [r[0], "seed"]), "attrs.episodes[1] has type str"),
    "record-missing-fields": (
        set_episodes(lambda r: [r[0], {"seed": 1}]),
        "attrs.episodes[1] has no success",
    ),
    "record-field-of-another-type": (
        one_record(1, seed="one"),
        "attrs.episodes[1].seed = 'one' has type str",
    ),
    "damaged-chunk": (damaged_chunk, "data/state: a chunk cannot be read"),
    "broken-attributes": (broken_attributes, "its zarr metadata is not JSON"),
}


@pytest.mark.parametrize(("damage", "named"), list(DAMAGE.values()), ids=list(DAMAGE))
def test_a_damaged_dataset_is_refused_naming_its_field(
    synthetic, tmp_path, damage, named, capsys, monkeypatch
):
    monkeypatch.setenv("COLUMNS", "1000")  # the command's messages on one line each, however long
    damaged = tmp_path / "damaged.zarr"
    shutil.copytree(synthetic, damaged)
    damage(zarr.open_group(str(damaged), mode="r+"))
    out = tmp_path / "lerobot"
    with pytest.raises(LeRobotExportError) as refused:
        export_lerobot(damaged, out, show_progress=False)
    assert named in str(refused.value) and str(damaged) in str(refused.value)
    assert list(tmp_path.iterdir()) == [damaged], "a refused export leaves nothing behind"
    # The command: exit 2 and the same message, never a traceback (an exception would end this test).
    capsys.readouterr()
    assert main(["export", "lerobot", str(damaged), str(out)]) == 2
    assert f"refused {refused.value}" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [damaged]


def test_frames_the_video_encoder_refuses_are_named_with_their_size(tmp_path, capsys):
    tiny = tmp_path / "tiny.zarr"
    write_synthetic(tiny, image_size=(2, 2))  # SVT-AV1 refuses 2x2 frames (and 3x2, not 2x3)
    with pytest.raises(
        LeRobotExportError, match="data/wrist_rgb: the libsvtav1 encoder refused its 2x2 frames"
    ):
        export_lerobot(tiny, tmp_path / "lerobot", show_progress=False)
    assert main(["export", "lerobot", str(tiny), str(tmp_path / "lerobot")]) == 2
    assert "refused" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [tiny]


def test_an_output_inside_the_dataset_is_refused(synthetic, tmp_path):
    before = sorted(p.relative_to(synthetic) for p in synthetic.rglob("*"))
    with pytest.raises(LeRobotExportError, match="inside the dataset"):
        export_lerobot(synthetic, synthetic / "lerobot", show_progress=False)
    assert sorted(p.relative_to(synthetic) for p in synthetic.rglob("*")) == before, "the source is untouched"


def test_the_synthetic_dataset_exports(synthetic, tmp_path):
    """The refusals above are of damage alone: the undamaged dataset exports."""
    info = export_lerobot(synthetic, tmp_path / "lerobot", show_progress=False)
    assert (info["total_episodes"], info["total_frames"], info["fps"]) == (2, 8, 2)


def test_an_export_failing_while_it_writes_leaves_nothing_behind(synthetic, tmp_path, monkeypatch):
    import gadp_stack.data.lerobot_export as lerobot_export

    def fail(*_args, **_kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(lerobot_export, "write_videos", fail)
    with pytest.raises(OSError, match="disk full"):
        export_lerobot(synthetic, tmp_path / "lerobot", show_progress=False)
    assert list(tmp_path.iterdir()) == [], "the partial export is removed"


def test_the_command_refuses_bad_input_with_exit_code_2(synthetic, tmp_path, capsys, monkeypatch):
    """In this process (an exception would end the test: no traceback reaches the user), then one
    case through a real `gadp` process."""
    monkeypatch.setenv("COLUMNS", "1000")
    (tmp_path / "plain").mkdir()
    (tmp_path / "file.txt").write_text("not a dataset")
    (tmp_path / "taken").mkdir()
    cases = {
        (tmp_path / "missing.zarr", tmp_path / "out1"): "no such dataset",
        (tmp_path / "file.txt", tmp_path / "out2"): "not a folder",
        (tmp_path / "plain", tmp_path / "out3"): "not a zarr group",
        (synthetic, tmp_path / "taken"): "already exists",
    }
    for (dataset, out), message in cases.items():
        assert main(["export", "lerobot", str(dataset), str(out)]) == 2, dataset
        err = capsys.readouterr().err
        named = out if message == "already exists" else dataset
        assert "refused" in err and message in err and str(named) in err, err
    assert not any((tmp_path / f"out{i}").exists() for i in (1, 2, 3))
    # A missing argument or an unknown option: argparse's usage error naming it, exit 2.
    for extra, error in (([], "the following arguments are required: out"), (["b", "--nope"], "--nope")):
        with pytest.raises(SystemExit) as usage:
            main(["export", "lerobot", str(synthetic), *extra])
        assert usage.value.code == 2 and error in capsys.readouterr().err
    # An OUT that cannot be written is named, with the system's reason, and no traceback.
    r = run_gadp("export", "lerobot", str(synthetic), str(tmp_path / "file.txt" / "out"))
    assert r.returncode == 2 and "failed" in r.stderr and "[Errno" in r.stderr, r.stderr
    assert str(tmp_path / "file.txt") in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow  # the emulator collects the dataset
def test_lerobots_own_dataset_class_reads_the_export(collected, exported, tmp_path):
    if not LEROBOT_PYTHON.exists():
        pytest.fail(f"{LEROBOT_PYTHON} is missing: scripts/setup.sh makes it (scripts/setup-lerobot.sh)")
    dump = tmp_path / "read.npz"
    r = subprocess.run(
        [str(LEROBOT_PYTHON), str(REPO_ROOT / "tests" / "lerobot_reader.py"), str(exported), str(dump)],
        capture_output=True,
        text=True,
        # Its caches (datasets' arrow files) in the test's folder, and no network.
        env={"PATH": "/usr/bin:/bin", "HF_HOME": str(tmp_path / "hf"), "HF_HUB_OFFLINE": "1"},
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-4000:]
    read = np.load(dump)
    src = source_arrays(collected)
    ends = src["episode_ends"]
    starts = np.concatenate([[0], ends[:-1]])
    frames = int(ends[-1])
    assert (int(read["num_episodes"]), int(read["num_frames"]), int(read["fps"])) == (2, frames, 2)
    assert str(read["video_backend"]) == "torchcodec", "LeRobot's default decoder"
    np.testing.assert_array_equal(read["observation.state"], src["state"])
    np.testing.assert_array_equal(read["action"], src["action"])
    np.testing.assert_array_equal(read["episode_index"], np.repeat([0, 1], ends - starts))
    np.testing.assert_array_equal(read["frame_index"], np.arange(frames) - np.repeat(starts, ends - starts))
    assert set(read["tasks"]) == {"pick the block from the table and place it in the bin"}
    for name, key in VIDEO_KEYS.items():
        decoded = read[key]
        assert decoded.shape == (frames, *src[name].shape[1:]), key
        # LeRobot found each frame at its timestamp: the decoded frames match their own source
        # images (AV1 is lossy: to within a few levels) far better than the images one frame
        # earlier or later. (Frame by frame, a still or tiny image can be as close to a neighbour.)
        source = src[name].astype(np.float32) / 255
        for start, end in zip(starts, ends, strict=True):
            inner = np.arange(start + 1, end - 1)
            error = {
                shift: np.abs(decoded[inner] - source[inner + shift]).mean() * 255 for shift in (-1, 0, 1)
            }
            assert error[0] < 8 and error[0] < 0.75 * min(error[-1], error[1]), (key, start, error)
    assert set(read["stats_keys"]) >= {"observation.state", "action", *VIDEO_KEYS.values()}
    last = int(ends[0]) - 1
    np.testing.assert_array_equal(read["chunk_action_is_pad"], [False, True, True])
    np.testing.assert_array_equal(read["chunk_action"][0], src["action"][last])
    before = np.abs(read["chunk_wrist"][0] * 255 - src["wrist_rgb"][last - 1]).mean()
    assert before < 8, "the wrist image half a second before is the previous frame"
