"""Terminal output that every table-printing command shares: rich tables that stay readable at 80
columns and in pipes (compact borders, cells that wrap instead of being cut to "…"), and the one
JSON document that `--json` prints instead of them."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import msgspec
from rich import box
from rich.console import Console
from rich.table import Table

# A pipe or CI log has no width of its own; rich would take that of a terminal on another stream.
PIPE_WIDTH = 80


def console(stderr: bool = False) -> Console:
    """The terminal's width on a terminal, else 80 columns (unless COLUMNS says otherwise)."""
    out = Console(stderr=stderr)
    if not out.is_terminal and "COLUMNS" not in os.environ:
        out.width = PIPE_WIDTH
    return out


@dataclass(frozen=True)
class Column:
    header: str
    justify: Literal["left", "right"] = "left"


def number(header: str) -> Column:
    return Column(header, "right")


def table(title: str | None, columns: list[Column | str]) -> Table:
    """A table whose cells wrap (long words fold) rather than end in an ellipsis."""
    t = Table(title=title, box=box.SIMPLE_HEAD, show_edge=False, collapse_padding=True, title_justify="left")
    for c in columns:
        c = Column(c) if isinstance(c, str) else c
        t.add_column(c.header, justify=c.justify, overflow="fold", no_wrap=False)
    return t


def print_json(document: object) -> None:
    """Prints a dataclass, msgspec struct, dict or list as one JSON document on stdout."""
    sys.stdout.write(msgspec.json.format(msgspec.json.encode(document), indent=1).decode() + "\n")


@contextlib.contextmanager
def stdout_to_stderr(enabled: bool = True) -> Iterator[None]:
    """Under `--json`, whatever the work prints (progress, notes, a library's table) goes to
    stderr, so stdout holds the JSON document alone."""
    if not enabled:
        yield
        return
    with contextlib.redirect_stdout(sys.stderr):
        yield
