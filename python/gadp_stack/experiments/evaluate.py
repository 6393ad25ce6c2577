"""`gadp eval`: the policy closed-loop over grippers x objects x trials in parallel processes,
resumable, with a JSON of every episode and a Markdown table like the paper's Table II with the
safety figures and the cause of every failure.

The protocol is part of the result: fixed or randomised object pose, the seeds (from
`EVALUATION_SEEDS`, never one the checkpoint was trained on) and the ablation, written into
`episodes.json` and `table.md`."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import multiprocessing as mp
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from gadp_stack.experiments.report import FAILURE_CAUSES, summarize
from gadp_stack.paths import REPO_ROOT
from gadp_stack.policy.checkpoint import read_config, read_record
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.seeds import EVALUATION_SEEDS, SeedRangeError, evaluation_split
from gadp_stack.sim.grippers import FINGERTIP_REACH_ERROR_MAX_M
from gadp_stack.sim.scene import TABLE_HEIGHT_ERROR_MAX_M, TCP_LENGTH_ERROR_MAX_M, SceneConfig


@dataclass(frozen=True)
class Ablation:
    """What an ablation switches off (the paper's "Ours w/o Projection" turns off both the mapping
    and the projection: `paper-no-projection`)."""

    mapping: bool = True
    projection: bool = True
    needs_rgb_checkpoint: bool = False  # wrist RGB instead of G*: a checkpoint trained that way


ABLATIONS = {
    "none": Ablation(),
    "no-mapping": Ablation(mapping=False),
    "no-projection": Ablation(projection=False),
    "paper-no-projection": Ablation(mapping=False, projection=False),
    "no-gstar": Ablation(needs_rgb_checkpoint=True),
}


class EvaluationError(ValueError):
    """An evaluation that would not be evidence (a trained-on seed, a mismatched ablation or
    output folder); the message names the seed, option or file."""


# The methods the ablations switch parts of; the others are baselines, evaluated as trained.
OURS_METHODS = ("ours", "ours-no-gstar")


def trained_seeds(checkpoint: Path) -> set[int]:
    """Every seed the checkpoint's training data used (empty for a checkpoint without a record)."""
    return {s for part in read_record(checkpoint).get("training_data", []) for s in part["seeds"]}


def _shown(checkpoint: Path) -> str:
    """A checkpoint as the protocol names it: relative to the repository when inside it (a
    method's shipped checkpoint is found by absolute path)."""
    try:
        return Path(checkpoint).resolve().relative_to(REPO_ROOT).as_posix()
    except ValueError:
        return str(checkpoint)


def extended_mapping_applies(cfg: PolicyConfig, wrist_self_filter: bool) -> bool:
    """The extended mapping is the default wherever it can run: the gripper mapping on, G* as the
    wrist input and the wrist depth self-filtered (the mounted gripper's pixels out of the view it
    shifts)."""
    return cfg.use_mapping and cfg.use_gstar and wrist_self_filter


def protocol_differences(saved: dict, protocol: dict) -> list[str]:
    """The keys in which a folder's saved protocol differs from `protocol` (none: it resumes)."""
    # Written before the extended mapping was recorded either way: absent reads as off.
    before = {"extended_mapping": False, **saved}
    return sorted(k for k in before.keys() | protocol.keys() if before.get(k) != protocol.get(k))


