"""`gadp export lerobot`: a `gadp collect` dataset rewritten as a LeRobot dataset, in LeRobot's
on-disk format `codebase_version` v3.0 as lerobot 0.4.4 writes and reads it (its
`lerobot/datasets/{lerobot_dataset, utils, compute_stats, video_utils}.py`):

```
OUT/
  meta/info.json     fps, totals, path templates, features (dtype, shape, names; videos' codec info)
  meta/stats.json    per feature min, max, mean, std, count, q01..q99 over every frame (none for
                     the point clouds and the wrist depth)
  meta/tasks.parquet the task strings (the index) and their task_index
  meta/episodes/chunk-000/file-000.parquet  one row per episode: tasks, length, its frame range,
                     data and video files and spans, stats/<feature>/<stat>, source/<field>
  data/chunk-000/file-000.parquet  one row per frame: observation.state, action,
                     observation.point_cloud, observation.point_cloud_self_filtered,
                     observation.wrist_depth, timestamp, frame_index, episode_index, index, task_index
  videos/observation.images.{wrist,front}/chunk-000/file-000.mp4  every episode back to back
```

From the source: `data/state` is `observation.state`, `data/action` is `action`, the point clouds
`data/point_cloud` and `data/point_cloud_self_filtered` are `observation.point_cloud` and
`observation.point_cloud_self_filtered` (float32 (P, 3), world frame, m), `data/wrist_depth` is
`observation.wrist_depth` (float32 (H, W), m along the optical axis): float arrays of the same
values, which `gadp train` reads back (training/lerobot_data.py; LeRobot has no point-cloud or
depth dtype, and a depth video or PNG would round the metres). `data/wrist_rgb` and
`data/front_rgb` (where recorded) are the camera videos (AV1, yuv420p, LeRobot's default encoder
settings). Each episode's object names its task; its seed, outcome, object, gripper, start pose
and offset, and the dataset's wrist self-filter, are kept as `source/*` columns of the episode
metadata (what a checkpoint's record of its training data lists). One data file and one video
file per camera hold every episode: LeRobot finds each episode through its metadata, and its size
limits in info.json only decide where LeRobot itself would append."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from gadp_stack.data.lerobot_source import (
    ACTION_NAMES,
    CAMERAS,
    FEATURES,
    SOURCE_FIELDS,
    STATE_NAMES,
    WRIST_SELF_FILTER_FIELD,
    LeRobotExportError,
    Source,
    read_array,
    read_source,
)

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "franka_panda"
# LeRobot 0.4.4's defaults (utils.py), written so that LeRobot appends to the export as to its own.
CHUNKS_SIZE = 1000
DATA_FILES_SIZE_IN_MB = 100
VIDEO_FILES_SIZE_IN_MB = 200
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
# LeRobot's encoder settings (video_utils.encode_video_frames): a key frame every 2 frames keeps
# random access to any frame cheap.
VIDEO_CODEC = "libsvtav1"
VIDEO_PIX_FMT = "yuv420p"
VIDEO_OPTIONS = {"g": "2", "crf": "30", "preset": "12"}
# Features without stats: LeRobot's would be per element, meaningless for unordered points and
# most of the metadata (6 MB an episode of 48 frames at the default sizes, measured); LeRobot
# aggregates the stats of the features that have them, so it still appends to the export.
UNSTATED_FEATURES = tuple(FEATURES[k] for k in ("point_cloud", "point_cloud_self_filtered", "wrist_depth"))
QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}
INDEX_FEATURES = {
    "timestamp": "float32",
    "frame_index": "int64",
    "episode_index": "int64",
    "index": "int64",
    "task_index": "int64",
}


def task_of(record: dict) -> str:
    return f"pick the {record['object']} from the table and place it in the bin"


def vector_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """LeRobot's stats of a non-image feature: over frames, per element; a scalar feature keeps
    one dimension (compute_stats.compute_episode_stats)."""
    keep = values.ndim == 1
    v = values.astype(np.float64)
    stats = {
        "min": v.min(axis=0, keepdims=keep),
        "max": v.max(axis=0, keepdims=keep),
        "mean": v.mean(axis=0, keepdims=keep),
        "std": v.std(axis=0, keepdims=keep),
        "count": np.array([len(v)]),
    }
    for name, q in QUANTILES.items():
        stats[name] = np.quantile(v, q, axis=0, keepdims=keep)
    return stats


def channel_histogram(frames: np.ndarray) -> np.ndarray:
    """(3, 256) pixel counts per channel of (n, H, W, 3) uint8 frames."""
    return np.stack([np.bincount(frames[..., c].ravel(), minlength=256) for c in range(3)])


def image_stats(histogram: np.ndarray, frames: int) -> dict[str, np.ndarray]:
    """LeRobot's stats of a camera: per channel, shape (3, 1, 1), scaled to [0, 1]. Exact, from the
    pixel histogram of every frame (LeRobot samples frames); a quantile is the lowest level with
    at least that share of the pixels at or below it."""
    levels = np.arange(256, dtype=np.float64)
    pixels = histogram.sum(axis=1)
    mean = histogram @ levels / pixels
    variance = np.maximum(histogram @ levels**2 / pixels - mean**2, 0.0)
    cumulative = np.cumsum(histogram, axis=1)
    stats = {
        "min": np.argmax(histogram > 0, axis=1).astype(np.float64),
        "max": 255.0 - np.argmax(histogram[:, ::-1] > 0, axis=1),
        "mean": mean,
        "std": np.sqrt(variance),
    }
    for name, q in QUANTILES.items():
        stats[name] = np.argmax(cumulative >= q * pixels[:, None], axis=1).astype(np.float64)
    stats = {k: (v / 255.0).reshape(3, 1, 1) for k, v in stats.items()}
    stats["count"] = np.array([frames])
    return stats


def fixed_size_lists(values: np.ndarray) -> pa.FixedSizeListArray:
    """(n, d) values as the fixed-size lists `datasets` stores a LeRobot (d,) feature as."""
    return pa.FixedSizeListArray.from_arrays(pa.array(values.ravel()), values.shape[1])


def nested_lists(values: np.ndarray) -> pa.ListArray:
    """(n, a, b) values as the lists of lists `datasets` stores a LeRobot (a, b) feature as (its
    Array2D)."""
    n, a, b = values.shape
    rows = pa.ListArray.from_arrays(np.arange(0, n * a * b + 1, b, dtype=np.int32), pa.array(values.ravel()))
    return pa.ListArray.from_arrays(np.arange(0, n * a + 1, a, dtype=np.int32), rows)


def column(values: np.ndarray) -> pa.Array:
    """A frame column of the data parquet, by the feature's dimensions."""
    return {1: pa.array, 2: fixed_size_lists, 3: nested_lists}[values.ndim](values)


