"""PNG plots of `gadp eval` (from its episodes alone, so they can be redrawn from episodes.json)
and `gadp bench` (latency CDFs). matplotlib is imported inside the functions, with the Agg
backend: no display is needed and commands that draw nothing do not pay for the import."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

DPI = 80
FIGSIZE = (6.4, 4.0)


def pyplot():
    """matplotlib's pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path) -> Path:
    """Writes `fig` as a PNG at the project's resolution and closes it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    pyplot().close(fig)
    return path


def _in_order(values: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(values))


def success_by_gripper(episodes: list[dict], path: Path) -> Path:
    """Success rate per gripper, one bar per object."""
    plt = pyplot()
    grippers = _in_order([e["gripper"] for e in episodes])
    objects = _in_order([e["object"] for e in episodes])
    fig, ax = plt.subplots(figsize=FIGSIZE)
    width = 0.8 / max(1, len(objects))
    for k, obj in enumerate(objects):
        rates = []
        for g in grippers:
            cell = [e for e in episodes if e["gripper"] == g and e["object"] == obj]
            rates.append(100.0 * sum(bool(e["success"]) for e in cell) / len(cell) if cell else 0.0)
        offset = (k - (len(objects) - 1) / 2) * width  # the objects' bars side by side per gripper
        ax.bar([i + offset for i in range(len(grippers))], rates, width, label=obj)
    ax.set_xticks(range(len(grippers)), grippers)
    ax.set_ylim(0, 100)
    ax.set_ylabel("success %")
    ax.set_title(f"Success per gripper ({len(episodes)} episodes)")
    ax.legend()
    return save(fig, path)


def clearance_histogram(episodes: list[dict], path: Path) -> Path:
    """Minimum fingertip clearance above the table over the episodes, in mm."""
    plt = pyplot()
    clearances = [1e3 * e["min_clearance_m"] for e in episodes if "min_clearance_m" in e]
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ax.hist(clearances, bins=min(30, max(1, len(clearances))))
    ax.set_xlabel("min fingertip clearance mm")
    ax.set_ylabel("episodes")
    ax.set_title("Closest fingertip approach to the table per episode")
    return save(fig, path)


def wall_time_per_episode(episodes: list[dict], path: Path) -> Path:
    """Wall time of every timed episode in job order, one colour per gripper."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=FIGSIZE)
    timed = [(i, e) for i, e in enumerate(episodes) if "wall_s" in e]
    for g in _in_order([e["gripper"] for _, e in timed]):
        points = [(i, e["wall_s"]) for i, e in timed if e["gripper"] == g]
        ax.plot(*zip(*points, strict=True), "o", markersize=3, label=g)
    ax.set_xlabel("episode")
    ax.set_ylabel("wall s")
    ax.set_title("Wall time per episode")
    if timed:
        ax.legend()
    return save(fig, path)


EVAL_PLOTS = ("success.png", "clearance.png", "wall_time.png")


def eval_plots(episodes: list[dict], out: Path) -> list[Path]:
    """The three plots of an evaluation (`EVAL_PLOTS`), written into `out` beside its table.md."""
    drawers = (success_by_gripper, clearance_histogram, wall_time_per_episode)
    return [draw(episodes, out / name) for draw, name in zip(drawers, EVAL_PLOTS, strict=True)]


def latency_cdf(panels: Mapping[str, Mapping[str, Sequence[float]]], path: Path, unit: str) -> Path:
    """Empirical CDFs of latency samples: one panel per key of `panels`, one line per series; the
    time axis is logarithmic where the samples are positive and span more than 20x."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(FIGSIZE[0] * max(1, len(panels)) / 1.5, FIGSIZE[1]))
    for ax, (title, series) in zip(axes if len(panels) > 1 else [axes], panels.items(), strict=True):
        for label, samples in series.items():
            if samples:
                xs = sorted(samples)
                ax.step(xs, [(k + 1) / len(xs) for k in range(len(xs))], where="post", label=label)
        every = [x for samples in series.values() for x in samples]
        if every and min(every) > 0 and min(every) * 20 < max(every):
            ax.set_xscale("log")
        ax.set_xlabel(unit)
        ax.set_ylabel("fraction of calls")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        if every:
            ax.legend(fontsize="small")
    return save(fig, path)


def safety_traces(
    panels: Mapping[str, Mapping[str, Mapping[str, Sequence[float]]]], eps_safe_m: float, path: Path
) -> Path:
    """The safety figure: per gripper (a column), the TCP height (top) and the lowest fingertip's
    clearance above the surface below it (bottom) over an episode, one line per method, against
    the table plane and `eps_safe_m`. `panels[gripper][label]` is an episode's `trace`."""
    plt = pyplot()
    fig, axes = plt.subplots(2, len(panels), figsize=(4.2 * len(panels), 5.6), sharex="col", squeeze=False)
    for col, (gripper, lines) in enumerate(panels.items()):
        top, bottom = axes[0][col], axes[1][col]
        for label, trace in lines.items():
            (line,) = top.plot(trace["t_s"], [1e3 * z for z in trace["tcp_z_m"]], label=label)
            bottom.plot(trace["t_s"], [1e3 * c for c in trace["clearance_m"]], color=line.get_color())
        top.set_title(gripper)
        top.set_ylabel("TCP height, mm")
        bottom.axhline(0.0, color="k", linewidth=1.0)
        bottom.axhline(1e3 * eps_safe_m, color="r", linestyle="--", linewidth=1.0, label="eps_safe")
        bottom.set_ylabel("fingertip clearance, mm")
        bottom.set_xlabel("time, s")
        bottom.set_ylim(-15.0, 80.0)
        for ax in (top, bottom):
            ax.grid(True, alpha=0.3)
        top.legend(fontsize="small")
        bottom.legend(fontsize="small", loc="upper right")
    return save(fig, path)


def write_bench_figures(
    out: Path, figures: object, panels: Mapping[str, Mapping[str, Sequence[float]]], unit: str
) -> list[Path]:
    """A bench's figures.json (the document its `--json` prints) and its latency_cdf.png, in `out`."""
    import msgspec

    out.mkdir(parents=True, exist_ok=True)
    document = out / "figures.json"
    document.write_bytes(msgspec.json.format(msgspec.json.encode(figures), indent=1))
    return [document, latency_cdf(panels, out / "latency_cdf.png", unit)]


def rss_over_time(series: Mapping[str, Sequence[tuple[float, int]]], path: Path) -> Path:
    """Resident memory of each node over a soak (`(seconds, kB)` samples; a restart shows as a drop)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=FIGSIZE)
    for node, samples in series.items():
        if samples:
            ax.plot([t / 60.0 for t, _ in samples], [kb / 1024.0 for _, kb in samples], label=node)
    ax.set_xlabel("minutes")
    ax.set_ylabel("RSS MiB")
    ax.legend(fontsize="small")
    return save(fig, path)
