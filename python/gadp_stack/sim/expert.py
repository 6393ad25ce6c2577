"""The scripted expert: does the task with G0 the way the paper's joystick demonstrations were
made: 2 Hz relative steps of about 2 cm (approach, descend, close, lift, carry, lower, release,
retreat), with mild randomness so that demonstrations differ."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gadp_stack.cell import Observation
from gadp_stack.core import ACTION_DIM
from gadp_stack.sim.env import PandaSim

# Shortest step the expert may take, in metres: a quarter of its default 2 cm.
MIN_STEP_M = 0.005
# Lowest TCP height the expert grasps at, in metres, whatever the object: 2 cm, the radius of the
# banana it was first set for (an object's centre lower than that is gripped there).
LOWEST_GRASP_TCP_Z_M = 0.02


@dataclass(frozen=True)
class ExpertConfig:
    """The expert's habits; validated at construction."""

    step_m: float = 0.02
    step_jitter: float = 0.15
    lateral_noise_m: float = 0.001
    waypoint_noise_m: float = 0.002
    hover_z_m: tuple[float, float] = (0.12, 0.16)
    carry_z_m: float = 0.15
    place_z_m: float = 0.11
    retreat_z_m: float = 0.2
    close_actions: tuple[int, int] = (2, 3)
    open_actions: int = 2
    arrive_tolerance_m: float = 0.003
    max_actions: int = 200

    def __post_init__(self) -> None:
        if not (self.step_m >= MIN_STEP_M):
            raise ValueError(f"expert.step_m = {self.step_m}: expected at least {MIN_STEP_M} m")
        if not (0.0 <= self.step_jitter < 0.5):
            raise ValueError(f"expert.step_jitter = {self.step_jitter}: expected [0, 0.5)")
        if self.max_actions < 10:
            raise ValueError(f"expert.max_actions = {self.max_actions}: expected at least 10")


def _action(delta: np.ndarray, close: bool) -> np.ndarray:
    a = np.zeros(ACTION_DIM)
    a[:3] = delta
    a[7 if close else 6] = 1.0
    return a


class ScriptedExpert:
    """Plans waypoints from the (privileged) object pose at the episode start, then steps to them."""

    def __init__(self, sim: PandaSim, rng: np.random.Generator, config: ExpertConfig | None = None) -> None:
        self.cfg = config or ExpertConfig()
        # A step longer than the arm's own clamp would not be the step the demonstration records.
        arm_step = sim.config.scene.spec.arm.limits.step_m
        if self.cfg.step_m > arm_step:
            raise ValueError(
                f"expert.step_m = {self.cfg.step_m}: above the cell arm's step clamp {arm_step} m"
            )
        self.rng = rng
        pos, _ = sim.object_pose()
        grasp_z = max(pos[2], LOWEST_GRASP_TCP_Z_M) + rng.uniform(0.0, 0.003)
        xy = pos[:2] + rng.uniform(-self.cfg.waypoint_noise_m, self.cfg.waypoint_noise_m, 2)
        bin_xy = np.asarray(sim.config.scene.layout().bin_xy) + rng.uniform(-0.01, 0.01, 2)
        hover = rng.uniform(*self.cfg.hover_z_m)
        c = self.cfg
        # (target TCP position or None to stay, gripper closed, number of stationary actions)
        self.plan: list[tuple[np.ndarray | None, bool, int]] = [
            (np.array([xy[0], xy[1], hover]), False, 0),
            (np.array([xy[0], xy[1], grasp_z]), False, 0),
            (None, True, int(rng.integers(c.close_actions[0], c.close_actions[1] + 1))),
            (np.array([xy[0], xy[1], c.carry_z_m]), True, 0),
            (np.array([bin_xy[0], bin_xy[1], c.carry_z_m]), True, 0),
            (np.array([bin_xy[0], bin_xy[1], c.place_z_m]), True, 0),
            (None, False, c.open_actions),
            (np.array([bin_xy[0], bin_xy[1], c.retreat_z_m]), False, 0),
        ]
        self.phase = 0
        self.waited = 0
        self.actions = 0

    @property
    def done(self) -> bool:
        return self.phase >= len(self.plan) or self.actions >= self.cfg.max_actions

    def act(self, obs: Observation) -> np.ndarray | None:
        """The next action, or None when the plan is finished."""
        while not self.done:
            target, close, wait = self.plan[self.phase]
            if target is None:
                if self.waited < wait:
                    self.waited += 1
                    self.actions += 1
                    return _action(np.zeros(3), close)
                self.phase, self.waited = self.phase + 1, 0
                continue
            delta = target - obs.proprio[:3]
            distance = float(np.linalg.norm(delta))
            if distance < self.cfg.arrive_tolerance_m:
                self.phase += 1
                continue
            step = self.cfg.step_m * (1.0 + self.rng.uniform(-self.cfg.step_jitter, self.cfg.step_jitter))
            move = delta * min(1.0, step / distance)
            if distance > step:
                move += self.rng.normal(0.0, self.cfg.lateral_noise_m, 3)
            self.actions += 1
            return _action(move, close)
        return None


def run_episode(sim: PandaSim, seed: int, config: ExpertConfig | None = None, on_step=None) -> dict:
    """Resets `sim` with `seed` and lets the expert do one episode; `on_step(obs, action)` is
    called before each action is executed (for recording). Returns the outcome."""
    obs = sim.reset(seed)
    expert = ScriptedExpert(sim, np.random.default_rng(seed + 1_000_003), config)
    while (action := expert.act(obs)) is not None:
        if on_step is not None:
            on_step(obs, action)
        obs = sim.step(action)
        if sim.stats.reflex:
            break
    return sim.outcome()