def video_info(path: Path) -> dict:
    """The `info` LeRobot records for a video feature (video_utils.get_video_info), read back from
    the written file."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        return {
            "video.height": stream.height,
            "video.width": stream.width,
            "video.codec": stream.codec_context.codec.canonical_name,
            "video.pix_fmt": stream.pix_fmt,
            "video.is_depth_map": False,
            "video.fps": int(stream.base_rate),
            "video.channels": 3,
            "has_audio": len(container.streams.audio) > 0,
        }


@contextlib.contextmanager
def caller_scheduling_kept() -> Iterator[None]:
    """Puts back the calling thread's scheduling policy and priority after the body. SVT-AV1, run
    as root, switches the thread that starts an encoder to SCHED_FIFO priority 99 (seen with the
    encoder PyAV ships), and every process that thread starts afterwards inherits it: in the test
    suite, a browser, its driver and rerun's server started after an export spun at real-time
    priority and starved one another."""
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield
    finally:
        if (os.sched_getscheduler(0), os.sched_getparam(0)) != (policy, param):
            os.sched_setscheduler(0, policy, param)


class VideoWriter:
    """One camera's video file: frames appended episode after episode, frame i at i / fps."""

    def __init__(self, path: Path, fps: int, height: int, width: int) -> None:
        # SVT-AV1 prints its whole configuration to stderr at each encoder start; 1: errors only.
        os.environ.setdefault("SVT_LOG", "1")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.container = av.open(str(path), "w")
        self.stream = self.container.add_stream(VIDEO_CODEC, rate=fps, options=VIDEO_OPTIONS)
        self.stream.pix_fmt = VIDEO_PIX_FMT
        self.stream.height, self.stream.width = height, width
        self.time_base = Fraction(1, fps)
        self.frames = 0

    def append(self, frames: np.ndarray) -> None:
        for image in frames:
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            frame.pts, frame.time_base = self.frames, self.time_base
            with caller_scheduling_kept():
                self.container.mux(self.stream.encode(frame))
            self.frames += 1

    def close(self) -> None:
        with caller_scheduling_kept():
            self.container.mux(self.stream.encode())
        self.container.close()