def protocol_for(
    checkpoint: Path,
    grippers: list[str],
    objects: list[str],
    trials: int,
    randomize: bool,
    first_seed: int,
    ablation: str,
    mode: str,
    projection_steps: int | None = None,
    tcp_length_error_m: float = 0.0,
    wrist_self_filter: bool = True,
    method: str | None = None,
    table_height_error_m: float = 0.0,
    fingertip_reach_error_m: float = 0.0,
    extended_mapping: bool | None = None,
    align_jaw: bool = False,
) -> dict:
    """The protocol, after refusing what would make it no evidence. `projection_steps` (the
    last K denoising steps that project) defaults to the checkpoint's; `method`, when given, must
    be the checkpoint's; `extended_mapping` None: on wherever it applies (`extended_mapping_applies`)."""
    if not abs(tcp_length_error_m) <= TCP_LENGTH_ERROR_MAX_M:
        raise EvaluationError(
            f"--calibration-error-mm {1e3 * tcp_length_error_m:g}: expected within "
            f"+-{1e3 * TCP_LENGTH_ERROR_MAX_M:g} mm"
        )
    if not abs(table_height_error_m) <= TABLE_HEIGHT_ERROR_MAX_M:
        raise EvaluationError(
            f"--table-height-error-mm {1e3 * table_height_error_m:g}: expected within "
            f"+-{1e3 * TABLE_HEIGHT_ERROR_MAX_M:g} mm"
        )
    if not abs(fingertip_reach_error_m) <= FINGERTIP_REACH_ERROR_MAX_M:
        raise EvaluationError(
            f"--fingertip-reach-error-mm {1e3 * fingertip_reach_error_m:g}: expected within "
            f"+-{1e3 * FINGERTIP_REACH_ERROR_MAX_M:g} mm"
        )
    if ablation not in ABLATIONS:
        raise EvaluationError(f"--ablation {ablation!r}: expected one of {sorted(ABLATIONS)}")
    cfg = read_config(checkpoint)
    try:
        cfg = ablated_config(cfg, ablation, mode, projection_steps)
    except ValueError as e:
        raise EvaluationError(f"--projection-steps {projection_steps}: {e}") from e
    if method is not None and cfg.method != method:
        raise EvaluationError(f"--method {method}: {checkpoint} is a {cfg.method} checkpoint")
    if cfg.method not in OURS_METHODS and ablation != "none":
        raise EvaluationError(
            f"--ablation {ablation}: ablations switch off parts of ours; {checkpoint} is the "
            f"{cfg.method} baseline, evaluated as it was trained"
        )
    if extended_mapping is None:
        extended_mapping = extended_mapping_applies(cfg, wrist_self_filter)
    if extended_mapping and not (cfg.use_mapping and cfg.use_gstar):
        raise EvaluationError(
            f"--extended-mapping maps the wrist depth for G* and extends the gripper mapping: method "
            f"{cfg.method}, ablation {ablation} reads {cfg.wrist_input} with the mapping "
            f"{'on' if cfg.use_mapping else 'off'}"
        )
    if extended_mapping and not wrist_self_filter:
        # Unfiltered, the fingers nearer the wrist camera than the shift would land behind it.
        raise EvaluationError("--extended-mapping needs the wrist self-filter (drop --no-wrist-self-filter)")
    if align_jaw and not cfg.use_gstar:
        raise EvaluationError(
            f"--align-jaw turns the jaw to the object at G*'s centre: method {cfg.method}, ablation "
            f"{ablation} reads {cfg.wrist_input}, not G*"
        )
    if align_jaw and not wrist_self_filter:
        # Unfiltered, the fingers are the nearest thing around G*'s centre: their width, not the object's.
        raise EvaluationError("--align-jaw needs the wrist self-filter (drop --no-wrist-self-filter)")
    if ABLATIONS[ablation].needs_rgb_checkpoint and cfg.wrist_input != "rgb":
        raise EvaluationError(
            f"--ablation no-gstar needs a checkpoint trained on wrist RGB; {checkpoint} reads "
            f"{cfg.wrist_input}"
        )
    # Ours trained on wrist RGB is the no-G* ablation (checkpoints from before the methods read as
    # method ours); a baseline reading RGB (DP) runs as trained.
    reads_rgb_as_ours = cfg.wrist_input == "rgb" and cfg.method in OURS_METHODS
    if not ABLATIONS[ablation].needs_rgb_checkpoint and reads_rgb_as_ours:
        raise EvaluationError(
            f"{checkpoint} reads wrist RGB instead of G*: evaluate it with --ablation no-gstar"
        )
    try:
        split, seeds = evaluation_split(first_seed, trials)
    except SeedRangeError as e:
        raise EvaluationError(str(e)) from e
    overlap = sorted(trained_seeds(checkpoint) & set(seeds))
    if overlap:
        raise EvaluationError(
            f"seed {overlap[0]} is one {checkpoint} was trained on ({len(overlap)} such seeds): "
            "evaluate on seeds it never saw"
        )
    record = read_record(checkpoint)
    train_objects = sorted({o for part in record.get("training_data", []) for o in part["objects"]})
    train_grippers = sorted({g for part in record.get("training_data", []) for g in part["grippers"]})
    return {
        "checkpoint": _shown(checkpoint),
        "pose": "randomised" if randomize else "fixed",
        "seeds": [seeds.start, seeds[-1]],
        "split": split,
        "trials": trials,
        "grippers": grippers,
        "objects": objects,
        "method": cfg.method,
        "ablation": ablation,
        "mapping": cfg.use_mapping,
        "projection_steps_override": projection_steps,
        "projection": f"on ({mode}, last {cfg.projection.last_k_steps} DDIM steps)"
        if cfg.projection.enabled
        else "off",
        "self_filter": cfg.self_filter,
        "wrist_self_filter": wrist_self_filter,
        "tcp_length_error_m": tcp_length_error_m,
        "table_height_error_m": table_height_error_m,
        "fingertip_reach_error_m": fingertip_reach_error_m,
        "train_objects": train_objects,
        "train_grippers": train_grippers,
        # Absent from evaluations recorded before the option: read as off.
        "extended_mapping": extended_mapping,
        **({"align_jaw": True} if align_jaw else {}),
    }


