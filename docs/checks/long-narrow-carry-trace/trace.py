"""Where the long narrow gripper opens after the lift, with the paper's mapping alone: one JSON line
per episode. Run from the repository root:

    python docs/checks/long-narrow-carry-trace/trace.py CHECKPOINT 100000,100001,...

It drives `PolicyRunner.rollout` as `gadp eval --randomize --grippers <long narrow> --objects block
--no-extended-mapping` does and records, after every action, the TCP, the jaw command and width."""

import json
import sys

from gadp_stack.core import GripperProfile
from gadp_stack.grasp.ggcnn import GraspPredictor
from gadp_stack.paths import GGCNN_WEIGHTS
from gadp_stack.policy.checkpoint import load_policy
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.policy.runner import PolicyRunner
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.torch_runtime import torch

torch.set_num_threads(1)
checkpoint, seeds = sys.argv[1], [int(s) for s in sys.argv[2].split(",")]
policy = load_policy(checkpoint)
runner = PolicyRunner(policy, ObservationPipeline(policy.cfg, GraspPredictor(GGCNN_WEIGHTS)))
sim = PandaSim(
    GripperProfile.load("tests/fixtures/grippers/extra-long-narrow.yaml"),
    SimConfig(self_filter=policy.cfg.self_filter, scene=SceneConfig(randomize_object=True, object="block")),
)
rows = []
step = sim.step


def recording_step(action, **kw):
    obs = step(action, **kw)
    closed = bool(action[7] > action[6])
    rows.append((closed, sim.stats.lifted, obs.tcp[1], obs.proprio[6]))
    return obs


sim.step = recording_step
for seed in seeds:
    rows.clear()
    out = runner.rollout(sim, seed)
    lift = next((i for i, r in enumerate(rows) if r[1]), None)
    carry = rows[lift:] if lift is not None else []
    opened = next((i for i in range(1, len(carry)) if carry[i - 1][0] and not carry[i][0]), None)
    closed_jaw = [r[3] for r in carry[:opened] if r[0]]
    open_y = None if opened is None else round(float(carry[opened][2]), 3)
    print(
        json.dumps(
            {
                "seed": seed,
                "cause": out["cause"],
                "lifted": lift is not None,
                "tcp_y_at_first_open_after_lift_m": open_y,
                "closed_jaw_width_m": [round(float(min(closed_jaw)), 4), round(float(max(closed_jaw)), 4)]
                if closed_jaw
                else None,
            }
        ),
        flush=True,
    )
