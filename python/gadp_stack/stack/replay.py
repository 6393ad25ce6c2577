"""Replays a controller journal through a fresh ControllerCore and compares every output byte."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import msgspec

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import read_records
from gadp_stack.stack.controller_core import (
    ClockFault,
    ControllerCore,
    ControllerSettings,
    JournalStart,
    SwapExpired,
    SwapOrder,
)
from gadp_stack.stack.controller_node import replay_event, swap_record


@dataclass
class ReplayReport:
    inputs: int
    outputs: int
    commands: int
    mismatches: int
    first_mismatch: str | None

    @property
    def identical(self) -> bool:
        return self.mismatches == 0 and self.outputs > 0

    def summary(self) -> str:
        verdict = (
            "byte-identical"
            if self.identical
            else f"{self.mismatches} mismatches (first: {self.first_mismatch})"
        )
        return f"replayed {self.inputs} inputs: {self.outputs} outputs ({self.commands} commands) {verdict}"


def _encoded(o) -> tuple[str, bytes]:
    if isinstance(o, SwapOrder):
        return "out:swap", swap_record(o)
    if isinstance(o, SwapExpired):
        return "out:swap_expired", msgspec.json.encode(o)
    if isinstance(o, ClockFault):  # journaled as the node journals it
        return "out:clock_fault", msgspec.json.encode(o)
    return "out:" + o.key, msg.encode(o.message)


def replay_journal(path: Path) -> ReplayReport:
    """Each `init` record (the controller started, or restarted) begins a fresh core. A kill can
    cut the journal between an input and its outputs: outputs missing only after the very last
    input are not counted as differences."""
    records = list(read_records(path))
    if not records or records[0][0] != "init":
        raise ValueError(f"{path}: not a controller journal (no init record)")
    recorded: list[tuple[str, bytes]] = []
    produced: list[tuple[str, bytes, int]] = []  # (kind, bytes, index of the input that made it)
    inputs = 0
    core = None
    for kind, mono, wall_ns, payload in records:
        if kind == "init":
            init = msgspec.json.decode(payload, type=JournalStart)
            core = ControllerCore(ControllerSettings(**init.settings), init.yaml, init.source)
        elif kind.startswith("out:"):
            recorded.append((kind, payload))
        else:
            inputs += 1
            produced.extend((*_encoded(o), inputs) for o in replay_event(core, kind, mono, wall_ns, payload))
    pairs = list(zip(recorded, produced, strict=False))  # unequal lengths count as mismatches below
    mismatches = sum(r != (p[0], p[1]) for r, p in pairs)
    extra = produced[len(recorded) :]
    if len(recorded) > len(produced) or any(p[2] != inputs for p in extra):
        mismatches += abs(len(recorded) - len(produced))
    first = next((f"output {i} ({r[0]})" for i, (r, p) in enumerate(pairs) if r != (p[0], p[1])), None)
    if first is None and mismatches:
        first = f"{len(recorded)} recorded vs {len(produced)} replayed outputs"
    return ReplayReport(inputs, len(pairs), sum(k == "out:command" for k, _ in recorded), mismatches, first)
