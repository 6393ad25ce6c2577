"""`gadp eval`: the policy closed-loop over grippers x objects x trials in parallel processes,
resumable, with a JSON of every episode and a Markdown table like the paper's Table II with the
safety figures and the cause of every failure.

The protocol is part of the result: fixed or randomised object pose, the seeds (from
`EVALUATION_SEEDS`, never one the checkpoint was trained on) and the ablation, written into
`episodes.json` and `table.md`. Everything is checked before the first episode starts: the spec
on its own (`EvalSpec`), against the checkpoint (`protocol_for`) and against the cells it would
build (`check_cells`)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import multiprocessing as mp
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from gadp_stack.core import GripperProfile, ProfileError
from gadp_stack.experiments.records import (
    EPISODE_LOG_FILE,
    EPISODES_FILE,
    PROTOCOL_FILE,
    SCHEMA_VERSION,
    RecordError,
    RecordVersionError,
    read_episode_log,
    read_protocol,
    upgraded_protocol,
    write_episodes,
)
from gadp_stack.experiments.report import FAILURE_CAUSES, grasp_mm, summarize
from gadp_stack.experiments.spec import ABLATIONS, EvalSpec, EvaluationError
from gadp_stack.paths import BASE_GRIPPER, GGCNN_WEIGHTS, REPO_ROOT, gripper_profile_path, object_profile_path
from gadp_stack.policy.checkpoint import CheckpointError, read_config, read_record
from gadp_stack.policy.config import PolicyConfig
from gadp_stack.seeds import evaluation_split
from gadp_stack.sim.scene import SceneConfig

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
    """The keys in which a folder's saved protocol (upgraded to this schema) differs from
    `protocol` (none: it resumes)."""
    before = upgraded_protocol(saved, PROTOCOL_FILE)
    return sorted(k for k in before.keys() | protocol.keys() if before.get(k) != protocol.get(k))


def _checked_config(spec: EvalSpec) -> PolicyConfig:
    """The checkpoint's config as the spec runs it, after refusing a method, ablation or wrist
    option the checkpoint cannot run."""
    checkpoint = spec.checkpoint
    try:
        cfg = read_config(checkpoint)
    except CheckpointError as e:
        raise EvaluationError(f"--checkpoint {e}") from e  # it names the file
    try:
        cfg = ablated_config(cfg, spec.ablation, spec.mode, spec.projection_steps)
    except ValueError as e:
        raise EvaluationError(f"--projection-steps {spec.projection_steps}: {e}") from e
    if spec.method is not None and cfg.method != spec.method:
        raise EvaluationError(f"--method {spec.method}: {checkpoint} is a {cfg.method} checkpoint")
    if cfg.method not in OURS_METHODS and spec.ablation != "none":
        raise EvaluationError(
            f"--ablation {spec.ablation}: ablations switch off parts of ours; {checkpoint} is the "
            f"{cfg.method} baseline, evaluated as it was trained"
        )
    if spec.extended_mapping and not (cfg.use_mapping and cfg.use_gstar):
        raise EvaluationError(
            f"--extended-mapping maps the wrist depth for G* and extends the gripper mapping: method "
            f"{cfg.method}, ablation {spec.ablation} reads {cfg.wrist_input} with the mapping "
            f"{'on' if cfg.use_mapping else 'off'}"
        )
    if spec.align_jaw and not cfg.use_gstar:
        raise EvaluationError(
            f"--align-jaw turns the jaw to the object at G*'s centre: method {cfg.method}, ablation "
            f"{spec.ablation} reads {cfg.wrist_input}, not G*"
        )
    if spec.grasp_descent and not cfg.projection.enabled:
        raise EvaluationError(
            f"--grasp-descent is certified by the safety projection: {checkpoint} was trained with it off"
        )
    if spec.cap_held_width and not extended_mapping_applies(cfg, spec.wrist_self_filter):
        raise EvaluationError(
            f"--cap-held-width holds the extended mapping's closed-jaw width reading: method {cfg.method}, "
            f"ablation {spec.ablation} runs without it"
        )
    if ABLATIONS[spec.ablation].needs_rgb_checkpoint and cfg.wrist_input != "rgb":
        raise EvaluationError(
            f"--ablation no-gstar needs a checkpoint trained on wrist RGB; {checkpoint} reads "
            f"{cfg.wrist_input}"
        )
    # Ours trained on wrist RGB is the no-G* ablation (checkpoints from before the methods read as
    # method ours); a baseline reading RGB (DP) runs as trained.
    reads_rgb_as_ours = cfg.wrist_input == "rgb" and cfg.method in OURS_METHODS
    if not ABLATIONS[spec.ablation].needs_rgb_checkpoint and reads_rgb_as_ours:
        raise EvaluationError(
            f"{checkpoint} reads wrist RGB instead of G*: evaluate it with --ablation no-gstar"
        )
    return cfg


def protocol_for(spec: EvalSpec) -> dict:
    """The protocol, after refusing what would make it no evidence (`EvalSpec` has refused what
    is wrong without the checkpoint; this reads it)."""
    cfg = _checked_config(spec)
    extended_mapping = spec.extended_mapping
    if extended_mapping is None:
        extended_mapping = extended_mapping_applies(cfg, spec.wrist_self_filter)
    split, seeds = evaluation_split(spec.first_seed, spec.trials)
    record = read_record(spec.checkpoint)
    overlap = sorted(trained_seeds(spec.checkpoint) & set(seeds))
    if overlap:
        raise EvaluationError(
            f"seed {overlap[0]} is one {spec.checkpoint} was trained on ({len(overlap)} such seeds): "
            "evaluate on seeds it never saw"
        )
    parts = record.get("training_data", [])
    # What any model of the pipeline trained on: the policy's record and, where G* is read,
    # GG-CNN's (`gadp train-grasp` writes its objects beside its weights).
    trained_on = {o: spec.checkpoint for part in parts for o in part["objects"]}
    if cfg.use_gstar:
        grasp_record = GGCNN_WEIGHTS.with_suffix(".json")
        try:
            grasp_objects = json.loads(grasp_record.read_text())["train_objects"]
        except (OSError, ValueError, KeyError) as e:
            raise EvaluationError(
                f"{grasp_record}: GG-CNN's record, which lists its training objects: {e!r}"
            ) from e
        trained_on |= {o: grasp_record for o in grasp_objects}
    for obj in spec.object_profiles:
        if obj.split == "evaluation" and obj.name in trained_on:
            raise EvaluationError(
                f"--objects {obj.name}: its profile keeps it for evaluation only (split: evaluation), "
                f"but {_shown(trained_on[obj.name])} was trained on it: it cannot be reported as unseen"
            )
    cell = spec.load_cell()
    return {
        "schema_version": SCHEMA_VERSION,
        "cell": cell.name,
        "cell_id": cell.id,
        "checkpoint": _shown(spec.checkpoint),
        "pose": "randomised" if spec.randomize else "fixed",
        "seeds": [seeds.start, seeds[-1]],
        "split": split,
        "trials": spec.trials,
        "grippers": list(spec.grippers),
        "objects": list(spec.objects),
        "method": cfg.method,
        "ablation": spec.ablation,
        "mapping": cfg.use_mapping,
        "projection_steps_override": spec.projection_steps,
        "projection": f"on ({spec.mode}, last {cfg.projection.last_k_steps} DDIM steps)"
        if cfg.projection.enabled
        else "off",
        "self_filter": cfg.self_filter,
        "wrist_self_filter": spec.wrist_self_filter,
        "tcp_length_error_m": spec.errors.tcp_length_m,
        "table_height_error_m": spec.errors.table_height_m,
        "fingertip_reach_error_m": spec.errors.fingertip_reach_m,
        "train_objects": sorted({o for part in parts for o in part["objects"]}),
        "train_grippers": sorted({g for part in parts for g in part["grippers"]}),
        "extended_mapping": extended_mapping,
        "align_jaw": spec.align_jaw,
        "grasp_descent": spec.grasp_descent,
        "held_width_cap_m": _held_width_cap(spec),
        "left_out": left_out_cells(spec),
        "obstacles": [
            {"name": o.name, "min_m": list(o.min_m), "max_m": list(o.max_m)} for o in spec.obstacle_boxes
        ],
        "device": spec.device,
    }


def scene_for(spec: EvalSpec, obj: str) -> SceneConfig:
    """The scene every episode of `obj` runs in, the spec's build errors in it."""
    return SceneConfig(
        object=obj,
        randomize_object=spec.randomize,
        cell=spec.load_cell(),
        tcp_length_error_m=spec.errors.tcp_length_m,
        table_height_error_m=spec.errors.table_height_m,
        fingertip_reach_error_m=spec.errors.fingertip_reach_m,
        obstacles=spec.obstacle_boxes,
        mount_compensation=ABLATIONS[spec.ablation].mount_compensation,
    )


