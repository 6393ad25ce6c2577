"""`gadp bench projection|sim|stack|operator|policy`: the benchmarks. Each prints a table, or with `--json`
its figures as one JSON document; `--out DIR` also writes figures.json and latency CDF PNGs."""

from __future__ import annotations

import argparse
from pathlib import Path

from gadp_stack import terminal
from gadp_stack.paths import BASE_GRIPPER


def _add_output_args(p: argparse.ArgumentParser, plots: bool = True) -> None:
    p.add_argument("--json", action="store_true", help="print the figures as JSON instead of the table")
    if plots:
        p.add_argument(
            "--out", type=Path, default=None, help="also write figures.json and latency CDF PNGs here"
        )


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    bench = subparsers.add_parser("bench", help="benchmarks")
    commands = bench.add_subparsers(dest="bench_command", required=True)
    projection = commands.add_parser("projection", help="Rust projection vs reference IPOPT and greedy clamp")
    projection.add_argument("--gripper", default=str(BASE_GRIPPER), help="profile file (default G0)")
    projection.add_argument("--calls", type=int, default=2000, help="timed calls per Rust cell")
    projection.add_argument(
        "--reference-calls", type=int, default=50, help="timed calls of the IPOPT reference"
    )
    projection.add_argument("--seed", type=int, default=0)
    _add_output_args(projection)
    sim = commands.add_parser("sim", help="emulator real-time factor with cameras, gripper swap time")
    sim.add_argument("--episodes", type=int, default=3)
    sim.add_argument("--swaps", type=int, default=12)
    _add_output_args(sim, plots=False)  # no latency samples: its module keeps only the summary
    stack = commands.add_parser(
        "stack", help="stack messaging latency vs raw Zenoh ping, controller tick jitter"
    )
    stack.add_argument("--profile", type=Path, default=Path("configs/profiles/sim.yaml"))
    stack.add_argument("--episodes", type=int, default=2)
    _add_output_args(stack)
    operator = commands.add_parser(
        "operator", help="`gadp gripper set` wall time beyond the swap it reports, on a running stack"
    )
    operator.add_argument("--profile", type=Path, default=Path("configs/profiles/sim.yaml"))
    operator.add_argument("--swaps", type=int, default=10)
    _add_output_args(operator, plots=False)
    obstacles = commands.add_parser(
        "obstacles", help="the running stack against a wall it learns of mid-episode (obstacles/set)"
    )
    obstacles.add_argument("--profile", type=Path, default=Path("configs/profiles/sim.yaml"))
    obstacles.add_argument("--episodes", type=int, default=10)
    obstacles.add_argument(
        "--seed", type=int, required=True, help="the first episode's seed (evaluation seeds)"
    )
    obstacles.add_argument("--out", type=Path, required=True)
    obstacles.add_argument("--json", action="store_true")
    network = commands.add_parser(
        "network", help="the two-host stack over a tc netem link (root): outcomes, commands, stale chunks"
    )
    network.add_argument("--link", choices=("clean", "lossy", "spiky"), required=True, help="netem profile")
    network.add_argument("--episodes", type=int, default=10)
    network.add_argument(
        "--seed", type=int, required=True, help="the first episode's seed (evaluation seeds)"
    )
    network.add_argument(
        "--outage-s", type=float, default=4.0, help="the link cut this long once per episode (0: never)"
    )
    network.add_argument("--out", type=Path, required=True)
    network.add_argument("--json", action="store_true")
    policy = commands.add_parser("policy", help="observation -> safe chunk latency")
    policy.add_argument("--checkpoint", type=Path, default=Path("models/policy/cpu.safetensors"))
    policy.add_argument("--calls", type=int, default=200)
    policy.add_argument("--threads", type=int, default=2)
    policy.add_argument(
        "--preset",
        choices=("cpu", "paper"),
        default=None,
        help="time this preset's network untrained instead of the checkpoint (paper: no trained checkpoint)",
    )
    _add_output_args(policy)
    return bench


def _projection(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.bench import projection as bench_projection

    bench_projection.run(Path(args.gripper), args.calls, args.reference_calls, args.seed, args.json, args.out)
    return 0


def _sim(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.bench import sim as bench

    # The emulator's bench prints its own table: under --json it goes to stderr.
    with terminal.stdout_to_stderr(args.json):
        figures = bench.run(args.episodes, args.swaps)
    if args.json:
        terminal.print_json(figures)
    return 0


def _stack(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.bench import stack as bench

    bench.run(args.profile, args.episodes, args.json, args.out)
    return 0


def _operator(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.bench import operator as bench

    bench.run(args.profile, args.swaps, args.json)
    return 0


def _obstacles(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.bench import obstacles as bench

    run = bench.run(args.profile, args.episodes, args.seed, args.out, args.json)
    return 0 if len(run.episodes) == args.episodes else 1


def _network(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.bench import network as bench
    from gadp_stack.experiments.two_hosts import TwoHostsError, TwoHostsUnavailable
    from gadp_stack.seeds import SeedRangeError

    try:
        run = bench.run(args.link, args.episodes, args.seed, args.outage_s, args.out, args.json)
    except (TwoHostsUnavailable, SeedRangeError, bench.NetworkBenchRefused) as e:
        terminal.console(stderr=True).print(f"[red]refused[/red] {e}", highlight=False)
        return 2
    except TwoHostsError as e:
        terminal.console(stderr=True).print(f"[red]failed[/red] {e}", highlight=False)
        return 1
    return 0 if len(run.episodes) == args.episodes else 1


def _policy(args: argparse.Namespace) -> int:
    from gadp_stack.experiments.bench import policy as bench

    bench.run(args.checkpoint, args.calls, args.threads, args.json, args.out, args.preset)
    return 0


def run(args: argparse.Namespace) -> int:
    handlers = {
        "projection": _projection,
        "sim": _sim,
        "stack": _stack,
        "operator": _operator,
        "obstacles": _obstacles,
        "network": _network,
        "policy": _policy,
    }
    return handlers[args.bench_command](args)
