"""Wall time per episode and per action of each arm's records against the Panda's, over the
episodes both ran: `python ratios.py PANDA.json NAME ARM.json [NAME ARM.json ...]`."""

import json
import statistics
import sys


def load(path: str) -> dict:
    return {(e["gripper"], e["object"], e["seed"]): e for e in json.load(open(path))["episodes"]}


panda = load(sys.argv[1])
for name, path in zip(sys.argv[2::2], sys.argv[3::2], strict=True):
    arm = load(path)
    keys = sorted(k for k in panda if k in arm)
    pw = statistics.mean(panda[k]["wall_s"] for k in keys)
    aw = statistics.mean(arm[k]["wall_s"] for k in keys)
    pa = statistics.mean(panda[k]["actions"] for k in keys)
    aa = statistics.mean(arm[k]["actions"] for k in keys)
    print(
        f"{name}: {len(keys)} episodes matched; mean wall per episode {aw:.2f} s vs Panda {pw:.2f} s "
        f"= {aw / pw:.2f}x; actions {aa:.1f} vs {pa:.1f}; per action {aw / aa * 1000:.0f} ms vs "
        f"{pw / pa * 1000:.0f} ms = {(aw / aa) / (pw / pa):.2f}x"
    )