def check_cells(spec: EvalSpec) -> None:
    """Refuses a gripper whose profile does not load, or whose hand the emulator would build
    otherwise than its profile says (beyond the profile's tolerance, the spec's build errors
    aside): the policy and the projection would plan for a hand that is not there. Refuses an
    object the emulator cannot build as its profile says (a mesh file missing or off its stated
    extent)."""
    from gadp_stack.sim.check import BuildMismatchError, verify_build
    from gadp_stack.sim.grippers import GripperBuildError, build_gripper
    from gadp_stack.sim.motion import MountUnreachableError
    from gadp_stack.sim.scene import build_scene, check_object_extent

    for gripper in spec.grippers:
        path = gripper_profile_path(gripper)
        try:
            profile = GripperProfile.load(path)
        except (ProfileError, OSError) as e:
            raise EvaluationError(f"--grippers {gripper}: {e}") from e
        try:
            verify_build(profile, scene_for(spec, spec.objects[0]), source=str(path))
        except (BuildMismatchError, GripperBuildError, MountUnreachableError) as e:
            raise EvaluationError(f"--grippers {gripper}: {e}") from e
    base = GripperProfile.load(BASE_GRIPPER)
    for obj in spec.objects:  # each object built once, G0 mounted: a mesh off its stated extent
        scene = scene_for(spec, obj)
        try:
            check_object_extent(build_scene(build_gripper(base), scene).compile(), scene)
        except ValueError as e:
            raise EvaluationError(f"--objects {obj}: {e}") from e


