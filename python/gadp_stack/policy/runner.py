"""Closed-loop rollouts of the policy in the emulator: observation history -> G*/mapping ->
DDIM with projection -> execute `n_action_steps` actions -> repeat."""

from __future__ import annotations

from collections import deque

import numpy as np

from gadp_stack.core import GripperMapping, GripperProfile
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.policy.policy import GADPPolicy, Sampler
from gadp_stack.sim.env import Observation, PandaSim

MAX_ACTIONS = 90  # the expert needs about 50


class PolicyRunner:
    def __init__(self, policy: GADPPolicy, pipeline: ObservationPipeline) -> None:
        self.policy = policy
        self.cfg = policy.cfg
        self.pipeline = pipeline
        self.base = GripperProfile.load(BASE_GRIPPER)

    def _encode(self, obs: Observation, mapping: GripperMapping) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (
            self.pipeline.points(obs.point_cloud),
            self.pipeline.state(obs.proprio, mapping)[0],
            self.pipeline.maps(obs.wrist_depth[None], obs.wrist_rgb[None])[0],
        )

    def rollout(self, sim: PandaSim, seed: int, max_actions: int = MAX_ACTIONS, frames: list | None = None) -> dict:
        """One episode; with `frames`, the front camera's RGB image after every action is appended."""
        obs = sim.reset(seed)
        mapping = GripperMapping(self.base, sim.profile)
        sampler = Sampler(self.policy, sim.profile, seed=seed)
        history = deque([self._encode(obs, mapping)] * self.cfg.n_obs_steps, maxlen=self.cfg.n_obs_steps)
        statuses: dict[str, int] = {}
        while sim.stats.actions < max_actions and not sim.stats.reflex and not sim.success():
            points, state, maps = (np.stack(x) for x in zip(*history))
            result = sampler.sample(points, state, maps, start_tcp=sim.planning_origin())
            statuses[result.projection_status] = statuses.get(result.projection_status, 0) + 1
            for action in result.actions:
                obs = sim.step(action)
                history.append(self._encode(obs, mapping))
                if frames is not None:
                    frames.append(sim.cameras["front"].render_rgb(sim.data))
                if sim.stats.reflex or sim.success():
                    break
        return {**sim.outcome(), "projection_statuses": statuses}
