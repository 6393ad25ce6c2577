"""`gadp eval`: the policy closed-loop over grippers x objects x trials in parallel processes,
a JSON of every episode and a Markdown table like the paper's Table II with the safety figures."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing as mp
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

_worker: dict = {}


def _init(checkpoint: str, projection: bool, mode: str, videos: int, video_dir: str) -> None:
    from gadp_stack.torch_runtime import torch

    torch.set_num_threads(1)
    from gadp_stack.grasp.ggcnn import GraspPredictor
    from gadp_stack.policy.checkpoint import load_policy
    from gadp_stack.policy.observation import ObservationPipeline
    from gadp_stack.policy.runner import PolicyRunner
    from gadp_stack.policy.train import GGCNN_WEIGHTS

    policy = load_policy(Path(checkpoint))
    cfg = dataclasses.replace(policy.cfg, projection=dataclasses.replace(policy.cfg.projection, enabled=projection, mode=mode))
    policy.cfg = cfg
    pipeline = ObservationPipeline(cfg, GraspPredictor(GGCNN_WEIGHTS) if cfg.use_gstar else None)
    _worker["runner"] = PolicyRunner(policy, pipeline)
    _worker["sims"] = {}
    _worker["videos"] = (videos, Path(video_dir))


def _episode(job: tuple[str, str, int]) -> dict:
    from gadp_stack.core import GripperProfile
    from gadp_stack.paths import gripper_profile_path
    from gadp_stack.sim.env import PandaSim, SimConfig
    from gadp_stack.sim.scene import SceneConfig

    gripper, obj, trial, seed = job
    key = (gripper, obj)
    if key not in _worker["sims"]:
        for old in _worker["sims"].values():
            old.close()
        _worker["sims"].clear()
        profile = GripperProfile.load(gripper_profile_path(gripper))
        _worker["sims"][key] = PandaSim(profile, SimConfig(scene=SceneConfig(object=obj)))
    videos, video_dir = _worker["videos"]
    frames = [] if trial < videos else None
    sim = _worker["sims"][key]
    try:
        outcome = _worker["runner"].rollout(sim, seed, frames=frames)
    except (ValueError, FloatingPointError) as e:  # a refused action or chunk: the episode failed safely
        return {**sim.outcome(), "success": False, "error": str(e)}
    if frames:
        from PIL import Image

        video_dir.mkdir(parents=True, exist_ok=True)
        images = [Image.fromarray(f) for f in frames]
        path = video_dir / f"{outcome['gripper']}_{obj}_seed{seed}.gif"
        images[0].save(path, save_all=True, append_images=images[1:], duration=100, loop=0)
        outcome["video"] = str(path)
    return outcome


def table(episodes: list[dict], grippers: list[str], objects: list[str]) -> str:
    names = [next((e["gripper"] for e in episodes if e["job_gripper"] == g), g) for g in grippers]
    lines = ["| object | " + " | ".join(names) + " | mean |", "|---" * (len(grippers) + 2) + "|"]
    for obj in objects:
        rates = []
        for g in grippers:
            cell = [e for e in episodes if e["job_gripper"] == g and e["object"] == obj]
            rates.append(100.0 * sum(e["success"] for e in cell) / max(1, len(cell)))
        lines.append(f"| {obj} | " + " | ".join(f"{r:.0f}" for r in rates) + f" | {sum(rates) / len(rates):.1f} |")
    lines += ["", "| object | gripper | trials | success % | episodes with a table collision | reflex stops | min clearance m |", "|---|---|---|---|---|---|---|"]
    for obj in objects:
        for g, name in zip(grippers, names):
            cell = [e for e in episodes if e["job_gripper"] == g and e["object"] == obj]
            if cell:
                lines.append(
                    f"| {obj} | {name} | {len(cell)} | {100.0 * sum(e['success'] for e in cell) / len(cell):.0f} | "
                    f"{sum(e['collisions'] > 0 for e in cell)} | {sum(e['reflex'] for e in cell)} | {min(e['min_clearance_m'] for e in cell):.4f} |"
                )
    return "\n".join(lines) + "\n"


def evaluate(checkpoint: Path, grippers: list[str], objects: list[str], trials: int, out: Path, workers: int,
             projection: bool = True, mode: str = "joint", first_seed: int = 0, videos: int = 0) -> str:
    """`videos` > 0 also writes an animated GIF of the front camera for that many trials per cell."""
    jobs = [(g, o, t, first_seed + t) for g in grippers for o in objects for t in range(trials)]
    episodes = []
    ctx = mp.get_context("spawn")
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rate]}"), TimeRemainingColumn())
    with ctx.Pool(workers, initializer=_init, initargs=(str(checkpoint), projection, mode, videos, str(out / "videos"))) as pool, Progress(*columns) as progress:
        task = progress.add_task("eval", total=len(jobs), rate="")
        for job, result in zip(jobs, pool.imap(_episode, jobs)):
            episodes.append({**result, "job_gripper": job[0]})
            wins = sum(e["success"] for e in episodes)
            progress.update(task, advance=1, rate=f"success {wins}/{len(episodes)}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "episodes.json").write_text(json.dumps(episodes, indent=1))
    md = table(episodes, grippers, objects)
    header = f"checkpoint `{checkpoint}`, projection {'on (' + mode + ')' if projection else 'off'}, {trials} trials per cell\n\n"
    (out / "table.md").write_text(header + md)
    return header + md