# Rollout GIFs: every other pixel of the front camera (160 x 120, a few hundred kB an episode),
# one frame per action shown for 0.1 s (5x the 2 Hz of the actions).
VIDEO_STRIDE = 2
VIDEO_FRAME_MS = 100

_worker: dict = {}
# How long the Ray head's port may take to accept a connection before the address is refused.
RAY_PROBE_TIMEOUT_S = 5.0


def _init(spec: EvalSpec, extended_mapping: bool) -> None:
    """A worker's policy and runner, once per process (the emulators are built per cell). A
    failure is kept for the worker's first episode to raise: a pool whose initializer raises
    starts the worker again, forever, and the user would see nothing."""
    try:
        _worker.update(spec=spec, runner=_runner(spec, extended_mapping), sims={})
    except Exception as e:  # whatever it is, it must reach the user as itself
        _worker.update(init_error=f"{type(e).__name__}: {e}")


def _held_width_cap(spec: EvalSpec) -> float | None:
    """The closed jaw's width cap in metres with `--cap-held-width` (from the checkpoint's training
    objects), else None."""
    if not spec.cap_held_width:
        return None
    from gadp_stack.policy.held_width import HeldWidthError, held_width_cap_m

    try:
        return held_width_cap_m(spec.checkpoint)
    except HeldWidthError as e:
        raise EvaluationError(f"--cap-held-width: {e}") from e


