"""What `gadp eval` prints: its figures per gripper x object cell, as 80-column tables for the
terminal or as the `--json` document. table.md keeps the Markdown tables (evaluate.table)."""

from __future__ import annotations

from dataclasses import dataclass

from rich.table import Table

from gadp_stack import terminal
from gadp_stack.sim.task import CAUSES

FAILURE_CAUSES = (*(c for c in CAUSES if c != "success"), "refused")


@dataclass(frozen=True)
class CellSummary:
    """One gripper on one object over its trials."""

    object: str
    gripper: str  # the profile's name
    job_gripper: str  # as given to --grippers (a name or a profile path)
    trials: int
    successes: int
    success_pct: float
    failures: dict[str, int]  # every cause of FAILURE_CAUSES, zero included
    episodes_with_contact: int
    reflex_stops: int
    min_clearance_m: float | None
    mean_wall_s: float | None
    # Median grasp height (`cell.EpisodeOutcome.grasp_height_m`) of the placed and of the dropped
    # episodes; None where there are none (or the records predate it).
    placed_grasp_height_m: float | None = None
    dropped_grasp_height_m: float | None = None


def median(values: list[float]) -> float | None:
    if not values:
        return None
    s = sorted(values)
    return (s[(len(s) - 1) // 2] + s[len(s) // 2]) / 2


def grasp_heights(episodes: list[dict]) -> list[float]:
    """The recorded grasp heights: None (the hand never closed on the object) and records from
    before schema 4 (no key) left out."""
    return [h for e in episodes if (h := e.get("grasp_height_m")) is not None]


def grasp_mm(height_m: float | None) -> str:
    return "-" if height_m is None else f"{1e3 * height_m:.0f}"


@dataclass(frozen=True)
class EvalReport:
    protocol: dict
    cells: list[CellSummary]
    files: list[str]  # what the evaluation wrote into its output folder


def summarize(
    protocol: dict, episodes: list[dict], grippers: list[str], objects: list[str], files: list[str]
) -> EvalReport:
    cells = []
    for obj in objects:
        for g in grippers:
            cell = [e for e in episodes if e["job_gripper"] == g and e["object"] == obj]
            if not cell:
                continue
            successes = sum(bool(e["success"]) for e in cell)
            clearances = [e["min_clearance_m"] for e in cell if "min_clearance_m" in e]
            walls = [e["wall_s"] for e in cell if "wall_s" in e]
            cells.append(
                CellSummary(
                    object=obj,
                    gripper=cell[0]["gripper"],
                    job_gripper=g,
                    trials=len(cell),
                    successes=successes,
                    success_pct=100.0 * successes / len(cell),
                    failures={c: sum(e.get("cause") == c for e in cell) for c in FAILURE_CAUSES},
                    episodes_with_contact=sum(e.get("collisions", 0) > 0 for e in cell),
                    reflex_stops=sum(e.get("reflex", 0) for e in cell),
                    min_clearance_m=min(clearances) if clearances else None,
                    mean_wall_s=sum(walls) / len(walls) if walls else None,
                    placed_grasp_height_m=median(grasp_heights([e for e in cell if e["success"]])),
                    dropped_grasp_height_m=median(
                        grasp_heights([e for e in cell if e.get("cause") == "drop"])
                    ),
                )
            )
    return EvalReport(protocol, cells, files)


def success_table(report: EvalReport) -> Table:
    """Success % per object (rows) and gripper (columns), as the paper's Table II."""
    grippers = list(dict.fromkeys(c.gripper for c in report.cells))
    table = terminal.table(
        "Success %", ["object", *(terminal.number(g) for g in grippers), terminal.number("mean")]
    )
    for obj in dict.fromkeys(c.object for c in report.cells):
        rates = {c.gripper: c.success_pct for c in report.cells if c.object == obj}
        mean = sum(rates.values()) / len(rates)
        table.add_row(obj, *(f"{rates[g]:.0f}" if g in rates else "-" for g in grippers), f"{mean:.1f}")
    return table


def cell_table(report: EvalReport) -> Table:
    table = terminal.table(
        "Per cell (n: trials; contacts: episodes with a table contact; reflex: reflex stops; "
        "gap: the closest a fingertip came to the table; wall: mean per episode)",
        [
            "object",
            "gripper",
            terminal.number("n"),
            terminal.number("ok %"),
            "failures",
            terminal.number("contacts"),
            terminal.number("reflex"),
            terminal.number("gap mm"),
            terminal.number("wall s"),
        ],
    )
    for c in report.cells:
        failures = ", ".join(f"{cause} {n}" for cause, n in c.failures.items() if n) or "-"
        table.add_row(
            c.object,
            c.gripper,
            str(c.trials),
            f"{c.success_pct:.0f}",
            failures,
            str(c.episodes_with_contact),
            str(c.reflex_stops),
            "-" if c.min_clearance_m is None else f"{1e3 * c.min_clearance_m:.1f}",
            "-" if c.mean_wall_s is None else f"{c.mean_wall_s:.1f}",
        )
    return table
