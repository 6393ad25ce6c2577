"""Progress bars shared by the commands that train a network."""

from __future__ import annotations

from rich.progress import BarColumn, MofNCompleteColumn, ProgressColumn, TextColumn, TimeRemainingColumn


def training_columns() -> tuple[ProgressColumn, ...]:
    """Description, bar, step count, the task's `loss` field and the time remaining."""
    return (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[loss]}"),
        TimeRemainingColumn(),
    )
