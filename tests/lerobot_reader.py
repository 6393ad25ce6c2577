"""Run by tests/test_export_lerobot.py with .venv-lerobot's python (lerobot installed, not
gadp_stack): opens an exported dataset with LeRobot's own `LeRobotDataset` from its folder and
writes what it reads, every frame, to an npz that the test compares with the source zarr.

Usage: python lerobot_reader.py DATASET_FOLDER OUT.npz"""

import os
import sys

# Everything is on disk: a call to the Hub is an error, not a download.
os.environ["HF_HUB_OFFLINE"] = "1"

import numpy as np  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402


def main(root: str, out: str) -> None:
    dataset = LeRobotDataset("gadp/export-test", root=root)
    items = [dataset[i] for i in range(len(dataset))]
    read = {
        "num_episodes": np.array(dataset.num_episodes),
        "num_frames": np.array(dataset.num_frames),
        "fps": np.array(dataset.fps),
        "video_backend": np.array(dataset.video_backend),
        "tasks": np.array([item["task"] for item in items]),
    }
    for key in ("observation.state", "action", "episode_index", "frame_index", "index", "timestamp"):
        read[key] = np.stack([item[key].numpy() for item in items])
    for key in dataset.meta.video_keys:
        # LeRobot gives (C, H, W) float in [0, 1].
        read[key] = np.stack([item[key].permute(1, 2, 0).numpy() for item in items])
    read["stats_keys"] = np.array(sorted(dataset.meta.stats))

    # A training sample: the next three actions from the last frame of episode 0 (two of them
    # past its end, so padded) and the wrist image half a second before.
    chunked = LeRobotDataset(
        "gadp/export-test",
        root=root,
        delta_timestamps={"action": [0.0, 0.5, 1.0], "observation.images.wrist": [-0.5, 0.0]},
    )
    last = int(dataset.meta.episodes[0]["dataset_to_index"]) - 1
    sample = chunked[last]
    read["chunk_action"] = sample["action"].numpy()
    read["chunk_action_is_pad"] = sample["action_is_pad"].numpy()
    read["chunk_wrist"] = sample["observation.images.wrist"].permute(0, 2, 3, 1).numpy()
    np.savez(out, **read)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