def _runner(spec: EvalSpec, extended_mapping: bool):
    from gadp_stack.torch_runtime import torch

    torch.set_num_threads(1)
    from gadp_stack.grasp.ggcnn import GraspPredictor
    from gadp_stack.policy.checkpoint import load_policy
    from gadp_stack.policy.observation import ObservationPipeline
    from gadp_stack.policy.runner import PolicyRunner

    policy = load_policy(spec.checkpoint).to(torch.device(spec.device))
    policy.cfg = ablated_config(policy.cfg, spec.ablation, spec.mode, spec.projection_steps)
    pipeline = ObservationPipeline(
        policy.cfg, GraspPredictor(GGCNN_WEIGHTS) if policy.cfg.use_gstar else None
    )
    return PolicyRunner(
        policy, pipeline, extended_mapping, spec.align_jaw, spec.grasp_descent, _held_width_cap(spec)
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
    from gadp_stack.sim.config import SimConfig
    from gadp_stack.sim.env import PandaSim

    if "init_error" in _worker:
        raise EvaluationError(f"a worker could not set up the policy: {_worker['init_error']}")
    gripper, obj, trial, seed = job
    key = (gripper, obj)
    runner, spec = _worker["runner"], _worker["spec"]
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
            wrist_self_filter=spec.wrist_self_filter,
            tool_yaw=spec.align_jaw,
            scene=scene_for(spec, obj),
        )
        _worker["sims"][key] = PandaSim(profile, config)
    video_dir = spec.out / "videos"
    frames = [] if trial < spec.videos else None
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


def _ray_episode(init: tuple[EvalSpec, bool], job: tuple[str, str, int, int]) -> dict:
    """One episode in a Ray worker process, which keeps its policy and emulators between tasks of
    the same evaluation (as a pool worker does)."""
    if _worker.get("init") != init:
        _worker.clear()
        _init(*init)
        _worker["init"] = init
    return _episode(job)


def _run(todo: list[tuple], spec: EvalSpec, extended_mapping: bool) -> Iterator[tuple]:
    """`(job, outcome)` in job order: from `spec.workers` local processes, or from Ray tasks on
    the cluster at `spec.ray_address`, joined by `_connect_ray` (Ray schedules them, one CPU each;
    the repository must be at the same path on every node, as the checkpoint path is absolute)."""
    init = (spec, extended_mapping)
    if spec.ray_address is None:
        # numpy's OpenBLAS starts a thread per core in each worker, and they spin while the worker
        # renders and steps the physics: an episode alone then took 5.7 s of CPU for 3.1 s of wall
        # time, 2.9 s with one BLAS thread. Each worker gets one, as it gets one torch thread (set
        # before the spawn: a worker reads it when it loads numpy). Ray gives its tasks one already.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        context = mp.get_context("spawn")
        with context.Pool(min(spec.workers, len(todo)), initializer=_init, initargs=init) as pool:
            yield from zip(todo, pool.imap(_episode, todo), strict=True)
        return
    import ray

    task = ray.remote(num_cpus=1, max_retries=1)(_ray_episode)
    refs = [task.remote(init, job) for job in todo]
    for job, ref in zip(todo, refs, strict=True):
        yield job, ray.get(ref)


def _connect_ray(address: str) -> None:
    """Joins the Ray cluster at `address` before anything is written. A `host:port` is probed
    first: Ray's own connect waits long for a head that is not there."""
    import ray

    host, _, port = address.rpartition(":")
    if address != "auto":
        try:
            socket.create_connection((host, int(port)), timeout=RAY_PROBE_TIMEOUT_S).close()
        except (OSError, ValueError) as e:
            raise EvaluationError(f"--ray {address}: no Ray head answers there ({e})") from e
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as e:
        raise EvaluationError(f"--ray {address}: no Ray cluster joined ({e})") from e


def table(episodes: list[dict], grippers: list[str], objects: list[str]) -> str:
    """table.md's Markdown: success % per object x gripper (the paper's Table II; a cell left out
    shows "-" and is outside the mean), then per cell the failures by cause and the safety figures
    (the cells of `report.summarize`)."""
    cells = summarize({}, episodes, grippers, objects, []).cells
    names = [next((c.gripper for c in cells if c.job_gripper == g), g) for g in grippers]
    lines = ["| object | " + " | ".join(names) + " | mean |", "|---" * (len(grippers) + 2) + "|"]
    for obj in objects:
        # A cell with no episodes was left out (the protocol says why): "-", outside the mean.
        rates = [
            next((c.success_pct for c in cells if c.job_gripper == g and c.object == obj), None)
            for g in grippers
        ]
        ran = [r for r in rates if r is not None]
        mean = f"{sum(ran) / len(ran):.1f}" if ran else "-"
        shown = ["-" if r is None else f"{r:.0f}" for r in rates]
        lines.append(f"| {obj} | " + " | ".join(shown) + f" | {mean} |")
    lines += [
        "",
        "| object | gripper | trials | success % | "
        + " | ".join(FAILURE_CAUSES)
        + " | episodes with a contact | reflex stops | min clearance m"
        + " | grasp height mm, placed / dropped (median) | wall s per episode |",
        "|---" * (len(FAILURE_CAUSES) + 9) + "|",
    ]
    for c in cells:
        causes = " | ".join(str(c.failures[f]) for f in FAILURE_CAUSES)
        wall = "-" if c.mean_wall_s is None else f"{c.mean_wall_s:.1f}"
        lines.append(
            f"| {c.object} | {c.gripper} | {c.trials} | {c.success_pct:.0f} | {causes} | "
            f"{c.episodes_with_contact} | {c.reflex_stops} | {c.min_clearance_m:.4f} | "
            f"{grasp_mm(c.placed_grasp_height_m)} / {grasp_mm(c.dropped_grasp_height_m)} | {wall} |"
        )
    return "\n".join(lines) + "\n"


