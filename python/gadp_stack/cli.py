"""The `gadp` command line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from gadp_stack.core import GripperProfile, ProfileError, profile_json_schema
from gadp_stack.paths import BASE_GRIPPER, GRIPPER_DIR, PROFILE_SCHEMA
from gadp_stack.seeds import EVALUATION_SEEDS


def _profiles_check(args: argparse.Namespace) -> int:
    console = Console()
    paths: list[Path] = []
    for given in args.paths or [GRIPPER_DIR]:
        given = Path(given)
        paths.extend(sorted(given.glob("*.yaml")) if given.is_dir() else [given])
    if not paths:
        console.print("[red]no profile files found[/red]")
        return 1
    table = Table(title="Gripper profiles")
    for column in ("file", "name", "kind", "TCP m", "jaw m", "fingertip below TCP m", "id"):
        table.add_column(column)
    failures = 0
    for path in paths:
        try:
            p = GripperProfile.load(path)
        except ProfileError as e:
            failures += 1
            table.add_row(str(path), "[red]refused[/red]", "", "", "", "", str(e))
            continue
        table.add_row(
            str(path),
            p.name,
            p.kind,
            f"{p.tcp_length_m:.4f}",
            f"{p.max_width_m:.4f}",
            f"{p.fingertip_below_tcp_m:.4f}",
            p.id,
        )
    console.print(table)
    console.print(f"{len(paths) - failures} valid, {failures} refused")
    return 1 if failures else 0


def _write_or_print(text: str, path: Path, write: bool) -> int:
    if write:
        path.write_text(text)
        print(f"wrote {path}")
    else:
        sys.stdout.write(text)
    return 0


def _schema(args: argparse.Namespace) -> int:
    return _write_or_print(profile_json_schema(), PROFILE_SCHEMA, args.write)


def _demo(_: argparse.Namespace) -> int:
    from gadp_stack import demo

    demo.run()
    return 0


def _bench_projection(args: argparse.Namespace) -> int:
    from gadp_stack import bench_projection

    bench_projection.run(Path(args.gripper), args.calls, args.reference_calls, args.seed, args.json)
    return 0


def _load_gripper(name_or_path: str) -> GripperProfile:
    from gadp_stack.paths import gripper_profile_path

    return GripperProfile.load(gripper_profile_path(name_or_path))


def _sim_config(args: argparse.Namespace, render: bool):
    from gadp_stack.sim.env import SimConfig
    from gadp_stack.sim.scene import SceneConfig

    return SimConfig(
        render=render,
        randomize_start=args.randomize and getattr(args, "randomize_start", False),
        scene=SceneConfig(object=args.object, randomize_object=args.randomize),
    )


def _sim_check(args: argparse.Namespace) -> int:
    import json as _json

    from gadp_stack.sim.check import measure
    from gadp_stack.sim.grippers import GripperBuildError

    console = Console()
    failed = 0
    for given in args.profiles:
        try:
            profile = _load_gripper(given)
            measured = measure(profile)
        except (ProfileError, GripperBuildError) as e:
            console.print(f"[red]refused[/red] {e}")
            failed += 1
            continue
        tolerance = _json.loads(profile.to_json())["calibration"]["tolerance_m"]
        table = Table(title=f"{profile.name} ({given}), tolerance {tolerance * 1e3:.2f} mm")
        for column in ("quantity", "profile m", "measured m", "difference mm", "verdict"):
            table.add_column(column)
        for m in measured:
            ok = abs(m.error_m) <= tolerance
            failed += not ok
            table.add_row(
                m.quantity,
                f"{m.profile_m:.5f}",
                f"{m.measured_m:.5f}",
                f"{m.error_m * 1e3:+.2f}",
                "ok" if ok else "[red]MISMATCH[/red]",
            )
        console.print(table)
    return 1 if failed else 0


def _sim_expert(args: argparse.Namespace) -> int:
    import json as _json

    from gadp_stack.sim.env import PandaSim
    from gadp_stack.sim.expert import run_episode

    sim = PandaSim(_load_gripper(args.gripper), _sim_config(args, render=False))
    outcomes = [run_episode(sim, args.seed + i) for i in range(args.episodes)]
    wins = sum(o["success"] for o in outcomes)
    pose = "randomised" if args.randomize else "fixed"
    print(
        f"expert with {sim.profile.name} on the {args.object} ({pose} pose): "
        f"{wins}/{len(outcomes)} = {100 * wins / len(outcomes):.1f}% success"
    )
    if args.json:
        args.json.write_text(_json.dumps(outcomes, indent=1))
    return 0


def _collect(args: argparse.Namespace) -> int:
    from gadp_stack.sim.collect import collect

    outcomes = collect(
        _load_gripper(args.gripper), args.episodes, args.out, _sim_config(args, render=True), args.seed
    )
    wins = sum(o["success"] for o in outcomes)
    print(f"wrote {len(outcomes)} episodes ({wins} successful) to {args.out}")
    return 0


def _bench_sim(args: argparse.Namespace) -> int:
    from gadp_stack.sim import bench

    bench.run(args.episodes, args.swaps)
    return 0


def _train_grasp(args: argparse.Namespace) -> int:
    from gadp_stack.grasp.train import train

    record = train(args.samples, args.epochs, args.batch, args.seed, args.out)
    print(json.dumps(record, indent=2))
    return 0


def _train(args: argparse.Namespace) -> int:
    import os

    # glibc returns large activation buffers to the OS every step and re-faults them; keeping them
    # made training 1.8-2.7x faster on this project's cpu preset (measured on a 2-core host). The
    # allocator reads these only at start-up.
    if os.environ.get("MALLOC_MMAP_MAX_") is None:
        env = {**os.environ, "MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(1 << 40)}
        os.execve(sys.executable, [sys.executable, "-m", "gadp_stack.cli", *sys.argv[1:]], env)
    from gadp_stack.policy.config import PRESETS
    from gadp_stack.policy.train import train

    command = "gadp " + " ".join(sys.argv[1:])
    cfg = dataclasses.replace(PRESETS[args.preset], self_filter=args.self_filter)
    record = train(cfg, args.data, args.out, args.steps, args.batch, args.lr, args.seed, command)
    print(json.dumps(record, indent=2))
    return 0


def _export_checkpoint(args: argparse.Namespace) -> int:
    from gadp_stack.policy.train import export_checkpoint

    record = export_checkpoint(args.state, args.out, "gadp " + " ".join(sys.argv[1:]))
    print(f"wrote {args.out}: step {record['steps']} of {record['steps_planned']}")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from gadp_stack.policy.evaluate import EvaluationError, evaluate

    try:
        print(
            evaluate(
                args.checkpoint,
                args.grippers.split(","),
                args.objects.split(","),
                args.trials,
                args.out,
                args.workers,
                ablation=args.ablation,
                mode=args.mode,
                randomize=args.randomize,
                first_seed=args.seed,
                videos=args.videos,
                projection_steps=args.projection_steps,
                tcp_length_error_m=args.calibration_error_mm / 1e3,
            )
        )
    except EvaluationError as e:
        Console(stderr=True).print(f"[red]refused[/red] {e}")
        return 2
    return 0


def _bench_policy(args: argparse.Namespace) -> int:
    from gadp_stack.policy import bench

    bench.run(args.checkpoint, args.calls, args.threads)
    return 0


def _run(args: argparse.Namespace) -> int:
    from gadp_stack.stack import launch
    from gadp_stack.stack.profile import LaunchProfileError, load_profile

    try:
        profile = load_profile(args.profile, args.gripper, args.namespace)
    except LaunchProfileError as e:
        Console(stderr=True).print(f"[red]refused[/red] {e}")
        return 2
    host = args.host or profile.spec.hosts()[0]
    if host not in profile.spec.zenoh:
        Console(stderr=True).print(
            f"[red]refused[/red] --host {host}: the profile defines hosts {sorted(profile.spec.zenoh)}"
        )
        return 2
    run_dir = args.run_dir or launch.default_run_dir(profile)
    return launch.run(profile, host, args.episodes, run_dir, duration_s=args.duration)


def _gripper_set(args: argparse.Namespace) -> int:
    from gadp_stack.stack.operator import set_gripper

    return set_gripper(args.gripper, args.profile, args.host, args.namespace, args.timeout)


def _replay(args: argparse.Namespace) -> int:
    from gadp_stack.stack.replay import replay_journal

    report = replay_journal(args.journal if args.journal.is_file() else args.journal / "controller.journal")
    print(report.summary())
    return 0 if report.identical else 1


def _launch_schema(args: argparse.Namespace) -> int:
    from gadp_stack.paths import LAUNCH_SCHEMA
    from gadp_stack.stack.profile import json_schema

    return _write_or_print(
        json.dumps(json_schema(), indent=2, sort_keys=True) + "\n", LAUNCH_SCHEMA, args.write
    )


def _bench_stack(args: argparse.Namespace) -> int:
    from gadp_stack.stack import bench

    bench.run(args.profile, args.episodes, args.json)
    return 0


def _add_scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--object", default="block", choices=("block", "banana"))
    p.add_argument("--randomize", action="store_true", help="randomise the object pose from the seed")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gadp", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)

    profiles = commands.add_parser("profiles", help="gripper profile tools")
    profiles_commands = profiles.add_subparsers(dest="profiles_command", required=True)
    check = profiles_commands.add_parser(
        "check", help="validate profile files or folders (default: configs/grippers)"
    )
    check.add_argument("paths", nargs="*")
    check.set_defaults(func=_profiles_check)

    schema = commands.add_parser("schema", help="print the gripper profile JSON schema")
    schema.add_argument("--write", action="store_true", help=f"write it to {PROFILE_SCHEMA}")
    schema.set_defaults(func=_schema)
    launch_schema = commands.add_parser("launch-schema", help="print the launch profile JSON schema")
    launch_schema.add_argument(
        "--write", action="store_true", help="write it to configs/schema/launch-profile.schema.json"
    )
    launch_schema.set_defaults(func=_launch_schema)

    demo = commands.add_parser("demo", help="gripper mapping and safety projection on every shipped gripper")
    demo.set_defaults(func=_demo)

    sim = commands.add_parser("sim", help="the MuJoCo emulator")
    sim_commands = sim.add_subparsers(dest="sim_command", required=True)
    sim_check = sim_commands.add_parser(
        "check", help="measure grippers built from profiles against the profiles"
    )
    sim_check.add_argument("profiles", nargs="+", help="gripper names (G3) or profile paths")
    sim_check.set_defaults(func=_sim_check)
    sim_expert = sim_commands.add_parser("expert", help="success rate of the scripted expert")
    sim_expert.add_argument("--gripper", default="G0")
    sim_expert.add_argument("--episodes", type=int, default=50)
    sim_expert.add_argument("--json", type=Path, default=None, help="write every episode's outcome")
    _add_scene_args(sim_expert)
    sim_expert.set_defaults(func=_sim_expert)

    collect = commands.add_parser("collect", help="record expert demonstrations to a zarr dataset")
    collect.add_argument("--gripper", default="G0")
    collect.add_argument("--episodes", type=int, default=59)
    collect.add_argument("--out", type=Path, required=True)
    collect.add_argument(
        "--no-randomize-start",
        dest="randomize_start",
        action="store_false",
        help="with --randomize: start every episode at the home pose (default: a random offset)",
    )
    _add_scene_args(collect)
    collect.set_defaults(func=_collect)

    grasp = commands.add_parser(
        "train-grasp", help="train GG-CNN on rendered depth with analytic grasp labels"
    )
    grasp.add_argument("--samples", type=int, default=2000)
    grasp.add_argument("--epochs", type=int, default=12)
    grasp.add_argument("--batch", type=int, default=16)
    grasp.add_argument("--seed", type=int, default=0)
    grasp.add_argument("--out", type=Path, default=Path("models/ggcnn/ggcnn.safetensors"))
    grasp.set_defaults(func=_train_grasp)

    train = commands.add_parser("train", help="train the policy on a `gadp collect` dataset (resumes)")
    train.add_argument(
        "--data", type=Path, nargs="+", required=True, help="one or more `gadp collect` datasets"
    )
    train.add_argument(
        "--self-filter", action="store_true", help="train on the point cloud without the robot's own points"
    )
    train.add_argument("--preset", default="cpu", choices=("cpu", "paper"))
    train.add_argument("--steps", type=int, default=3000)
    train.add_argument("--batch", type=int, default=64)
    train.add_argument("--lr", type=float, default=3e-4)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--out", type=Path, default=Path("models/policy/cpu.safetensors"))
    train.set_defaults(func=_train)

    export = commands.add_parser(
        "export-checkpoint", help="write the EMA weights of an unfinished run's saved state"
    )
    export.add_argument("state", type=Path, help="the run's *.train-state.pt")
    export.add_argument("--out", type=Path, required=True)
    export.set_defaults(func=_export_checkpoint)

    ev = commands.add_parser("eval", help="closed-loop evaluation over grippers x objects x trials")
    ev.add_argument("--checkpoint", type=Path, default=Path("models/policy/cpu.safetensors"))
    ev.add_argument("--grippers", default="G0,G1,G2,G3,G4,G5", help="names or profile paths, comma-separated")
    ev.add_argument("--objects", default="block,banana")
    ev.add_argument("--trials", type=int, default=20)
    ev.add_argument("--out", type=Path, required=True)
    ev.add_argument("--workers", type=int, default=2)
    ev.add_argument(
        "--ablation",
        default="none",
        help="none | no-mapping | no-projection (mapping on) | "
        "paper-no-projection (mapping and projection off, the paper's row) | no-gstar (an RGB checkpoint)",
    )
    ev.add_argument(
        "--randomize", action="store_true", help="randomise the object's x, y and yaw over the scene region"
    )
    ev.add_argument("--mode", default="joint", choices=("joint", "greedy", "independent"))
    ev.add_argument(
        "--seed",
        type=int,
        default=EVALUATION_SEEDS.start,
        help=f"first evaluation seed ({EVALUATION_SEEDS.start}..{EVALUATION_SEEDS.stop - 1})",
    )
    ev.add_argument("--videos", type=int, default=0, help="write a GIF of the first N trials of every cell")
    ev.add_argument(
        "--calibration-error-mm",
        type=float,
        default=0.0,
        help="build every gripper this much longer than its profile says (policy and projection "
        "keep the profile)",
    )
    ev.add_argument(
        "--projection-steps",
        type=int,
        default=None,
        help="project after each of the last K DDIM steps (default: the checkpoint's)",
    )
    ev.set_defaults(func=_eval)

    run = commands.add_parser("run", help="start the stack from a launch profile and run episodes")
    run.add_argument("profile", type=Path)
    run.add_argument("--episodes", type=int, default=1)
    run.add_argument("--gripper", default=None, help="gripper name or profile path (overrides the profile's)")
    run.add_argument("--host", default=None, help="which host of the profile this is (default: its first)")
    run.add_argument("--namespace", default=None, help="overrides the profile's key namespace")
    run.add_argument("--run-dir", type=Path, default=None)
    run.add_argument(
        "--duration", type=float, default=None, help="hosts without the sim: stop after this many seconds"
    )
    run.set_defaults(func=_run)

    gripper = commands.add_parser("gripper", help="gripper operations on a running stack")
    gripper_commands = gripper.add_subparsers(dest="gripper_command", required=True)
    gset = gripper_commands.add_parser(
        "set", help="hot-swap the mounted gripper (validated first; applied at the next chunk boundary)"
    )
    gset.add_argument("gripper", help="gripper name (G3) or profile path")
    gset.add_argument(
        "--profile",
        type=Path,
        default=Path("configs/profiles/sim.yaml"),
        help="launch profile of the running stack",
    )
    gset.add_argument("--host", default=None)
    gset.add_argument("--namespace", default=None)
    gset.add_argument("--timeout", type=float, default=10.0)
    gset.set_defaults(func=_gripper_set)

    rp = commands.add_parser(
        "replay", help="replay a controller journal; exit 1 unless the commands are byte-identical"
    )
    rp.add_argument("journal", type=Path, help="a run folder or its controller.journal")
    rp.set_defaults(func=_replay)

    bench = commands.add_parser("bench", help="benchmarks")
    bench_commands = bench.add_subparsers(dest="bench_command", required=True)
    projection = bench_commands.add_parser(
        "projection", help="Rust projection vs reference IPOPT and greedy clamp"
    )
    projection.add_argument("--gripper", default=str(BASE_GRIPPER), help="profile file (default G0)")
    projection.add_argument("--calls", type=int, default=2000, help="timed calls per Rust cell")
    projection.add_argument(
        "--reference-calls", type=int, default=50, help="timed calls of the IPOPT reference"
    )
    projection.add_argument("--seed", type=int, default=0)
    projection.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    projection.set_defaults(func=_bench_projection)
    bench_sim = bench_commands.add_parser(
        "sim", help="emulator real-time factor with cameras, gripper swap time"
    )
    bench_sim.add_argument("--episodes", type=int, default=3)
    bench_sim.add_argument("--swaps", type=int, default=12)
    bench_sim.set_defaults(func=_bench_sim)
    bench_stack = bench_commands.add_parser(
        "stack", help="stack messaging latency vs raw Zenoh ping, controller tick jitter"
    )
    bench_stack.add_argument("--profile", type=Path, default=Path("configs/profiles/sim.yaml"))
    bench_stack.add_argument("--episodes", type=int, default=2)
    bench_stack.add_argument("--json", type=Path, default=None)
    bench_stack.set_defaults(func=_bench_stack)
    bench_policy = bench_commands.add_parser("policy", help="observation -> safe chunk latency")
    bench_policy.add_argument("--checkpoint", type=Path, default=Path("models/policy/cpu.safetensors"))
    bench_policy.add_argument("--calls", type=int, default=200)
    bench_policy.add_argument("--threads", type=int, default=2)
    bench_policy.set_defaults(func=_bench_policy)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
