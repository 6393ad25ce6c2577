"""Replays a controller journal through a fresh ControllerCore and compares every output byte."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from gadp_stack.bus import messages as msg
from gadp_stack.bus.recordlog import read_records
from gadp_stack.stack.controller_core import ControllerCore, ControllerSettings
from gadp_stack.stack.controller_node import replay_event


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
        verdict = "byte-identical" if self.identical else f"{self.mismatches} mismatches (first: {self.first_mismatch})"
        return f"replayed {self.inputs} inputs: {self.outputs} outputs ({self.commands} commands) {verdict}"


def _encoded(o) -> tuple[str, bytes]:
    if o.swap is not None:
        return "out:swap", o.swap[0].encode()
    return "out:" + o.key, msg.encode(o.message)


def replay_journal(path: Path) -> ReplayReport:
    records = list(read_records(path))
    if not records or records[0][0] != "init":
        raise ValueError(f"{path}: not a controller journal (no init record)")
    init = json.loads(records[0][3])
    core = ControllerCore(ControllerSettings(**init["settings"]), init["yaml"], init["source"])
    recorded = [(k, p) for k, _, _, p in records[1:] if k.startswith("out:")]
    produced: list[tuple[str, bytes]] = []
    inputs = 0
    for kind, mono, wall_ns, payload in records[1:]:
        if kind.startswith("out:"):
            continue
        inputs += 1
        produced.extend(_encoded(o) for o in replay_event(core, kind, mono, wall_ns, payload))
    n = min(len(recorded), len(produced))
    mismatches = sum(a != b for a, b in zip(recorded, produced)) + abs(len(recorded) - len(produced))
    first = next((f"output {i} ({a[0]})" for i, (a, b) in enumerate(zip(recorded, produced)) if a != b), None)
    if first is None and len(recorded) != len(produced):
        first = f"{len(recorded)} recorded vs {len(produced)} replayed outputs"
    return ReplayReport(inputs, n, sum(k == "out:command" for k, _ in recorded), mismatches, first)