# Rollout GIFs: every other pixel of the front camera (160 x 120, a few hundred kB an episode),
# one frame per action shown for 0.1 s (5x the 2 Hz of the actions).
VIDEO_STRIDE = 2
VIDEO_FRAME_MS = 100

_worker: dict = {}


def _init(
    checkpoint: str,
    ablation: str,
    mode: str,
    projection_steps: int | None,
    randomize: bool,
    tcp_length_error_m: float,
    videos: int,
    video_dir: str,
    device: str = "cpu",
    wrist_self_filter: bool = True,
    table_height_error_m: float = 0.0,
    fingertip_reach_error_m: float = 0.0,
    extended_mapping: bool = False,
    align_jaw: bool = False,
) -> None:
    from gadp_stack.torch_runtime import torch

    torch.set_num_threads(1)
    from gadp_stack.grasp.ggcnn import GraspPredictor
    from gadp_stack.paths import GGCNN_WEIGHTS
    from gadp_stack.policy.checkpoint import load_policy
    from gadp_stack.policy.observation import ObservationPipeline
    from gadp_stack.policy.runner import PolicyRunner

    policy = load_policy(Path(checkpoint)).to(torch.device(device))
    policy.cfg = ablated_config(policy.cfg, ablation, mode, projection_steps)
    pipeline = ObservationPipeline(
        policy.cfg, GraspPredictor(GGCNN_WEIGHTS) if policy.cfg.use_gstar else None
    )
    _worker.update(
        runner=PolicyRunner(policy, pipeline, extended_mapping, align_jaw),
        sims={},
        scene=SceneConfig(
            randomize_object=randomize,
            tcp_length_error_m=tcp_length_error_m,
            table_height_error_m=table_height_error_m,
            fingertip_reach_error_m=fingertip_reach_error_m,
        ),
        videos=(videos, Path(video_dir)),
        wrist_self_filter=wrist_self_filter,
        tool_yaw=align_jaw,
    )


def ablated_config(
    cfg: PolicyConfig, ablation: str, mode: str, projection_steps: int | None = None
) -> PolicyConfig:
    """The checkpoint's config with the ablation's switches off (a baseline trained without the
    mapping or the projection keeps them off)."""
    a = ABLATIONS[ablation]
    steps = cfg.projection.last_k_steps if projection_steps is None else projection_steps
    projection = dataclasses.replace(
        cfg.projection, enabled=cfg.projection.enabled and a.projection, mode=mode, last_k_steps=steps
    )
    return dataclasses.replace(cfg, use_mapping=cfg.use_mapping and a.mapping, projection=projection)