def export_lerobot(dataset: Path, out: Path, show_progress: bool = True) -> dict:
    """Writes the LeRobot dataset of `dataset` to `out` (which must not exist) and returns its
    info.json. It is written beside `out` and moved there when complete, so a failed export leaves
    nothing at `out`."""
    source = read_source(dataset)
    if out.exists():
        raise LeRobotExportError(f"{out}: already exists; the export writes a new folder")
    if out.resolve().is_relative_to(dataset.resolve()):
        raise LeRobotExportError(
            f"{out}: inside the dataset {dataset}; the export writes a folder outside it"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        info = write_dataset(source, partial, show_progress)
        partial.rename(out)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return info


def write_dataset(source: Source, root: Path, show_progress: bool) -> dict:
    """Every file of the export under `root`; returns info.json."""
    tasks = list(dict.fromkeys(task_of(r) for r in source.records))
    episode_task = np.array([tasks.index(task_of(r)) for r in source.records], dtype=np.int64)
    columns = frame_columns(source, episode_task)
    data_file = root / DATA_PATH.format(chunk_index=0, file_index=0)
    data_file.parent.mkdir(parents=True)
    table = pa.table({k: column(v) for k, v in columns.items()})
    pq.write_table(table, data_file, compression="snappy")
    histograms = write_videos(source, root, show_progress)

    starts, ends = source.episode_starts, source.episode_ends
    stated = {k: v for k, v in columns.items() if k not in UNSTATED_FEATURES}
    stats = {k: vector_stats(v) for k, v in stated.items()}
    stats.update({CAMERAS[c]: image_stats(np.sum(h, axis=0), int(ends[-1])) for c, h in histograms.items()})
    episode_stats = [
        {
            **{k: vector_stats(v[s:e]) for k, v in stated.items()},
            **{CAMERAS[c]: image_stats(h[i], int(e - s)) for c, h in histograms.items()},
        }
        for i, (s, e) in enumerate(zip(starts, ends, strict=True))
    ]
    write_episodes(source, root, tasks, episode_task, episode_stats)
    # LeRobot looks tasks up by the table's index (`tasks.loc[task]`, `tasks.iloc[i].name`).
    tasks_table = pd.DataFrame({"task_index": np.arange(len(tasks))}, index=pd.Index(tasks, name="task"))
    tasks_table.to_parquet(root / "meta" / "tasks.parquet")
    (root / "meta" / "stats.json").write_text(
        json.dumps({k: {s: v.tolist() for s, v in st.items()} for k, st in stats.items()}, indent=4)
    )
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ROBOT_TYPE,
        "total_episodes": len(ends),
        "total_frames": int(ends[-1]),
        "total_tasks": len(tasks),
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB,
        "video_files_size_in_mb": VIDEO_FILES_SIZE_IN_MB,
        "fps": source.fps,
        "splits": {"train": f"0:{len(ends)}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if source.cameras else None,
        "features": features(source, root),
    }
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    return info


def frame_columns(source: Source, episode_task: np.ndarray) -> dict[str, np.ndarray]:
    """The data parquet's columns, one value per frame."""
    data = source.root["data"]
    starts, ends = source.episode_starts, source.episode_ends
    lengths = ends - starts
    frames = int(ends[-1])
    episode_of_frame = np.repeat(np.arange(len(ends), dtype=np.int64), lengths)
    frame_index = np.arange(frames, dtype=np.int64) - np.repeat(starts, lengths)
    return {
        **{
            feature: read_array(source.path, data[key], f"data/{key}").astype(np.float32)
            for key, feature in FEATURES.items()
        },
        "timestamp": (frame_index / source.fps).astype(np.float32),
        "frame_index": frame_index,
        "episode_index": episode_of_frame,
        "index": np.arange(frames, dtype=np.int64),
        "task_index": episode_task[episode_of_frame],
    }


def write_videos(source: Source, root: Path, show_progress: bool) -> dict[str, list[np.ndarray]]:
    """Each camera's video, read and encoded an episode at a time; returns each camera's pixel
    histogram per episode."""
    data = source.root["data"]
    histograms = {c: [] for c in source.cameras}
    writers = {}
    for c in source.cameras:
        path = root / VIDEO_PATH.format(video_key=CAMERAS[c], chunk_index=0, file_index=0)
        with encoder_refusal(source, c):
            writers[c] = VideoWriter(path, source.fps, *data[c].shape[1:3])
    progress_columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*progress_columns, disable=not show_progress) as progress:
        bar = progress.add_task(f"export {source.path.name} videos", total=len(source.episode_ends))
        for start, end in zip(source.episode_starts, source.episode_ends, strict=True):
            for camera, writer in writers.items():
                images = read_array(source.path, data[camera], f"data/{camera}", start, end)
                with encoder_refusal(source, camera):
                    writer.append(images)
                histograms[camera].append(channel_histogram(images))
            progress.advance(bar)
    for camera, writer in writers.items():
        with encoder_refusal(source, camera):
            writer.close()
    return histograms