def protocol_header(protocol: dict) -> str:
    p = protocol  # upgraded to this schema (`records.upgraded_protocol`): every key is there
    mapping = ("extended" if p["extended_mapping"] else "on") if p["mapping"] else "off"
    cloud = "self-filtered" if p["self_filter"] else "raw"
    wrist = "self-filtered" if p["wrist_self_filter"] else "raw"
    error_mm = 1e3 * p["tcp_length_error_m"]
    method = f"method `{p['method']}`; " if p["method"] != "ours" else ""
    calibration = f"; grippers built {error_mm:+g} mm longer than their profiles" if error_mm else ""
    table_mm = 1e3 * p["table_height_error_m"]
    if table_mm:
        calibration += f"; table top truly {table_mm:+g} mm from where the constraints put it"
    reach_mm = 1e3 * p["fingertip_reach_error_m"]
    if reach_mm:
        calibration += f"; fingertips built reaching {reach_mm:+g} mm lower than their profiles say"
    if p["align_jaw"]:
        calibration += "; jaw turned to the object's narrowest yaw before it closes"
    if p["grasp_descent"]:
        calibration += "; open jaw lowered to 3 mm above the projection's floor before it closes"
    if p["held_width_cap_m"] is not None:
        cap_mm = 1e3 * p["held_width_cap_m"]
        calibration += f"; closed jaw's width read as at most {cap_mm:g} mm (the training objects' widest)"
    for c in p["left_out"]:
        calibration += f"; left out: {c['gripper']} x {c['object']} ({c['reason']})"
    for o in p["obstacles"]:
        calibration += f"; obstacle {o['name']} {tuple(o['min_m'])}..{tuple(o['max_m'])} m in the scene"
    grippers, objects = (
        ", ".join(p["train_grippers"]) or "unrecorded",
        ", ".join(p["train_objects"]) or "unrecorded",
    )
    # Validation seeds screen choices; the header says so, lest the table pass for a result.
    seeds = "validation seeds" if p["split"] == "validation" else "seeds"
    return (
        f"cell `{p['cell']}`; checkpoint `{p['checkpoint']}`; {p['pose']} object pose; "
        f"{seeds} {p['seeds'][0]}..{p['seeds'][1]} "
        f"({p['trials']} trials per cell); {method}ablation `{p['ablation']}` (mapping {mapping}, "
        f"projection {p['projection']}); point cloud {cloud}; wrist depth {wrist}; "
        f"trained on {grippers} x {objects}"
        f"{calibration}\n\n"
    )


def _open_folder(spec: EvalSpec, protocol: dict) -> dict[tuple[str, str, int], dict]:
    """Writes the protocol into `spec.out` (refused when the folder holds another's) and returns
    the episodes its log already holds."""
    spec.out.mkdir(parents=True, exist_ok=True)
    try:
        saved = read_protocol(spec.out)
        done = read_episode_log(spec.out)
    except (RecordError, RecordVersionError) as e:
        raise EvaluationError(f"--out {spec.out}: {e}") from e
    if any("grasp_height_m" not in e for e in done.values()):
        raise EvaluationError(
            f"{spec.out} holds episodes of an earlier record schema (without grasp_height_m, "
            "schema < 4): its tables would mix them; use another --out"
        )
    if saved is not None:
        differ = protocol_differences(saved, protocol)
        if differ:
            raise EvaluationError(
                f"{spec.out} holds an evaluation of another protocol ({spec.out / PROTOCOL_FILE}; "
                f"differs in {', '.join(differ)}): use another --out"
            )
    (spec.out / PROTOCOL_FILE).write_text(json.dumps(protocol, indent=1))
    return done


