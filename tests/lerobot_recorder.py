"""Run by tests/test_train_lerobot.py with .venv-lerobot's python: records LeRobot datasets with
LeRobot's own recorder (LeRobotDataset.create, add_frame, save_episode, finalize), as a team's
robot would, from random frames of the features a JSON file gives; then, where the file gives
them, adds per-episode columns to the episode metadata as a team would add its episodes' records
(with pandas), and keeps the frames recorded in OUT_FOLDER.frames.npz.

Usage: python lerobot_recorder.py SPEC.json
SPEC: {OUT_FOLDER: {"features": {feature: {dtype, shape, names}}, "episodes": {column: [values]}}}"""

import json
import os
import sys
from pathlib import Path

os.environ["HF_HUB_OFFLINE"] = "1"

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

EPISODES = 2
FRAMES = 3
FPS = 2


def record(root: Path, features: dict, episode_columns: dict) -> None:
    dataset = LeRobotDataset.create(f"local/{root.name}", FPS, features, root=root, use_videos=False)
    rng = np.random.default_rng(0)
    frames = {k: [] for k in features}
    for _ in range(EPISODES):
        for _ in range(FRAMES):
            frame = {k: rng.random(f["shape"]).astype(f["dtype"]) for k, f in features.items()}
            dataset.add_frame({**frame, "task": "pick the block"})
            for k, v in frame.items():
                frames[k].append(v)
        dataset.save_episode()
    dataset.finalize()
    np.savez(f"{root}.frames.npz", **{k: np.stack(v) for k, v in frames.items()})
    if episode_columns:
        (path,) = (root / "meta" / "episodes").glob("*/*.parquet")
        episodes = pd.read_parquet(path)
        pd.concat([episodes, pd.DataFrame(episode_columns)], axis=1).to_parquet(path)


if __name__ == "__main__":
    for out, spec in json.loads(Path(sys.argv[1]).read_text()).items():
        features = {k: {**f, "shape": tuple(f["shape"])} for k, f in spec["features"].items()}
        record(Path(out), features, spec.get("episodes", {}))