@contextlib.contextmanager
def encoder_refusal(source: Source, camera: str) -> Iterator[None]:
    """An error of the video encoder (SVT-AV1 refuses some frame sizes, 2x2 among them) as a
    LeRobotExportError naming the camera and its frame size; an error writing the file stays an
    OSError."""
    try:
        yield
    except av.error.FFmpegError as e:
        if isinstance(e, OSError):
            raise
        h, w = source.root["data"][camera].shape[1:3]
        raise LeRobotExportError(
            f"{source.path}: data/{camera}: the {VIDEO_CODEC} encoder refused its {h}x{w} frames ({e})"
        ) from e


def features(source: Source, root: Path) -> dict[str, dict]:
    """info.json's features, in LeRobot's order: the dataset's own, then the index columns."""
    data = source.root["data"]
    names = {
        "state": list(STATE_NAMES),
        "action": list(ACTION_NAMES),
        "point_cloud": ["points", "xyz"],
        "point_cloud_self_filtered": ["points", "xyz"],
        "wrist_depth": ["height", "width"],
    }
    result = {
        feature: {"dtype": "float32", "shape": list(data[key].shape[1:]), "names": names[key]}
        for key, feature in FEATURES.items()
    }
    for camera in source.cameras:
        key = CAMERAS[camera]
        result[key] = {
            "dtype": "video",
            "shape": list(data[camera].shape[1:]),
            "names": ["height", "width", "channels"],
            "info": video_info(root / VIDEO_PATH.format(video_key=key, chunk_index=0, file_index=0)),
        }
    result.update({k: {"dtype": t, "shape": [1], "names": None} for k, t in INDEX_FEATURES.items()})
    return result


def write_episodes(
    source: Source,
    root: Path,
    tasks: list[str],
    episode_task: np.ndarray,
    episode_stats: list[dict],
) -> None:
    """meta/episodes: the columns LeRobotDatasetMetadata.save_episode writes, then `source/*`."""
    starts, ends = source.episode_starts, source.episode_ends
    count = len(ends)
    rows: dict[str, list] = {
        "episode_index": list(range(count)),
        "tasks": [[tasks[t]] for t in episode_task],
        "length": (ends - starts).tolist(),
        "data/chunk_index": [0] * count,
        "data/file_index": [0] * count,
        "dataset_from_index": starts.tolist(),
        "dataset_to_index": ends.tolist(),
    }
    for key in (CAMERAS[c] for c in source.cameras):
        rows[f"videos/{key}/chunk_index"] = [0] * count
        rows[f"videos/{key}/file_index"] = [0] * count
        rows[f"videos/{key}/from_timestamp"] = (starts / source.fps).tolist()
        rows[f"videos/{key}/to_timestamp"] = (ends / source.fps).tolist()
    rows["meta/episodes/chunk_index"] = [0] * count
    rows["meta/episodes/file_index"] = [0] * count
    for feature, feature_stats in episode_stats[0].items():
        for stat in feature_stats:
            rows[f"stats/{feature}/{stat}"] = [e[feature][stat].tolist() for e in episode_stats]
    for field in SOURCE_FIELDS:
        rows[f"source/{field}"] = [r[field] for r in source.records]
    rows[f"source/{WRIST_SELF_FILTER_FIELD}"] = [source.wrist_self_filter] * count
    path = root / EPISODES_PATH.format(chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True)
    pq.write_table(pa.table(rows), path, compression="snappy")