PROGRESS_COLUMNS = (
    TextColumn("{task.description}"),
    BarColumn(),
    MofNCompleteColumn(),
    TextColumn("{task.fields[rate]}"),
    TimeElapsedColumn(),
    TimeRemainingColumn(),
)


def evaluate(spec: EvalSpec) -> str:
    """Runs (or resumes, from `out/episodes.jsonl`) every episode of the spec, after checking it
    whole, and returns table.md's text. `spec.videos` > 0 also writes an animated GIF of the front
    camera for that many trials per cell."""
    # Absolute, so that a worker process (or a Ray node) finds them wherever it starts.
    spec = dataclasses.replace(spec, checkpoint=spec.checkpoint.resolve(), out=spec.out.resolve())
    protocol = protocol_for(spec)
    check_cells(spec)
    if spec.ray_address is not None:
        _connect_ray(spec.ray_address)
    try:
        done = _run_jobs(spec, protocol)
    finally:
        if spec.ray_address is not None:
            import ray

            ray.shutdown()
    jobs = runnable_jobs(spec, protocol)
    episodes = [done[(g, o, s)] for g, o, _, s in jobs]
    write_episodes(spec.out / EPISODES_FILE, protocol, episodes)
    grippers, objects = list(spec.grippers), list(spec.objects)
    text = protocol_header(protocol) + table(episodes, grippers, objects)
    (spec.out / "table.md").write_text(text)
    return text


def left_out_cells(spec: EvalSpec) -> list[dict]:
    """The (gripper, object) cells whose jaw cannot take the object at the cell's yaws (`gadp sim
    check --object`: it opens too little, or closes no narrower than the object is across it): left
    out of the evaluation, each with its reason, never run and counted as a failure or dropped
    unseen."""
    from gadp_stack.sim.object_check import jaw_fit

    cell, out = spec.load_cell(), []
    for g in spec.grippers:
        try:
            gripper = GripperProfile.load(gripper_profile_path(g))
        except (ProfileError, OSError) as e:
            raise EvaluationError(f"--grippers {g}: {e}") from e
        for name, obj in zip(spec.objects, spec.object_profiles, strict=True):
            fit = jaw_fit(obj, object_profile_path(name).parent, gripper, cell)
            if not fit.fits:
                out.append({"gripper": g, "object": name, "reason": fit.reason})
    return out


def runnable_jobs(spec: EvalSpec, protocol: dict) -> list[tuple[str, str, int, int]]:
    """The spec's jobs less the cells its protocol leaves out."""
    left = {(c["gripper"], c["object"]) for c in protocol["left_out"]}
    return [j for j in spec.jobs() if (j[0], j[1]) not in left]


def _run_jobs(spec: EvalSpec, protocol: dict) -> dict[tuple[str, str, int], dict]:
    """Every episode of the spec, by `(job gripper, object, seed)`: those the folder's log holds,
    and the others run now, each logged as it finishes (an interrupted run resumes from there)."""
    done = _open_folder(spec, protocol)
    jobs = runnable_jobs(spec, protocol)
    todo = [j for j in jobs if (j[0], j[1], j[3]) not in done]
    if not todo:
        return done
    with Progress(*PROGRESS_COLUMNS) as progress, (spec.out / EPISODE_LOG_FILE).open("a") as sink:
        task = progress.add_task(
            f"eval {spec.ablation}", total=len(jobs), completed=len(jobs) - len(todo), rate=""
        )
        for job, result in _run(todo, spec, protocol["extended_mapping"]):
            episode = {**result, "job_gripper": job[0]}
            done[(job[0], job[1], job[3])] = episode
            sink.write(json.dumps(episode) + "\n")
            sink.flush()
            wins = sum(e["success"] for e in done.values())
            progress.update(task, advance=1, rate=f"success {wins}/{len(done)}")
    return done