def video_label(job_gripper: str, name: str) -> str:
    """The gripper's part of a video's file name: its profile name, and for a profile given as a
    path a digest of that path too (two profile files may carry the same name)."""
    if job_gripper == name:
        return name
    return f"{name}-{hashlib.sha1(job_gripper.encode()).hexdigest()[:8]}"


def _episode(job: tuple[str, str, int, int]) -> dict:
    from gadp_stack.core import GripperProfile
    from gadp_stack.paths import gripper_profile_path
    from gadp_stack.sim.env import PandaSim, SimConfig

    gripper, obj, trial, seed = job
    key = (gripper, obj)
    runner = _worker["runner"]
    if key not in _worker["sims"]:
        for old in _worker["sims"].values():
            old.close()
        _worker["sims"].clear()
        profile = GripperProfile.load(gripper_profile_path(gripper))
        cfg = runner.cfg
        config = SimConfig(
            self_filter=cfg.self_filter,
            wrist_rgb=cfg.wrist_input == "rgb",
            front_rgb=cfg.front_input == "rgb",
            wrist_self_filter=_worker["wrist_self_filter"],
            tool_yaw=_worker["tool_yaw"],
            scene=dataclasses.replace(_worker["scene"], object=obj),
        )
        _worker["sims"][key] = PandaSim(profile, config)
    videos, video_dir = _worker["videos"]
    frames = [] if trial < videos else None
    sim = _worker["sims"][key]
    t0 = time.perf_counter()
    try:
        outcome = runner.rollout(sim, seed, frames=frames)
    except (ValueError, FloatingPointError) as e:  # a refused action or chunk: the episode failed safely
        return {**sim.outcome(), "success": False, "cause": "refused", "error": str(e)}
    outcome["wall_s"] = round(time.perf_counter() - t0, 2)
    if frames:
        from PIL import Image

        video_dir.mkdir(parents=True, exist_ok=True)
        images = [Image.fromarray(f[::VIDEO_STRIDE, ::VIDEO_STRIDE]) for f in frames]
        path = video_dir / f"{video_label(gripper, outcome['gripper'])}_{obj}_seed{seed}.gif"
        images[0].save(path, save_all=True, append_images=images[1:], duration=VIDEO_FRAME_MS, loop=0)
        # Relative to the evaluation's folder, so that the record stays true where it is copied.
        outcome["video"] = f"{video_dir.name}/{path.name}"
    return outcome


def _ray_episode(init: tuple, job: tuple[str, str, int, int]) -> dict:
    """One episode in a Ray worker process, which keeps its policy and emulators between tasks of
    the same evaluation (as a pool worker does)."""
    if _worker.get("init") != init:
        _worker.clear()
        _init(*init)
        _worker["init"] = init
    return _episode(job)


def _run(todo: list[tuple], init: tuple, workers: int, ray_address: str | None) -> Iterator[tuple]:
    """`(job, outcome)` in job order: from `workers` local processes, or from Ray tasks on the
    cluster at `ray_address` (Ray schedules them, one CPU each; the repository must be at the same
    path on every node, as the checkpoint path is absolute)."""
    if ray_address is None:
        # numpy's OpenBLAS starts a thread per core in each worker, and they spin while the worker
        # renders and steps the physics: an episode alone then took 5.7 s of CPU for 3.1 s of wall
        # time, 2.9 s with one BLAS thread. Each worker gets one, as it gets one torch thread (set
        # before the spawn: a worker reads it when it loads numpy). Ray gives its tasks one already.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        with mp.get_context("spawn").Pool(min(workers, len(todo)), initializer=_init, initargs=init) as pool:
            yield from zip(todo, pool.imap(_episode, todo), strict=True)
        return
    import ray

    ray.init(address=ray_address, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1, max_retries=1)(_ray_episode)
        refs = [task.remote(init, job) for job in todo]
        for job, ref in zip(todo, refs, strict=True):
            yield job, ray.get(ref)
    finally:
        ray.shutdown()


