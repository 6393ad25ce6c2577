"""Run by training/lerobot_data.py with .venv-lerobot's python, where lerobot is installed and
gadp_stack is not (so this file imports neither gadp_stack nor anything .venv-lerobot lacks):
opens a LeRobot dataset with LeRobot's own classes and writes what training reads to a folder.

Usage: python lerobot_reader.py DATASET_FOLDER OUT_FOLDER [FEATURE ...]

OUT_FOLDER/meta.json: the dataset's features, fps and frame count, and every column of its
episode metadata but the per-episode stats. With FEATURES: LeRobotDataset's frames of each of
them (those of the dataset's non-video features) as OUT_FOLDER/<feature>.npy, every frame in
order; without: only the metadata (LeRobotDatasetMetadata, no frame read)."""

import json
import os
import sys
from pathlib import Path

# Everything is on disk: a call to the Hub is an error, not a download.
os.environ["HF_HUB_OFFLINE"] = "1"

import numpy as np  # noqa: E402

# The stats columns are per-element arrays of every feature: large, and training reads none.
SKIPPED_COLUMN_PREFIX = "stats/"
NOT_ARRAYS = ("video", "image", "string")


def main(root: Path, out: Path, features: list[str]) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    repo_id = f"local/{root.name}"  # LeRobot needs one; the folder is what it reads
    dataset = LeRobotDataset(repo_id, root=root, download_videos=False) if features else None
    meta = dataset.meta if dataset else LeRobotDatasetMetadata(repo_id, root=root)
    episodes = meta.episodes
    described = {
        "features": meta.features,
        "fps": meta.fps,
        "total_frames": meta.total_frames,
        "episodes": {
            name: episodes[name]
            for name in episodes.column_names
            if not name.startswith(SKIPPED_COLUMN_PREFIX)
        },
    }
    (out / "meta.json").write_text(json.dumps(described, default=list))
    if dataset is None:
        return
    # The Hugging Face dataset LeRobotDataset loaded (its features from info.json), as numpy
    # columns: the frames without decoding any video.
    frames = dataset.hf_dataset.with_format("numpy")
    for key in ("index", *features):
        if key in meta.features and meta.features[key]["dtype"] not in NOT_ARRAYS:
            np.save(out / f"{key}.npy", np.asarray(frames[key]))


if __name__ == "__main__":
    from huggingface_hub.errors import OfflineModeIsEnabled

    try:
        main(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3:])
    except OfflineModeIsEnabled:  # LeRobot looks on the Hub for what the folder lacks
        print(
            "files of the dataset are missing from its folder (LeRobot looked for them on the Hub)",
            file=sys.stderr,
        )
        sys.exit(1)
    except Exception as e:  # reported to the caller in one line, which names the dataset
        print(f"{type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(1)
