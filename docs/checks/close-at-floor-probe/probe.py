"""Probe (docs/checks/close-at-floor-probe/README.md): the shipped checkpoint on the banana, G0..G4,
with one descent to the projection's floor before the jaw first closes. Args: CELL FIRST_SEED TRIALS."""

import collections
import sys
import tempfile
from pathlib import Path

import numpy as np

from gadp_stack.experiments import evaluate as ev
from gadp_stack.experiments.spec import EvalSpec
from gadp_stack.policy.config import shipped_checkpoint
from gadp_stack.sim import env as envmod

cell, s0, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
orig = envmod.PandaSim.step
extra = {"n": 0}


def step(self, action, on_tick=None, frames=True):
    a = np.asarray(action, dtype=float)
    if a[7] > a[6] and not self.gripper_closed:
        floor = self.table_top_z + 0.01 + self.profile.fingertip_below_tcp_m + 0.003
        z = self.planning_origin()[2]
        if z - floor > 0.004:
            d = np.zeros(8)
            d[2] = max(-0.05, floor - z)
            d[6] = 1.0
            orig(self, d, on_tick, False)
            extra["n"] += 1
    return orig(self, action, on_tick, frames)


envmod.PandaSim.step = step
grips = ("G0", "G1", "G2", "G3", "G4")
spec = EvalSpec(
    checkpoint=shipped_checkpoint("ours"),
    out=Path(tempfile.mkdtemp()),
    grippers=grips,
    objects=("banana",),
    trials=n,
    first_seed=s0,
    randomize=True,
    method="ours",
    workers=1,
    cell=cell,
)
ev._init(spec, False)
res = []
for g in grips:
    for i in range(n):
        r = ev._episode((g, "banana", i, s0 + i))
        res.append(r["cause"])
        print(g, s0 + i, r["cause"], r["grasp_height_m"], flush=True)
print(cell, collections.Counter(res), "guarded descents", extra["n"])