def table(episodes: list[dict], grippers: list[str], objects: list[str]) -> str:
    """table.md's Markdown: success % per object x gripper (the paper's Table II), then per cell
    the failures by cause and the safety figures (the cells of `eval_report.summarize`)."""
    cells = summarize({}, episodes, grippers, objects, []).cells
    names = [next((c.gripper for c in cells if c.job_gripper == g), g) for g in grippers]
    lines = ["| object | " + " | ".join(names) + " | mean |", "|---" * (len(grippers) + 2) + "|"]
    for obj in objects:
        rates = [
            next((c.success_pct for c in cells if c.job_gripper == g and c.object == obj), 0.0)
            for g in grippers
        ]
        lines.append(
            f"| {obj} | " + " | ".join(f"{r:.0f}" for r in rates) + f" | {sum(rates) / len(rates):.1f} |"
        )
    lines += [
        "",
        "| object | gripper | trials | success % | "
        + " | ".join(FAILURE_CAUSES)
        + " | episodes with a contact | reflex stops | min clearance m | wall s per episode |",
        "|---" * (len(FAILURE_CAUSES) + 8) + "|",
    ]
    for c in cells:
        causes = " | ".join(str(c.failures[f]) for f in FAILURE_CAUSES)
        wall = "-" if c.mean_wall_s is None else f"{c.mean_wall_s:.1f}"
        lines.append(
            f"| {c.object} | {c.gripper} | {c.trials} | {c.success_pct:.0f} | {causes} | "
            f"{c.episodes_with_contact} | {c.reflex_stops} | {c.min_clearance_m:.4f} | {wall} |"
        )
    return "\n".join(lines) + "\n"


def protocol_header(protocol: dict) -> str:
    p = protocol
    mapping = ("extended" if p.get("extended_mapping") else "on") if p["mapping"] else "off"
    cloud = "self-filtered" if p["self_filter"] else "raw"
    wrist = "self-filtered" if p["wrist_self_filter"] else "raw"
    error_mm = 1e3 * p["tcp_length_error_m"]
    # Evaluations written before the baselines existed are of ours.
    method = f"method `{p['method']}`; " if p.get("method", "ours") != "ours" else ""
    calibration = f"; grippers built {error_mm:+g} mm longer than their profiles" if error_mm else ""
    table_mm = 1e3 * p.get("table_height_error_m", 0.0)  # absent from evaluations before the option
    if table_mm:
        calibration += f"; table top truly {table_mm:+g} mm from where the constraints put it"
    reach_mm = 1e3 * p.get("fingertip_reach_error_m", 0.0)
    if reach_mm:
        calibration += f"; fingertips built reaching {reach_mm:+g} mm lower than their profiles say"
    if p.get("align_jaw"):
        calibration += "; jaw turned to the object's narrowest yaw before it closes"
    grippers, objects = (
        ", ".join(p["train_grippers"]) or "unrecorded",
        ", ".join(p["train_objects"]) or "unrecorded",
    )
    # Validation seeds screen choices; the header says so, lest the table pass for a result.
    seeds = "validation seeds" if p.get("split") == "validation" else "seeds"
    return (
        f"checkpoint `{p['checkpoint']}`; {p['pose']} object pose; {seeds} {p['seeds'][0]}..{p['seeds'][1]} "
        f"({p['trials']} trials per cell); {method}ablation `{p['ablation']}` (mapping {mapping}, "
        f"projection {p['projection']}); point cloud {cloud}; wrist depth {wrist}; "
        f"trained on {grippers} x {objects}"
        f"{calibration}\n\n"
    )


