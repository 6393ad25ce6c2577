"""`gadp eval --matrix paper`: the paper's comparison as one resumable command. Every row (a
method's shipped checkpoint, with an ablation for the paper's "ours w/o projection") is evaluated
at the fixed and the randomised pose into a folder of its own, with the `gadp eval` command that
reproduces it, and the folder's results page is written from those files (`gadp report`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gadp_stack.experiments.evaluate import evaluate
from gadp_stack.experiments.results_page import load, render
from gadp_stack.experiments.spec import EvalSpec
from gadp_stack.policy.config import shipped_checkpoint

POSES = ("fixed", "randomised")


@dataclass(frozen=True)
class MatrixRow:
    name: str
    method: str
    ablation: str = "none"


# The paper's Table II rows.
MATRICES = {
    "paper": (
        MatrixRow("dp", "dp"),
        MatrixRow("dp3", "dp3"),
        MatrixRow("ours-no-projection", "ours", "paper-no-projection"),
        MatrixRow("ours-no-gstar", "ours-no-gstar", "no-gstar"),
        MatrixRow("ours", "ours"),
    )
}
PAGE_NAME = "RESULTS.md"


@dataclass(frozen=True)
class MatrixCell:
    folder: str
    row: MatrixRow
    pose: str
    skipped: str | None = None  # why the cell was not run


def _command(row: MatrixRow, pose: str, grippers, objects, trials: int, workers: int, folder: Path) -> str:
    parts = ["gadp eval", f"--method {row.method}"]
    if row.ablation != "none":
        parts.append(f"--ablation {row.ablation}")
    if pose == "randomised":
        parts.append("--randomize")
    parts += [f"--grippers {','.join(grippers)}", f"--objects {','.join(objects)}", f"--trials {trials}"]
    return " ".join([*parts, f"--workers {workers}", f"--out {folder}"])


def run_matrix(
    name: str,
    out: Path,
    grippers: list[str],
    objects: list[str],
    trials: int,
    workers: int,
    ray_address: str | None = None,
) -> list[MatrixCell]:
    """Runs (or resumes) every cell of the matrix `name`; a row whose checkpoint is not shipped is
    skipped and said so. Writes `out/RESULTS.md` from the cells' files."""
    cells = []
    for k, (row, pose) in enumerate((r, p) for r in MATRICES[name] for p in POSES):
        folder = out / f"{k + 1:02d}-{row.name}-{pose}"
        checkpoint = shipped_checkpoint(row.method)
        if not checkpoint.is_file():
            cells.append(
                MatrixCell(
                    folder, row, pose, f"{checkpoint} is not shipped (gadp train --method {row.method})"
                )
            )
            continue
        evaluate(
            EvalSpec(
                checkpoint=checkpoint,
                out=folder,
                grippers=tuple(grippers),
                objects=tuple(objects),
                trials=trials,
                randomize=pose == "randomised",
                method=row.method,
                ablation=row.ablation,
                workers=workers,
                ray_address=ray_address,
            )
        )
        (folder / "command.txt").write_text(
            _command(row, pose, grippers, objects, trials, workers, folder) + "\n"
        )
        cells.append(MatrixCell(str(folder), row, pose))
    if any(c.skipped is None for c in cells):
        page = out / PAGE_NAME
        page.write_text(render(load(out), out.as_posix(), page.as_posix(), draw_plots=True))
    return cells
