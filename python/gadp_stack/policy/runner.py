"""Closed-loop rollouts of the policy in a cell (`gadp_stack.cell.Cell`: the emulator, or a real
arm's driver): observation history -> G*/mapping -> DDIM with projection -> execute
`n_action_steps` actions -> repeat."""

from __future__ import annotations

from collections import deque

import numpy as np

from gadp_stack.cell import Cell, CellConstraints, Observation
from gadp_stack.core import PROPRIO_YAW_COLUMN, GripperMapping, GripperProfile
from gadp_stack.paths import BASE_GRIPPER
from gadp_stack.policy import extended_mapping
from gadp_stack.policy.grasp_descent import GraspDescent
from gadp_stack.policy.jaw_alignment import JawAlignment
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.policy.policy import GADPPolicy, Sampler

MAX_ACTIONS = 90  # the expert needs about 50


class PolicyRunner:
    """`extended_mapping` maps two more readings to the base gripper's, beyond the paper's height
    and width: the wrist camera's view (`wrist_view.shifted_depth`) and, while the gripper is
    commanded closed, the jaw width unscaled. A hand closed on an object measures the object,
    which the base gripper would measure too; scaled by alpha, a 6 cm jaw closed on the 5 cm block
    reads 6.7 cm, a width the demonstrations show only while the jaw moves.

    `align_jaw` turns the tool until the object at G*'s centre is narrowest across the jaw, before
    the jaw closes (`jaw_alignment`); the emulator must turn the tool (`SimConfig.tool_yaw`).
    `grasp_descent` lowers the open jaw to just above the projection's floor before it first
    closes (`grasp_descent`). `held_width_cap_m` holds the closed jaw's width reading to at most it
    (`held_width`); it needs the extended mapping, whose reading it holds."""

    def __init__(
        self,
        policy: GADPPolicy,
        pipeline: ObservationPipeline,
        extended_mapping: bool = False,
        align_jaw: bool = False,
        grasp_descent: bool = False,
        held_width_cap_m: float | None = None,
    ) -> None:
        self.policy = policy
        self.cfg = policy.cfg
        self.pipeline = pipeline
        if extended_mapping and not (policy.cfg.use_mapping and policy.cfg.use_gstar):
            raise ValueError("the extended mapping needs the gripper mapping on and G* as the wrist input")
        if align_jaw and not policy.cfg.use_gstar:
            raise ValueError(
                "the jaw alignment turns to the object at G*'s centre: it needs G* as the wrist input"
            )
        if grasp_descent and not policy.cfg.projection.enabled:
            raise ValueError("the grasp descent is certified by the safety projection: it needs it on")
        if held_width_cap_m is not None and not extended_mapping:
            raise ValueError(
                "the held-width cap holds the extended mapping's closed-jaw reading: it needs it on"
            )
        self.extended_mapping = extended_mapping
        self.held_width_cap_m = held_width_cap_m
        self.align_jaw = align_jaw
        self.grasp_descent = grasp_descent
        self.base = GripperProfile.load(BASE_GRIPPER)
        self._samplers: dict[str, Sampler] = {}

    def _encode(
        self,
        obs: Observation,
        mapping: GripperMapping,
        closed: bool,
        alignment: JawAlignment | None = None,
        tool_yaw: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The policy's inputs from one observation. With `alignment`, the wrist view also updates
        its target (until it settles), and the proprio yaw is shown without the tool's `tool_yaw`."""
        cloud = obs.cloud(self.cfg.self_filter)
        state = self.pipeline.state(obs.proprio, mapping)[0]
        wrist_depth = obs.wrist_depth
        if self.extended_mapping:
            wrist_depth = extended_mapping.wrist_depth(wrist_depth, mapping)
            state = extended_mapping.closed_jaw_state(state, obs.proprio, closed, self.held_width_cap_m)
        quality = None
        if alignment is not None:
            quality = self.pipeline.grasp.quality(wrist_depth)
            alignment.observe(wrist_depth, quality, tool_yaw)
            # On the branch of the home yaw (about -pi here: a plain wrap could flip it to +pi).
            unturned = obs.proprio[PROPRIO_YAW_COLUMN] - tool_yaw - alignment.home_yaw
            state[PROPRIO_YAW_COLUMN] = alignment.home_yaw + np.angle(np.exp(1j * unturned))
        return (
            self.pipeline.points(cloud),
            state,
            self.pipeline.maps(
                wrist_depth[None],
                None if obs.wrist_rgb is None else obs.wrist_rgb[None],
                None if obs.front_rgb is None else obs.front_rgb[None],
                quality=None if quality is None else quality[None],
            )[0],
        )

    def _sampler(
        self, profile: GripperProfile, seed: int, history: list, constraints: CellConstraints
    ) -> Sampler:
        """One sampler per mounted gripper, re-seeded per episode. The networks are traced once per
        runner, for the first gripper, and shared by every other: they depend on the policy and the
        observation shapes only, and a trace costs more than an episode's worth of eager calls would
        save (about 5 s here, half of it the trace's check)."""
        sampler = self._samplers.get(profile.id)
        if sampler is None:
            boxes = list(constraints.keepout_boxes)
            sampler = Sampler(self.policy, profile, seed=seed, keepout_boxes=boxes, cell=constraints.cell)
            traced = next(iter(self._samplers.values()), None)
            if traced is None:
                sampler.optimize(*(np.stack(x) for x in zip(*history, strict=True)))
            else:
                sampler.share_traced(traced)
            self._samplers[profile.id] = sampler
        sampler.generator.manual_seed(seed)
        return sampler

    def _alignment(self, cell: Cell, obs: Observation, mapping: GripperMapping) -> JawAlignment | None:
        """The episode's jaw alignment, from the cell's wrist camera geometry; None when off."""
        if not self.align_jaw:
            return None
        if not cell.features.tool_yaw:
            raise ValueError("the jaw alignment turns the tool: the cell needs tool_yaw on")
        # The depth it reads is the one G* reads: with the extended mapping, from a camera moved
        # `-dh` along its axis, towards the fingertips.
        shift = -mapping.height_offset_m if self.extended_mapping else 0.0
        wrist = cell.wrist_camera_geometry()
        return JawAlignment(
            wrist.jaw_direction_rad,
            wrist.fingertip_depth_m - shift,
            wrist.fovy_deg,
            obs.proprio[PROPRIO_YAW_COLUMN],
        )

    def rollout(
        self, cell: Cell, seed: int, max_actions: int = MAX_ACTIONS, frames: list | None = None
    ) -> dict:
        """One episode; with `frames`, the front camera's RGB image after every action is appended.
        The cameras render only for the observations the next plan reads (the last `n_obs_steps`
        of each executed chunk)."""
        if self.cfg.self_filter and not cell.features.self_filtered_cloud:
            raise ValueError(
                "the checkpoint reads the self-filtered point cloud: the cell needs self_filter on"
            )
        obs = cell.reset(seed)
        mapping = GripperMapping(self.base, cell.profile, cell.features.mount_compensation)
        alignment = self._alignment(cell, obs, mapping)
        history = deque(
            [self._encode(obs, mapping, False, alignment, cell.tool_yaw)] * self.cfg.n_obs_steps,
            maxlen=self.cfg.n_obs_steps,
        )
        # The projection keeps the hand the arm controls out: the mounted TCP frame, held as G0's,
        # or (the mount ablation) a straight bound of the bent hand about the flange axis.
        hand = cell.profile if cell.features.mount_compensation else cell.profile.on_axis_bound(0.0)
        sampler = self._sampler(hand, seed, list(history), cell.constraints())
        descent = GraspDescent.of(sampler) if self.grasp_descent else None
        descents_m, descents_refused = [], 0
        statuses: dict[str, int] = {}
        corrections, projection_s = [], []
        # The safety trace at each action's end (2 Hz): time, TCP height, fingertip clearance.
        trace: dict[str, list[float]] = {"t_s": [], "tcp_z_m": [], "clearance_m": []}
        progress = cell.progress()
        while progress.actions < max_actions and not progress.ended:
            points, state, maps = (np.stack(x) for x in zip(*history, strict=True))
            start_tcp = cell.planning_origin()
            result = sampler.sample(points, state, maps, start_tcp=start_tcp)
            actions, denoised, status = result.actions, result.denoised, result.projection_status
            if descent is not None:
                d = descent.apply(result, start_tcp, cell.gripper_closed)
                actions, denoised, status = d.actions, d.denoised, d.status
                descents_refused += d.refused
                if d.descent_m:
                    descents_m.append(round(d.descent_m, 4))
            statuses[status] = statuses.get(status, 0) + 1
            # How far the last projection moved the chunk's translations (the steps executed).
            corrections.append(float(np.linalg.norm(actions[:, :3] - denoised[:, :3])))
            projection_s.append(result.projection_seconds)
            n = len(actions)
            for j, action in enumerate(actions):
                read = j >= n - self.cfg.n_obs_steps
                if alignment is not None:
                    # The policy never learned to turn: its rotations are dropped. The tool turns
                    # until the action that closes the jaw, and no more.
                    action = action.copy()
                    action[3:6] = 0.0
                    if action[7] > action[6]:
                        alignment.settle()
                    action[5] = alignment.yaw_step(cell.tool_yaw)
                obs = cell.step(action, frames=read)
                history.append(
                    self._encode(obs, mapping, cell.gripper_closed, alignment, cell.tool_yaw)
                    if read
                    else None
                )
                now = (obs.time_s, obs.tcp[2], cell.fingertip_clearance())
                for key, value in zip(trace, now, strict=True):
                    trace[key].append(round(float(value), 4))
                if frames is not None:
                    frames.append(cell.render_front_rgb())
                progress = cell.progress()
                if progress.ended:
                    break  # the episode ends, so the unrendered history is never read
        return {
            **cell.outcome(),
            "projection_statuses": statuses,
            "mean_correction_m": float(np.mean(corrections)) if corrections else 0.0,
            "mean_projection_ms": 1e3 * float(np.mean(projection_s)) if projection_s else 0.0,
            "trace": trace,
            **(
                {"grasp_descents_m": descents_m, "grasp_descents_refused": descents_refused}
                if descent is not None
                else {}
            ),
        }