def evaluate(
    checkpoint: Path,
    grippers: list[str],
    objects: list[str],
    trials: int,
    out: Path,
    workers: int,
    ablation: str = "none",
    mode: str = "joint",
    randomize: bool = False,
    first_seed: int = EVALUATION_SEEDS.start,
    videos: int = 0,
    projection_steps: int | None = None,
    tcp_length_error_m: float = 0.0,
    device: str = "cpu",
    wrist_self_filter: bool = True,
    method: str | None = None,
    table_height_error_m: float = 0.0,
    ray_address: str | None = None,
    fingertip_reach_error_m: float = 0.0,
    extended_mapping: bool | None = None,
    align_jaw: bool = False,
) -> str:
    """Runs (or resumes, from `out/episodes.jsonl`) every episode of the protocol. `videos` > 0
    also writes an animated GIF of the front camera for that many trials per cell.
    `tcp_length_error_m` builds every gripper that much longer than its profile says (a calibration
    error the policy and the projection do not know about); `table_height_error_m` puts the table's
    top that far above where they believe it; `fingertip_reach_error_m` builds the fingertips
    reaching that much lower below the TCP than the profile says. `ray_address` runs the episodes
    as tasks on that Ray cluster instead of local worker processes. `wrist_self_filter` off feeds
    GG-CNN the raw wrist depth, the mounted gripper's body in it (see `SimConfig.wrist_self_filter`).
    `extended_mapping` maps the wrist view and the closed jaw's width too (None: wherever it
    applies, `extended_mapping_applies`), `align_jaw` turns the
    jaw to the object's narrowest yaw before it closes (see `PolicyRunner`)."""
    protocol = protocol_for(
        checkpoint,
        grippers,
        objects,
        trials,
        randomize,
        first_seed,
        ablation,
        mode,
        projection_steps,
        tcp_length_error_m,
        wrist_self_filter,
        method,
        table_height_error_m,
        fingertip_reach_error_m,
        extended_mapping,
        align_jaw,
    )
    out.mkdir(parents=True, exist_ok=True)
    saved = out / "protocol.json"
    if saved.exists():
        differ = protocol_differences(json.loads(saved.read_text()), protocol)
        if differ:
            raise EvaluationError(
                f"{out} holds an evaluation of another protocol ({saved}; differs in {', '.join(differ)}): "
                "use another --out"
            )
    saved.write_text(json.dumps(protocol, indent=1))
    log = out / "episodes.jsonl"
    done = {}
    if log.exists():
        for line in log.read_text().splitlines():
            if line.strip():
                e = json.loads(line)
                done[(e["job_gripper"], e["object"], e["seed"])] = e
    jobs = [(g, o, t, first_seed + t) for g in grippers for o in objects for t in range(trials)]
    todo = [j for j in jobs if (j[0], j[1], j[3]) not in done]
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    if todo:
        init = (
            str(Path(checkpoint).resolve()),
            ablation,
            mode,
            projection_steps,
            randomize,
            tcp_length_error_m,
            videos,
            str((out / "videos").resolve()),
            device,
            wrist_self_filter,
            table_height_error_m,
            fingertip_reach_error_m,
            protocol["extended_mapping"],
            align_jaw,
        )
        with Progress(*columns) as progress, log.open("a") as sink:
            task = progress.add_task(
                f"eval {ablation}", total=len(jobs), completed=len(jobs) - len(todo), rate=""
            )
            for job, result in _run(todo, init, workers, ray_address):
                episode = {**result, "job_gripper": job[0]}
                done[(job[0], job[1], job[3])] = episode
                sink.write(json.dumps(episode) + "\n")
                sink.flush()  # an interrupted run resumes from here
                wins = sum(e["success"] for e in done.values())
                progress.update(task, advance=1, rate=f"success {wins}/{len(done)}")
    episodes = [done[(g, o, s)] for g, o, _, s in jobs]
    (out / "episodes.json").write_text(json.dumps({"protocol": protocol, "episodes": episodes}, indent=1))
    text = protocol_header(protocol) + table(episodes, grippers, objects)
    (out / "table.md").write_text(text)
    return text
