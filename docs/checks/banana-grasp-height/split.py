"""The banana's outcomes of the Franka-hand grippers (G0..G4) split by grasp height: run as
`python docs/checks/banana-grasp-height/split.py EPISODES.json ...`."""

import sys
from pathlib import Path

from gadp_stack.experiments.records import read_episodes

# The widest line of the banana's thickest capsule lies 2 cm up; G0's pads reach 1 cm below its TCP.
SPLIT_M = 0.0285

for name in sys.argv[1:]:
    _, episodes = read_episodes(Path(name))
    banana = [e for e in episodes if e["object"] == "banana" and e["gripper"] != "G5"]
    closed = [e for e in banana if e.get("grasp_height_m") is not None]
    low = [e for e in closed if e["grasp_height_m"] <= SPLIT_M]
    high = [e for e in closed if e["grasp_height_m"] > SPLIT_M]
    causes = lambda group: ", ".join(  # noqa: E731
        f"{c} {n}"
        for c in ("success", "drop", "missed_grasp", "timeout")
        if (n := sum(e["cause"] == c for e in group))
    )
    print(
        f"{name}: {len(banana)} episodes, {len(closed)} closed on it; "
        f"at most {SPLIT_M * 1e3:.1f} mm: {len(low)} ({causes(low)}); higher: {len(high)} ({causes(high)})"
    )
